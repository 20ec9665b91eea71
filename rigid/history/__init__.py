"""Fleet health: a history database of analyses, batches, trends, forecasts and a fleet page.

``rigid batch`` analyses every log under some folders into the database (in parallel
processes or on a Dask cluster), ``rigid trend`` follows each parameter and mode of a rig over
time (baseline, control limits, change detection, growth and a forecast of when a limit is
crossed) and ``rigid fleet`` puts every rig on one page.  Guide: ``docs/history.md``.

Examples
--------
>>> from rigid.history import open_history, run_batch, trend   # doctest: +SKIP
>>> summary = run_batch(["logs/"], db="fleet.db", workers=2)   # doctest: +SKIP
>>> t = trend(open_history("fleet.db"), "caster 2")            # doctest: +SKIP
>>> print(t.summary())                                          # doctest: +SKIP
"""

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the exports, imported on first use (rigid._exports)
    from rigid.history.store import History, HistoryError, LogOutcome, open_history  # noqa: F401 - an export
    from rigid.history.batch import run_batch, BatchSummary, MainGuardMissing  # noqa: F401 - an export
    from rigid.history.worker import analyse_log  # noqa: F401 - an export
    from rigid.history.batch import discover_logs  # noqa: F401 - an export
    from rigid.history.trend import trend, RigTrend, SeriesTrend, fleet_status  # noqa: F401 - an export
    from rigid.history.html import render_trend_html, render_fleet_html  # noqa: F401 - an export

from rigid import _exports

__all__, __getattr__, __dir__ = _exports.lazy_package(__name__)
