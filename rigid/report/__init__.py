"""rigid.report: the JSON report ``rigid.report/1``, its schema, health against a baseline,
the self-contained HTML report and the terminal summary.  See ``docs/report.md``.

The names are imported on first use (``rigid._exports``): the small helpers of the package
(``rigid.report._format``, ``rigid.report._names``) do not import pandas."""

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the exports, imported on first use
    from rigid.report.build import SCHEMA_ID, build_report, band_summary  # noqa: F401 - an export
    from rigid.report.validate import validate_report, report_schema  # noqa: F401 - an export
    from rigid.report.health import compare_health, load_report  # noqa: F401 - an export
    from rigid.report.output import write_json, dumps_report  # noqa: F401 - an export
    from rigid.report.html import render_html, html_document  # noqa: F401 - an export
    from rigid.report.summary import summary_text  # noqa: F401 - an export
    from rigid.report.errors import ReportError  # noqa: F401 - an export

from rigid import _exports

__all__, __getattr__, __dir__ = _exports.lazy_package(__name__)
