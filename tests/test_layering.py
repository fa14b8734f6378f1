"""The package's layering, as its imports show it.

conventions -> batch plumbing -> quaternion ops -> motion -> search -> direction resolver ->
yaw functions -> features / io / plot -> cli -> the package. A module imports only from its
own layer or below; imports sit at module top, except those of optional dependencies; the
reference implementation imports nothing of dirinv; ``import dirinv`` loads no plotting code.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import dirinv

PACKAGE = Path(dirinv.__file__).parent

# Layer of every module; a module missing here fails the test, so new ones get placed.
LAYERS = {
    0: [
        "_core",
        "_conventions",
        "_atomic",
        "_npz",
        "_samples",
        "reference",
        "_docstrings",
        "_frontends",
    ],
    1: ["_batch", "rotations"],
    2: ["_quat", "_kinematics"],
    3: ["motion"],
    4: ["search"],
    5: ["_direction"],
    6: ["_yaw"],
    7: [
        "_feature_set",
        "_features",
        "_reconstruct",
        "io",
        "io.*",
        "plot",
        "plot.*",
        "humanml3d",
        "humanml3d.*",
        "torch",
        "torch.*",
        "_job",
        "_job.*",
    ],
    8: ["dask"],
    9: ["cli", "__main__"],
    10: ["__init__"],
}
#: Imported inside functions on purpose: optional dependencies and on-demand modules.
OPTIONAL = {"matplotlib", "mpl_toolkits", "scipy", "torch", "dask", "distributed", "smplx"}
ON_DEMAND = {"plot"}  # dirinv.plot: only when a plot is asked for


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        yield ".".join(parts), path


def _layer(name: str) -> int:
    for layer, names in LAYERS.items():
        for pattern in names:
            if name == pattern or (pattern.endswith(".*") and name.startswith(pattern[:-1])):
                return layer
    raise AssertionError(f"dirinv.{name} has no layer: add it to LAYERS in {__file__}")


def _imports(name: str, path: Path):
    """(target module within dirinv or None, top-level name, at module top?) per import."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name.split(".")[:-1] if path.name != "__init__.py" else name.split(".")
    if name == "__init__":
        package = []
    top = set(map(id, tree.body))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                root = alias.name.split(".")[0]
                inner = alias.name[len("dirinv.") :] if root == "dirinv" else None
                yield inner, root, id(node) in top
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
                mod = ".".join(base + ([node.module] if node.module else []))
                targets = [mod] if node.module else [".".join(base + [a.name]) for a in node.names]
                for t in targets:
                    yield t or "__init__", "dirinv", id(node) in top
            else:
                root = (node.module or "").split(".")[0]
                inner = node.module[len("dirinv.") :] if root == "dirinv" and node.module else None
                yield inner, root, id(node) in top


def _known(target: str) -> str:
    """The module a ``from . import x`` names: x itself if it is a module, else its package."""
    names = {n for n, _ in _modules()} | {"_core"}  # the compiled extension
    while target not in names and "." in target:
        target = target.rsplit(".", 1)[0]
    return target if target in names else "__init__"


@pytest.mark.parametrize("name, path", list(_modules()), ids=lambda x: str(x))
def test_imports_go_down_the_layers(name, path):
    mine = _layer(name)
    for target, root, at_top in _imports(name, path):
        if target is None:
            if not at_top:
                assert root in OPTIONAL, (
                    f"dirinv.{name} imports {root} inside a function; only optional "
                    f"dependencies ({sorted(OPTIONAL)}) may be imported there"
                )
            continue
        target = _known(target)
        if target == "__init__" and name != "__init__":
            if root == "dirinv" and not at_top:
                continue  # a docstring-free `import dirinv` inside a function would land here
            raise AssertionError(f"dirinv.{name} imports the package itself")
        if not at_top:
            assert target.split(".")[0] in ON_DEMAND, (
                f"dirinv.{name} imports dirinv.{target} inside a function: move it to the top"
            )
            continue
        assert _layer(target) <= mine, (
            f"dirinv.{name} (layer {mine}) imports dirinv.{target} (layer {_layer(target)}), "
            "a higher layer"
        )


def test_reference_imports_nothing_of_dirinv():
    for target, root, _ in _imports("reference", PACKAGE / "reference.py"):
        assert target is None and root != "dirinv", "dirinv.reference must stand alone"


def test_no_module_imports_the_humanml3d_reference():
    """``humanml3d._reference`` is what the Rust path is tested against: the library itself
    must not need it (its shared constants live in ``humanml3d._layout``)."""
    for name, path in _modules():
        if name == "humanml3d._reference":
            continue
        for target, _, _ in _imports(name, path):
            assert target is None or _known(target) != "humanml3d._reference", name


def test_import_dirinv_loads_no_plotting_code():
    code = (
        "import sys, dirinv; "
        "bad = [m for m in sys.modules if m.startswith(('matplotlib', 'dirinv.plot'))]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_import_dirinv_loads_no_torch():
    """dirinv.torch is opt-in: ``import dirinv`` neither imports it nor torch itself."""
    code = (
        "import sys, dirinv; "
        "bad = [m for m in sys.modules "
        "if m.split('.')[0] == 'torch' or m.startswith('dirinv.torch')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_no_public_module_is_shadowed_by_a_function():
    import importlib
    import types

    for name, _ in _modules():
        if name.startswith("_") or name in ("__init__", "__main__") or "." in name:
            continue
        try:
            mod = importlib.import_module(f"dirinv.{name}")
        except ImportError:
            if name in ("torch", "dask"):
                continue  # an optional module whose dependency is not installed here
            raise
        attr = getattr(dirinv, name, mod)
        assert isinstance(attr, types.ModuleType), f"dirinv.{name} is shadowed by {attr!r}"
