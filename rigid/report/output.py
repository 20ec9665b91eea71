"""Writing the JSON report: atomic, strict JSON, stable layout."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rigid._atomic import write_text_atomic
from rigid.report.errors import ReportError
from rigid.report.validate import validate_report

__all__ = ["write_json", "dumps_report"]


def dumps_report(report: dict[str, Any]) -> str:
    """The report as strict JSON text (``indent=2``, no NaN/Infinity, trailing newline).

    Keys keep the order :func:`build_report` gives them (contract order first, fixed order
    inside), which is deterministic; ``sort_keys`` is not used so that ``schema`` stays on top.
    """
    try:
        return json.dumps(report, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    except (ValueError, TypeError) as exc:
        raise ReportError("<report>", f"cannot be written as strict JSON ({exc})",
                          "build it with rigid.report.build_report") from None


def write_json(report: dict[str, Any], path: str | Path, *, validate: bool = True) -> Path:
    """Write ``report`` to ``path`` atomically (a failure leaves any existing file untouched).

    Parameters
    ----------
    report : dict
    path : str or Path
    validate : bool
        Check against the schema first (:func:`validate_report`).

    Returns
    -------
    Path
        The written file.
    """
    path = Path(path)
    if validate:
        validate_report(report)
    text = dumps_report(report)
    write_text_atomic(path, text)
    return path
