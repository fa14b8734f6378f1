"""The corpus job's progress bar: one line on stderr, only when stderr is a terminal.

Examples
--------
>>> from dirinv._job.progress import Progress
>>> p = Progress(2, "features", enabled=False)
>>> p.step("a.bvh", frames=100)
>>> p.line().split(", ")[0]
'features [############------------] 1/2 files'
"""

from __future__ import annotations

import sys
import time
from typing import Optional

__all__ = ["Progress"]


class Progress:
    """A one-line progress bar on stderr (only when stderr is a terminal): files done, input
    frames per second and the time left (from the bytes of input still to go)."""

    def __init__(self, total: int, what: str, enabled: Optional[bool] = None, total_bytes: int = 0):
        self.total = total
        self.what = what
        self.done = 0
        self.frames = 0
        self.bytes = 0
        self.total_bytes = total_bytes
        self.start = time.perf_counter()
        self.enabled = sys.stderr.isatty() if enabled is None else enabled

    def eta(self) -> float:
        """Seconds left, by input bytes (else files) done so far; NaN before the first."""
        el = time.perf_counter() - self.start
        if self.total_bytes and self.bytes:
            return el * max(self.total_bytes - self.bytes, 0) / self.bytes
        return el * (self.total - self.done) / self.done if self.done else float("nan")

    def line(self, label: str = "") -> str:
        """The bar as it is drawn now."""
        width = 24
        filled = int(width * self.done / self.total) if self.total else width
        bar = "#" * filled + "-" * (width - filled)
        el = time.perf_counter() - self.start
        rate = self.frames / el if el > 0 else 0.0
        eta = self.eta()
        left = "--" if eta != eta else f"{eta:.0f}s"
        return (
            f"{self.what} [{bar}] {self.done}/{self.total} files, {rate:,.0f} frames/s, "
            f"{el:.1f}s, ETA {left} {label[:30]:30s}"
        )

    def step(self, label: str, frames: int = 0, nbytes: int = 0) -> None:
        self.done += 1
        self.frames += frames
        self.bytes += nbytes
        if not self.enabled or self.total <= 1:
            return
        sys.stderr.write("\r" + self.line(label))
        if self.done == self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()
