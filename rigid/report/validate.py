"""``validate_report``: check a report against ``rigid/report/schema.json`` (JSON Schema 2020-12)."""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from typing import Any

from rigid.report._sanitize import nonfinite_paths
from rigid.report.errors import ReportError

__all__ = ["validate_report", "report_schema"]


@lru_cache(maxsize=1)
def _schema_text() -> str:
    return resources.files("rigid.report").joinpath("schema.json").read_text(encoding="utf-8")


def report_schema() -> dict[str, Any]:
    """The JSON Schema of ``rigid.report/1`` (a fresh copy)."""
    return json.loads(_schema_text())


@lru_cache(maxsize=1)
def _validator() -> Any:
    import jsonschema

    schema = report_schema()
    cls = jsonschema.validators.validator_for(schema)
    # the schema itself is checked against its metaschema by tests/report/test_schema.py (the
    # file ships with the package); checking it again here would add to every analysis
    return cls(schema, format_checker=cls.FORMAT_CHECKER)


def validate_report(report: Any, *, path: str = "<report>") -> None:
    """Raise :class:`ReportError` unless ``report`` is a valid ``rigid.report/1`` document.

    Parameters
    ----------
    report : object
        The parsed report.
    path : str
        Named in the error message (the file it came from).

    Raises
    ------
    ReportError
        With ``.at``, the JSON path of the first failing field (NaN/Infinity first, since JSON
        Schema cannot see them; then schema errors, the deepest/most specific first).
    """
    bad = nonfinite_paths(report)
    if bad:
        raise ReportError(path, f"not a finite number ({len(bad)} field(s)); JSON has no NaN/Infinity",
                          "write null with a reason", at=bad[0])
    errors = list(_validator().iter_errors(report))
    if errors:
        from jsonschema.exceptions import best_match

        err = best_match(errors)
        at = "/" + "/".join(str(p) for p in err.absolute_path)
        raise ReportError(path, f"not a valid rigid.report/1 document: {err.message}",
                          f"{len(errors)} schema error(s) in all", at=at)
