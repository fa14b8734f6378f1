"""The learning study: GF, DIF and DIM features compared on held-out clips, held-out headings
and long auto-conditioned synthesis (issue 23; the manual page is docs/study.md).

    python -m studies.learning [--quick] [--data [SET=]PATH ...] [--json PATH]
                               [--figures DIR] [--doc docs/study.md]

Modules: :mod:`.data` (clips, rig groups, splits, headings, rows), :mod:`.model` (the GRU,
auto-conditioned training, rollouts; torch), :mod:`.metrics` (synthesis quality without
ground truth), :mod:`.report` (tables, figures, the page's results block), :mod:`.run` (the
command line). Without torch the command prints why it skipped and exits 0.
"""

from .run import main

__all__ = ["main"]
