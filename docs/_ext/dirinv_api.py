"""The API reference, generated from the package at build time: one page per public module.

Every public module of dirinv (no part of its dotted name starts with ``_``) gets a page
``api/generated/<module>.rst``: the module's docstring, a summary table, and the full
numpydoc entry of each name it exports (``__all__``, or else the public functions and classes
it defines). An object exported by several modules (``dirinv.read_bvh`` is also
``dirinv.io.read_bvh``) is documented once, under the shortest module name that exports it,
and the other pages link to that entry, so that every cross-reference has one target.

The pages are regenerated on every build (the folder is not committed), so a new function,
module or docstring shows up without editing the manual; ``tests/test_docs_site.py`` checks
that every exported name reached the built inventory.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path
from typing import Any, Dict, List, Tuple

PACKAGE = "dirinv"


def public_modules() -> List[str]:
    """Every importable public module of the package, shortest names first."""
    pkg = importlib.import_module(PACKAGE)
    names = [PACKAGE]
    for info in pkgutil.walk_packages(pkg.__path__, prefix=PACKAGE + "."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        names.append(info.name)
    return sorted(names, key=lambda n: (n.count("."), n))


def exported(module: Any) -> List[str]:
    """The names a module offers: ``__all__``, or the public functions and classes it defines."""
    names = getattr(module, "__all__", None)
    if names is not None:
        return list(names)
    return [
        n
        for n, obj in vars(module).items()
        if not n.startswith("_")
        and (inspect.isfunction(obj) or inspect.isclass(obj))
        and getattr(obj, "__module__", None) == module.__name__
    ]


def _kind(obj: Any) -> str:
    if inspect.ismodule(obj):
        return "module"
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    if callable(obj):
        return "function"
    return "data"


def plan() -> Dict[str, List[Tuple[str, str, str]]]:
    """Per module, its names as (name, kind, canonical dotted name)."""
    canonical: Dict[int, str] = {}
    out: Dict[str, List[Tuple[str, str, str]]] = {}
    for modname in public_modules():
        module = importlib.import_module(modname)
        rows = []
        for name in exported(module):
            obj = getattr(module, name)
            kind = _kind(obj)
            full = f"{modname}.{name}"
            if kind in ("function", "class", "exception"):
                # Identity, not equality: the first (shortest) module that exports it owns it.
                full = canonical.setdefault(id(obj), full)
            rows.append((name, kind, full))
        out[modname] = rows
    return out


def _title(text: str, char: str) -> str:
    return f"{text}\n{char * len(text)}\n"


def summary(obj: Any) -> str:
    """The first paragraph of a docstring, on one line (autosummary's cut at the first ". "
    would split literals such as ``arccos(|g(r) . up|)``)."""
    doc = inspect.getdoc(obj) or ""
    return " ".join(doc.split("\n\n")[0].split())


def data_doc(name: str, obj: Any) -> str:
    """The ``#:`` comment of a constant, from whichever module of the package assigns it."""
    from sphinx.pycode import ModuleAnalyzer

    pkg = importlib.import_module(PACKAGE)
    for info in pkgutil.walk_packages(pkg.__path__, prefix=PACKAGE + "."):
        if info.name.endswith(".__main__"):  # importing it runs the command line
            continue
        try:
            module = importlib.import_module(info.name)
        except ImportError:
            continue
        if getattr(module, name, None) is not obj:
            continue
        docs = ModuleAnalyzer.for_module(info.name).find_attr_docs()
        if ("", name) in docs:
            return " ".join(" ".join(docs[("", name)]).split())
    return ""


ROLE = {"class": "class", "exception": "exc", "function": "func", "data": "data"}
DIRECTIVE = {"class": "autoclass", "exception": "autoexception", "function": "autofunction"}


def render(modname: str, rows: List[Tuple[str, str, str]]) -> str:
    module = importlib.import_module(modname)
    rows = [r for r in rows if r[1] != "module"]
    lines = [_title(f"``{modname}``", "="), f".. automodule:: {modname}", "   :no-members:", ""]
    if rows:
        lines += [".. list-table::", "   :widths: 30 70", ""]
        for name, kind, full in rows:
            obj = getattr(module, name)
            if kind == "data":
                text = data_doc(name, obj)
            elif full == f"{modname}.{name}":
                text = summary(obj)
            else:
                text = f"the same as :py:{ROLE[kind]}:`{full}`"
            lines += [f"   * - :py:{ROLE[kind]}:`~{modname}.{name}`", f"     - {text}"]
        lines += [""]
    for name, kind, full in rows:
        obj = getattr(module, name)
        if kind == "data":
            lines += [f".. py:data:: {name}"]
            value = repr(obj)
            if len(value) <= 100 and "\n" not in value:
                lines += [f"   :value: {value}"]
            lines += ["", f"   {data_doc(name, obj) or type(obj).__name__}", ""]
        elif full == f"{modname}.{name}":
            lines += [f".. {DIRECTIVE[kind]}:: {full}"]
            if kind in ("class", "exception"):
                lines += ["   :members:"]
            lines += [""]
        else:
            # Documented under its shortest name; this entry makes the longer one a target.
            directive = {"class": "class", "exception": "exception"}.get(kind, "function")
            # A bare name: the automodule above set the current module.
            lines += [f".. py:{directive}:: {name}", "   :no-index-entry:", ""]
            lines += [f"   The same object as :py:{ROLE[kind]}:`{full}`, documented there.", ""]
    return "\n".join(lines)


def generate(app: Any) -> None:
    target = Path(app.srcdir) / "api" / "generated"
    target.mkdir(parents=True, exist_ok=True)
    pages = plan()
    wanted = {f"{m}.rst" for m in pages}
    for old in target.glob("*.rst"):
        if old.name not in wanted:
            old.unlink()
    for modname, rows in pages.items():
        text = render(modname, rows)
        path = target / f"{modname}.rst"
        # Rewrite only on change, so an incremental build does not reread every page.
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")


def setup(app: Any) -> Dict[str, Any]:
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
