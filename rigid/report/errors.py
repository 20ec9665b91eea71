"""The report stage's error: a report (or a baseline) that is not a valid ``rigid.report/1``."""

from __future__ import annotations

from rigid.exceptions import RigidError

__all__ = ["ReportError"]


class ReportError(RigidError, ValueError):
    """A report or baseline file is not a valid ``rigid.report/1`` document.

    Parameters
    ----------
    path : str
        The file (or ``"<report>"`` for an in-memory report).
    problem : str
        What was found.
    fix : str, optional
        What the user can do.
    at : str, optional
        JSON path of the offending field, e.g. ``"/parameters/mass_kg/value"``.
    """

    def __init__(self, path: str, problem: str, fix: str = "", *, at: str | None = None) -> None:
        self.path = str(path)
        self.problem = problem
        self.fix = fix
        self.at = at
        msg = self.path + (f", at {at}" if at else "") + f": {problem}"
        if fix:
            msg += f"; {fix}"
        super().__init__(msg)
