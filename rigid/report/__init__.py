"""rigid.report: the JSON report ``rigid.report/1``, its schema, health against a baseline,
the self-contained HTML report and the terminal summary.  See ``docs/report.md``."""

from rigid.report.build import SCHEMA_ID, band_summary, build_report
from rigid.report.errors import ReportError
from rigid.report.health import compare_health, load_report
from rigid.report.html import html_document, render_html
from rigid.report.output import dumps_report, write_json
from rigid.report.summary import summary_text
from rigid.report.validate import report_schema, validate_report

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
