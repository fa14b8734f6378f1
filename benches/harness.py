"""The section runner of benches/bench.py: what fails a run, what only skips a section.

A :class:`Section` is a name and a function of the results of the sections before it. The
runner runs each in turn and keeps going whatever one does:

- a section that raises fails: its traceback goes to stderr under its name, the sections
  that need its result are not run, the others are;
- a section whose rows (a list of dicts) hold a row whose ``"agree"`` is false fails: a value
  that disagrees with its peer or reference beyond the tolerance the section checks (None:
  nothing compared);
- a section that raises :class:`Skipped` (an optional dependency or data that is absent) is
  reported with its reason and does not fail;
- a missed speed target (``"met": False``) is only reported: the machines are shared.

:func:`run_sections` returns the :class:`Report`; ``bench.py`` exits 1 when it holds a
failure.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
import traceback
from typing import Any, Callable, Dict, Iterable, List, Tuple

#: Row fields that say which case a row is, in the order a failure message names them.
LABELS = ("name", "impl", "reader", "config", "clip", "device", "dtype", "frames", "file")


class Skipped(Exception):
    """A section that cannot run here (an optional dependency or data is absent)."""


@dataclasses.dataclass
class Section:
    name: str
    run: Callable[[Dict[str, Any]], Any]
    #: The sections whose results `run` reads (``results[name]``).
    needs: Tuple[str, ...] = ()


@dataclasses.dataclass
class Report:
    results: Dict[str, Any] = dataclasses.field(default_factory=dict)
    failures: List[str] = dataclasses.field(default_factory=list)
    skipped: List[str] = dataclasses.field(default_factory=list)


def require(module: str) -> None:
    """Raises :class:`Skipped` when `module` (an optional dependency) is not importable."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise Skipped(f"{module} is not importable")


def label(row: Dict[str, Any]) -> str:
    return ", ".join(str(row[k]) for k in LABELS if k in row) or repr(row)


def disagreements(result: Any) -> List[str]:
    """The rows of `result` (when it is a list of dicts) whose ``agree`` is false (None:
    nothing was compared)."""
    if not isinstance(result, list):
        return []
    rows = [r for r in result if isinstance(r, dict) and r.get("agree") is not None]
    return [label(r) for r in rows if not r["agree"]]


def run_sections(sections: Iterable[Section], broken: Iterable[str] = ()) -> Report:
    """Runs every section in turn (see the module docstring). A section named in `broken`
    raises instead of running (how the harness's test breaks one on purpose)."""
    report = Report()
    broken = set(broken)
    for s in sections:
        missing = [n for n in s.needs if n not in report.results]
        if missing:
            report.skipped.append(f"{s.name}: needs {', '.join(missing)}, which did not run")
            continue
        try:
            if s.name in broken:
                raise RuntimeError(f"broken on purpose (--break {s.name})")
            out = s.run(report.results)
        except Skipped as e:
            report.skipped.append(f"{s.name}: {e}")
            continue
        except Exception as e:  # noqa: BLE001 - report it, run the other sections
            sys.stdout.flush()
            print(f"\nsection {s.name} FAILED:", file=sys.stderr)
            traceback.print_exc()
            sys.stderr.flush()
            report.failures.append(f"{s.name}: raised {type(e).__name__}: {e}")
            continue
        report.results[s.name] = out
        report.failures += [f"{s.name}: disagrees: {d}" for d in disagreements(out)]
    return report
