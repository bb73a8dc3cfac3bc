"""The exception types raised by rio3d.

Every problem with input data (a missing file, malformed JSON, a truncated PLY, an unknown
scan id...) is raised as :class:`DatasetError`, which carries the offending path. The command
line turns it into one line on standard error and a non-zero exit status.
"""

from __future__ import annotations

from pathlib import Path


class RioError(Exception):
    """Base class of every error rio3d raises on purpose."""


class UsageError(RioError, ValueError):
    """A command or function was asked for something it does not offer: an unknown method,
    split, preset or mode, or a count out of range. The command line exits with status 2."""


class DatasetError(RioError):
    """Bad or missing input data.

    Attributes:
        path: the file or folder at fault (``None`` when no single file is to blame).
        problem: what is wrong with it, in words.
    """

    def __init__(self, path: str | Path | None, problem: str) -> None:
        self.path = None if path is None else Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path is not None else problem)
