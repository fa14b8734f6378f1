"""The NumPy, torch and Dask front ends against their one table (``dirinv._frontends``):
the operations each exports, their signatures, their shared docstring sections, and the
manual's page made from the table."""

from __future__ import annotations

import importlib
import inspect
import re

import pytest
from helpers import REPO

import dirinv
from dirinv import _docstrings, _quat, _yaw
from dirinv._frontends import FRONTENDS, OPERATIONS, main, markdown

PAGE = REPO / "docs" / "frontends.md"  # the source tree (DIRINV_REPO for a copy of tests/)
_NEEDS = {
    "torch": ("torch", "dirinv.torch needs PyTorch"),
    "dask": ("distributed", "dirinv.dask needs dask"),
}


def _module(frontend):
    if frontend in _NEEDS:
        pytest.importorskip(*_NEEDS[frontend][:1], reason=_NEEDS[frontend][1])
    return importlib.import_module(FRONTENDS[frontend][0])


def _exports(frontend):
    """The batch functions a front end exports (not its readers, classes or drop-ins)."""
    if frontend == "numpy":
        return set(_yaw.__all__ + _quat.__all__) | {"motion_direction"}
    if frontend == "torch":
        _module("torch")
        return set(importlib.import_module("dirinv.torch._api").__all__)
    return set(_module("dask").__all__)


def drift(reference, fn, without=()):
    """What differs between ``fn``'s signature and ``reference``'s less ``without``: a list of
    (parameter, what) pairs on names and order, kinds (keyword-only...) and defaults."""
    ref = [p for p in inspect.signature(reference).parameters.values() if p.name not in without]
    own = list(inspect.signature(fn).parameters.values())
    if [p.name for p in ref] != [p.name for p in own]:
        return [("names", f"{[p.name for p in own]} != {[p.name for p in ref]}")]
    out = []
    for r, p in zip(ref, own):
        if r.kind != p.kind:
            out.append((p.name, f"kind {p.kind.description} != {r.kind.description}"))
        if r.default != p.default:
            out.append((p.name, f"default {p.default!r} != {r.default!r}"))
    return out


def _function(frontend, name):
    return getattr(_module(frontend), name)


@pytest.mark.parametrize("frontend", list(FRONTENDS))
def test_every_exported_function_is_a_row_of_the_table(frontend):
    offered = {name for name, op in OPERATIONS.items() if frontend in op.offers}
    assert _exports(frontend) == offered


@pytest.mark.parametrize("name", list(OPERATIONS))
def test_each_front_end_offers_an_operation_or_says_why_not(name):
    op = OPERATIONS[name]
    assert set(op.offers) | set(op.absent) == set(FRONTENDS), name
    assert not set(op.offers) & set(op.absent), name
    assert all(why.strip() for why in op.absent.values())
    for offer in op.offers.values():
        assert bool(offer.without) == bool(offer.reason.strip()), "a difference needs a reason"


CASES = [
    (name, frontend)
    for name, op in OPERATIONS.items()
    for frontend in op.offers
    if frontend != next(iter(op.offers))
]


@pytest.mark.parametrize("name, frontend", CASES)
def test_signatures_match_the_first_front_end_but_for_the_listed_differences(name, frontend):
    op = OPERATIONS[name]
    first = next(f for f in FRONTENDS if f in op.offers)
    reference = _function(first, name)
    params = inspect.signature(reference).parameters
    without = op.offers[frontend].without
    assert set(without) <= set(params), f"{name}: the table drops parameters it does not have"
    assert drift(reference, _function(frontend, name), without) == []


def test_drift_finds_names_kinds_and_defaults():
    def ref(quat, direction="x", *, up=None, out=None):
        pass

    def renamed(quat, axis="x", *, up=None, out=None):
        pass

    def positional(quat, direction="x", up=None, *, out=None):
        pass

    def default(quat, direction="z", *, up=None, out=None):
        pass

    def no_out(quat, direction="x", *, up=None):
        pass

    assert drift(ref, renamed)[0][0] == "names"
    assert drift(ref, positional) == [("up", "kind positional or keyword != keyword-only")]
    assert drift(ref, default) == [("direction", "default 'z' != 'x'")]
    assert drift(ref, no_out)[0][0] == "names"
    assert drift(ref, no_out, without=("out",)) == []


def test_the_manual_page_is_the_table():
    """``docs/frontends.md`` is generated: regenerate it with
    ``python -m dirinv._frontends docs/frontends.md`` after editing ``dirinv/_frontends.py``."""
    assert PAGE.read_text(encoding="utf-8") == markdown(), (
        "docs/frontends.md differs from dirinv._frontends: run "
        "`python -m dirinv._frontends docs/frontends.md`"
    )


def test_the_page_lists_every_operation_reason_and_note():
    page = markdown()
    for name, op in OPERATIONS.items():
        assert f"| `{name}`: {op.summary} |" in page
        for why in op.absent.values():
            assert why in page
        for offer in op.offers.values():
            assert offer.reason in page


def test_main_writes_the_page(tmp_path):
    assert main([str(tmp_path / "p.md")]) == 0
    assert (tmp_path / "p.md").read_text(encoding="utf-8") == markdown()


# ----------------------------------------------------------------------------- docstrings

_LEFT = re.compile(r"^\s*\{[a-z_]+\}\s*$", re.MULTILINE)


@pytest.mark.parametrize(
    "name, frontend", [(n, f) for n, op in OPERATIONS.items() for f in op.offers]
)
def test_shared_sections_are_filled_from_the_one_source(name, frontend):
    doc = _function(frontend, name).__doc__
    assert not _LEFT.search(doc), f"{frontend} {name}: a placeholder was left unfilled"
    params = inspect.signature(_function(frontend, name)).parameters
    sections = {**_docstrings.SECTIONS, **_docstrings.FRONTEND_SECTIONS[frontend]}
    for param in ("on_invalid", "scalar_first", "out", "direction"):
        text = sections.get(param)
        if (
            param not in params
            or text is None
            or name == "canonicalize_with_vectors"
            and param == "out"
        ):
            continue
        first_line = text.splitlines()[0]
        assert first_line in doc, f"{frontend} {name}: `{param}` is not the shared section"


def test_fill_indents_like_the_placeholder_and_leaves_other_braces():
    doc = 'on_invalid : {"raise", "nan"}\n      {on_invalid}\n  {up}'
    lines = _docstrings.fill(doc, "dask").splitlines()
    assert lines[0] == 'on_invalid : {"raise", "nan"}'
    assert lines[1].startswith("      Bad rows") and lines[1].strip()
    on_invalid = _docstrings.FRONTEND_SECTIONS["dask"]["on_invalid"].splitlines()
    assert lines[1 : 1 + len(on_invalid)] == ["      " + s for s in on_invalid]
    up = _docstrings.SECTIONS["up"].splitlines()  # the common section: Dask has no own `up`
    assert lines[-len(up) :] == ["  " + s for s in up]


def test_an_unknown_placeholder_fails_at_definition():
    with pytest.raises(KeyError, match="no shared docstring section {nonsense} for the numpy"):

        @_docstrings.shared_doc("numpy")
        def f():
            """x

            {nonsense}
            """


def test_help_shows_the_filled_sections():
    text = pydoc_text(dirinv.canonicalize)
    assert _docstrings.FRONTEND_SECTIONS["numpy"]["on_invalid"].splitlines()[1] in text
    assert "{on_invalid}" not in text


def pydoc_text(obj):
    import pydoc

    return pydoc.render_doc(obj, renderer=pydoc.plaintext)
