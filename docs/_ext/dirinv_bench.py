"""The benchmark page's tables and plot, rendered from a committed harness run at build time.

``python benches/bench.py --json docs/bench/latest.json`` writes every number of a run, by
section, with the machine and the date. Two directives read that file (paths relative to
the page):

``.. dirinv-bench-table:: bench/latest.json``
    ``:section:`` a dotted path to a list of rows (``workload_a.rows``, ``search``);
    ``:columns:`` the row keys to show, each optionally ``key=Heading``;
    ``:where:`` filters, comma-separated, all must hold: ``key=value`` (``frames=1000000``),
    ``key=max`` (the rows at the largest value of ``key``: the biggest batch of the run), or a
    bare ``key``: rows that have it (sections whose rows are of several kinds).

``.. dirinv-bench-machine:: bench/latest.json``
    One paragraph: date, CPU, cores, versions, total seconds, failures.

and one figure is drawn when the build starts: ``_generated/bench_workload_a.png``, frames
per second of every implementation of section (a) against the batch size, per dtype.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from docutils import nodes
from docutils.parsers.rst import Directive, directives
from sphinx.application import Sphinx

LATEST = Path("bench") / "latest.json"


def _load(directive: Directive, arg: str) -> Tuple[Dict[str, Any], Path]:
    env = directive.state.document.settings.env
    page_dir = Path(env.doc2path(env.docname)).parent
    path = (page_dir / arg).resolve()
    env.note_dependency(str(path))
    if not path.is_file():
        raise directive.error(f"no benchmark results at {path}")
    return json.loads(path.read_text(encoding="utf-8")), path


def fmt(value: Any) -> str:
    """Numbers to 4 significant digits (integers as they are), booleans as yes/no."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        if value == 0 or not math.isfinite(value):
            return f"{value:g}"
        if abs(value) >= 1e6 or abs(value) < 1e-3:
            return f"{value:.3e}"
        return f"{value:.4g}"
    return str(value)


def rows_of(data: Dict[str, Any], section: str) -> List[Dict[str, Any]]:
    node: Any = data
    for key in section.split("."):
        if not isinstance(node, dict) or key not in node:
            raise KeyError(f"the run has no section {section!r}")
        node = node[key]
    if not isinstance(node, list):
        raise KeyError(f"{section!r} is not a list of rows")
    return node


def _matches(row: Dict[str, Any], where: List[Tuple[str, Optional[str]]]) -> bool:
    for key, value in where:
        got = row.get(key)
        if value is None:
            if got is None:
                return False
        elif fmt(got).replace(",", "") != value and str(got) != value:
            return False
    return True


class BenchTable(Directive):
    required_arguments = 1
    option_spec = {
        "section": directives.unchanged_required,
        "columns": directives.unchanged_required,
        "where": directives.unchanged,
    }

    def run(self) -> List[nodes.Node]:
        data, path = _load(self, self.arguments[0])
        try:
            rows = rows_of(data, self.options["section"])
        except KeyError as e:
            raise self.error(f"{path}: {e}") from e
        cols = []
        for spec in self.options["columns"].split(","):
            key, _, head = spec.strip().partition("=")
            cols.append((key, head or key))
        where: List[Tuple[str, Optional[str]]] = []
        for spec in filter(None, (s.strip() for s in self.options.get("where", "").split(","))):
            key, eq, value = spec.partition("=")
            if value == "max":
                value = fmt(max(r[key] for r in rows if r.get(key) is not None)).replace(",", "")
            where.append((key, value if eq else None))
        rows = [r for r in rows if _matches(r, where)]
        if not rows:
            raise self.error(f"{path}: no row of {self.options['section']} matches {where}")
        missing = [k for k, _ in cols if not any(k in r for r in rows)]
        if missing:
            raise self.error(f"{path}: no row has {missing}")
        table = nodes.table()
        group = nodes.tgroup(cols=len(cols))
        table += group
        for _ in cols:
            group += nodes.colspec(colwidth=1)
        head = nodes.thead()
        group += head
        head += self._row([h for _, h in cols])
        body = nodes.tbody()
        group += body
        for r in rows:
            body += self._row([fmt(r.get(k)) for k, _ in cols])
        return [table]

    @staticmethod
    def _row(cells: List[str]) -> nodes.row:
        row = nodes.row()
        for text in cells:
            entry = nodes.entry()
            entry += nodes.paragraph(text=text)
            row += entry
        return row


class BenchMachine(Directive):
    required_arguments = 1

    def run(self) -> List[nodes.Node]:
        data, _ = _load(self, self.arguments[0])
        m = data["machine"]
        versions = ", ".join(
            f"{k} {m[k]}" for k in ("python", "numpy", "scipy", "torch", "dirinv") if m.get(k)
        )
        text = (
            f"Run of {m['date']} on {m['cpu']} ({m['cores']} cores, dirinv threads "
            f"{m['dirinv_threads']}); {versions}; "
            f"{'quick' if data.get('quick') else 'full'} run, {data['seconds']:.0f} s in all; "
            f"{len(data.get('failures', []))} failures."
        )
        return [nodes.paragraph(text=text)]


def plot_workload_a(data: Dict[str, Any], out: Path) -> None:
    from matplotlib.figure import Figure

    rows = data["workload_a"]["rows"]
    dtypes = sorted({r["dtype"] for r in rows}, reverse=True)
    fig = Figure(figsize=(9, 3.8), layout="constrained")
    axes = fig.subplots(1, len(dtypes), sharey=True, squeeze=False)[0]
    for ax, dtype in zip(axes, dtypes):
        impls = sorted({r["impl"] for r in rows if r["dtype"] == dtype}, key=str)
        for impl in impls:
            pts = sorted(
                (r["frames"], r["frames_per_s"])
                for r in rows
                if r["dtype"] == dtype and r["impl"] == impl
            )
            style = "-" if impl.startswith("dirinv") else "--"
            ax.plot([p[0] for p in pts], [p[1] for p in pts], style, marker="o", label=impl)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{dtype}: root + 24 vectors per frame")
        ax.set_xlabel("frames per call")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("frames per second")
    axes[-1].legend(fontsize="small", loc="lower right")
    fig.suptitle(
        f"canonicalize + to_invariant, {data['machine']['cpu']}, {data['machine']['date']}"
    )
    fig.savefig(out, dpi=100)


def generate(app: Sphinx) -> None:
    src = Path(app.srcdir) / LATEST
    out = Path(app.srcdir) / "_generated"
    out.mkdir(exist_ok=True)
    plot_workload_a(json.loads(src.read_text(encoding="utf-8")), out / "bench_workload_a.png")


def setup(app: Sphinx) -> Dict[str, Any]:
    app.add_directive("dirinv-bench-table", BenchTable)
    app.add_directive("dirinv-bench-machine", BenchMachine)
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
