"""rigid.report: the JSON report ``rigid.report/1``, its schema, health against a baseline,
the self-contained HTML report and the terminal summary.  See ``docs/report.md``."""

from rigid._lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("SCHEMA_ID", "band_summary", "build_report"), "rigid.report.build"),
    "ReportError": "rigid.report.errors",
    **dict.fromkeys(("compare_health", "load_report"), "rigid.report.health"),
    **dict.fromkeys(("html_document", "render_html"), "rigid.report.html"),
    **dict.fromkeys(("dumps_report", "write_json"), "rigid.report.output"),
    "summary_text": "rigid.report.summary",
    **dict.fromkeys(("report_schema", "validate_report"), "rigid.report.validate"),
}

__all__ = [
    "SCHEMA_ID",
    "build_report",
    "band_summary",
    "validate_report",
    "report_schema",
    "compare_health",
    "load_report",
    "write_json",
    "dumps_report",
    "render_html",
    "html_document",
    "summary_text",
    "ReportError",
]
lazy_exports(__name__, _EXPORTS)  # names imported on first use (rigid._lazy)

from typing import TYPE_CHECKING  # noqa: E402 - beside the lazy exports it types

if TYPE_CHECKING:  # what a type checker sees; at run time the names are imported on first use
    from rigid.report.build import SCHEMA_ID, band_summary, build_report
    from rigid.report.errors import ReportError
    from rigid.report.health import compare_health, load_report
    from rigid.report.html import html_document, render_html
    from rigid.report.output import dumps_report, write_json
    from rigid.report.summary import summary_text
    from rigid.report.validate import report_schema, validate_report
