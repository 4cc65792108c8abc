"""Errors that a user can cause and fix: bad files, bad fields, bad options.

The command line prints an :class:`InputError` as one line (``error: FILE: FIELD: what``)
and exits with status 2; everything else is a bug and keeps its traceback.
"""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
    """A problem with something the user handed us.

    Parameters
    ----------
    message : str
        What is wrong, in words a user can act on.
    source : str or Path, optional
        The file (or option) the problem was found in.
    field : str, optional
        The dotted path of the offending field inside ``source``
        (``"supports.left.vertices[3]"``).
    """

    def __init__(self, message: str, *, source: str | Path | None = None, field: str | None = None):
        self.message = message
        self.source = None if source is None else str(source)
        self.field = field
        super().__init__(self.one_line())

    def one_line(self) -> str:
        parts = [p for p in (self.source, self.field) if p]
        return ": ".join(parts + [self.message])
