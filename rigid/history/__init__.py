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

from __future__ import annotations

__all__ = ["History", "HistoryError", "LogOutcome", "open_history", "run_batch", "BatchSummary",
           "analyse_log", "discover_logs", "trend", "RigTrend", "SeriesTrend", "fleet_status",
           "render_trend_html", "render_fleet_html"]

_LAZY = {**dict.fromkeys(("History", "HistoryError", "LogOutcome", "open_history"), "rigid.history.store"),
         "run_batch": "rigid.history.batch", "BatchSummary": "rigid.history.batch",
         "discover_logs": "rigid.history.batch", "analyse_log": "rigid.history.worker",
         "trend": "rigid.history.trend", "RigTrend": "rigid.history.trend", "SeriesTrend": "rigid.history.trend",
         "fleet_status": "rigid.history.trend",
         "render_trend_html": "rigid.history.html", "render_fleet_html": "rigid.history.html"}


from rigid._lazy import lazy_exports  # noqa: E402 - names imported on first use

lazy_exports(__name__, _LAZY)

from typing import TYPE_CHECKING  # noqa: E402 - beside the lazy exports it types

if TYPE_CHECKING:  # what a type checker sees; at run time the names are imported on first use
    from rigid.history.batch import BatchSummary, discover_logs, run_batch
    from rigid.history.html import render_fleet_html, render_trend_html
    from rigid.history.store import History, HistoryError, LogOutcome, open_history
    from rigid.history.trend import RigTrend, SeriesTrend, fleet_status, trend
    from rigid.history.worker import analyse_log
