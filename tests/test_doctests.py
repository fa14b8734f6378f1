"""The ``>>>`` examples of the public modules' docstrings run and give what they show."""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil

import pytest

import dirinv

# Every module of the package (new ones are picked up by themselves); the plumbing modules
# hold no user-facing function, so only they may have no example.
MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(dirinv.__path__, "dirinv.")
    if m.name not in ("dirinv.__main__", "dirinv._core")
)
NO_EXAMPLES = {
    "dirinv._batch",
    "dirinv._conventions",
    "dirinv._job.cluster",
    "dirinv._job.local",
    "dirinv._job.step",
    "dirinv.cli",
}


def _import(name):
    if name.startswith("dirinv.plot"):
        pytest.importorskip("matplotlib")
    if name.startswith("dirinv.torch"):
        pytest.importorskip("torch", reason="dirinv.torch needs PyTorch")
    if name == "dirinv.dask":
        pytest.importorskip("distributed", reason='dirinv.dask needs pip install "dirinv[dask]"')
    return importlib.import_module(name)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = _import(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(module, name) if t.examples]
    if name in NO_EXAMPLES:
        assert not tests or all(t.examples for t in tests)
    else:
        assert tests, f"{name} has no docstring examples"
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"


def test_every_public_function_has_an_example():
    from dirinv import _quat, _yaw

    for fname in _yaw.__all__ + _quat.__all__:
        doc = getattr(dirinv, fname).__doc__ or ""
        assert ">>>" in doc, f"dirinv.{fname} has no runnable example"
        for section in ("Parameters", "Returns", "Examples"):
            assert section in doc, f"dirinv.{fname} docstring lacks {section}"


def test_every_exported_function_has_an_example():
    """Everything ``dirinv`` exports (and ``dirinv.plot``'s plotters) has Parameters, Returns
    and a runnable example."""
    objs = {f"dirinv.{n}": getattr(dirinv, n) for n in dirinv.__all__}
    try:
        import matplotlib  # noqa: F401

        plot = dirinv.plot
        objs.update(
            {f"dirinv.plot.{n}": getattr(plot, n) for n in dir(plot) if n.startswith("plot_")}
        )
    except ImportError:
        pass
    missing = []
    for qual, obj in objs.items():
        if not (inspect.isfunction(obj) or obj is dirinv.Motion):
            continue  # result classes and Rust builtins (documented in _core.pyi)
        doc = obj.__doc__ or ""
        if ">>>" not in doc:
            missing.append(qual)
        elif inspect.isfunction(obj):
            lacks = [s for s in ("Parameters", "Returns", "Examples") if s not in doc]
            if lacks:
                missing.append(f"{qual} (no {', '.join(lacks)})")
    assert not missing, f"incomplete numpydoc docstrings: {missing}"
