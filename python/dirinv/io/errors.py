"""`MotionFileError`: what every reader raises for a file whose content it cannot read."""

from __future__ import annotations

from typing import Any

__all__ = ["MotionFileError"]


class MotionFileError(ValueError):
    """A motion file whose content cannot be read.

    The message starts with the file and, when there is one, the 1-based line:
    ``"walk.bvh:123: expected 69 numbers, got 68"``. A ``ValueError``, so that code catching
    bad values catches bad files too.

    Attributes
    ----------
    path : str
        The file as given.
    line : int
        1-based line of the problem; 0 when it concerns no particular line.
    reason : str
        The problem, without the file and line.

    Examples
    --------
    >>> from dirinv import MotionFileError
    >>> e = MotionFileError("walk.bvh", 123, "expected 69 numbers, got 68")
    >>> str(e), e.line, isinstance(e, ValueError)
    ('walk.bvh:123: expected 69 numbers, got 68', 123, True)
    >>> str(MotionFileError("x.dat", 0, "unknown motion format"))
    'x.dat: unknown motion format'
    """

    def __init__(self, path: Any, line: int, reason: str) -> None:
        self.path = str(path)
        self.line = int(line)
        self.reason = reason
        where = f"{self.path}:{self.line}" if self.line > 0 else self.path
        super().__init__(f"{where}: {reason}")
