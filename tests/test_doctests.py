"""The ``>>>`` examples of the public modules' docstrings run and give what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["dirinv._api", "dirinv.reference", "dirinv.samples", "dirinv.motion"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(module, name) if t.examples]
    assert tests, f"{name} has no docstring examples"
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"


def test_every_public_function_has_an_example():
    import dirinv
    from dirinv import _api

    for fname in _api.__all__:
        doc = getattr(dirinv, fname).__doc__ or ""
        assert ">>>" in doc, f"dirinv.{fname} has no runnable example"
        for section in ("Parameters", "Returns", "Examples"):
            assert section in doc, f"dirinv.{fname} docstring lacks {section}"
