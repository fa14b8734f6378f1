"""``dirinv._core`` has type stubs that match it, and the package is marked typed.

(The thorough check is ``python -m mypy.stubtest dirinv._core``; this is the fast one.)
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import dirinv
from dirinv import _core

PKG = Path(dirinv.__file__).parent
STUB = PKG / "_core.pyi"


def _stub_tree() -> ast.Module:
    return ast.parse(STUB.read_text(encoding="utf-8"))


def test_typing_files_ship_with_the_package():
    assert (PKG / "py.typed").is_file()
    assert STUB.is_file()


def test_stub_defines_every_export():
    tree = _stub_tree()
    defined = set()
    stub_all = None
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            defined.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            defined.add(node.target.id)
        elif isinstance(node, ast.Assign):
            for t in node.targets:
                if isinstance(t, ast.Name) and t.id == "__all__":
                    stub_all = ast.literal_eval(node.value)
    runtime = set(_core.__all__)
    assert stub_all is not None and set(stub_all) == runtime
    assert runtime <= defined, f"not in the stub: {sorted(runtime - defined)}"


def test_stub_signatures_match_the_compiled_functions():
    for node in _stub_tree().body:
        if not isinstance(node, ast.FunctionDef):
            continue
        fn = getattr(_core, node.name)
        runtime = list(inspect.signature(fn).parameters)
        stub = [a.arg for a in node.args.args]
        assert stub == runtime, (node.name, stub, runtime)
        assert node.returns is not None, f"{node.name} has no return annotation"


def test_row_error_is_a_value_error():
    assert issubclass(_core.RowError, ValueError)
    tree = _stub_tree()
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "RowError")
    assert [ast.unparse(b) for b in cls.bases] == ["ValueError"]
