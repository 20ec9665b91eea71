"""The report's tables as files engineers file elsewhere: CSV, an XLSX workbook, figure files.

``report_tables(report)`` gives the four tables (parameters, modes, bands, health) as header and
rows; :func:`write_csv_tables` writes one CSV file each, :func:`write_xlsx` one sheet each
(openpyxl, the optional extra ``xlsx``), :func:`write_figures` the report's figures as
PNG or SVG files.  Every file is written atomically.  A report with a data problem has no
parameter, mode or band to write: its tables hold the data problems instead.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rigid._atomic import write_atomic, write_bytes_atomic, write_text_atomic
from rigid.exceptions import RigidError
from rigid.report._names import label_of, mode_names

if TYPE_CHECKING:  # pragma: no cover
    from rigid.diagnose import Diagnosis
    from rigid.io.sweeplog import SweepLog

__all__ = ["report_tables", "write_csv_tables", "write_xlsx", "write_figures", "require_openpyxl", "MissingExtraError",
           "TABLES"]

#: table names, in file/sheet order
TABLES = ("parameters", "modes", "bands", "health")

Table = tuple[list[str], list[list[Any]]]


class MissingExtraError(RigidError):
    """An optional dependency is not installed (the message says how to install it)."""


def _parameters(report: Mapping[str, Any]) -> Table:
    head = ["name", "label", "value", "std", "unit", "reason"]
    rows = [[n, label_of(n), p.get("value"), p.get("std"), p.get("unit", ""), p.get("reason", "")]
            for n, p in (report.get("parameters") or {}).items()]
    return head, rows


def _modes(report: Mapping[str, Any]) -> Table:
    head = ["name", "family", "dof", "freq_hz", "freq_std_hz", "damping_ratio", "excited_by", "reason"]
    rows = []
    for fam in ("mechanical", "integrated"):
        ms = (report.get("modes") or {}).get(fam) or []
        for n, m in zip(mode_names(fam, ms), ms):
            rows.append([n, fam, m.get("dof"), m.get("freq_hz"), m.get("freq_std_hz"), m.get("damping_ratio"),
                         " ".join(m.get("excited_by") or []), m.get("reason", "")])
    return head, rows


def _bands(report: Mapping[str, Any]) -> Table:
    head = ["log", "kind", "f_lo_hz", "f_hi_hz", "severity", "side", "metric", "value", "note"]
    rows = [[b.get("log", report["source"]["path"]), b["kind"], b["f_lo_hz"], b["f_hi_hz"], b["severity"], b["side"],
             (b.get("metric") or {}).get("name"), (b.get("metric") or {}).get("value"), b.get("note", "")]
            for b in report.get("bands") or []]
    return head, rows


def _health(report: Mapping[str, Any]) -> Table:
    head = ["name", "label", "from", "to", "ratio", "unit", "z", "significant", "threshold", "basis", "action"]
    h = report.get("health") or {}
    actions = {d["name"]: d.get("action", "") for d in h.get("drifts") or []}
    rows = [[n, label_of(n), c.get("from"), c.get("to"), c.get("ratio"), c.get("unit", ""), c.get("z"),
             bool(c.get("significant")), c.get("threshold"), c.get("basis", ""), actions.get(n, "")]
            for n, c in (h.get("changes") or {}).items()]
    if h.get("refused"):
        rows.append(["(refused)", h["refused"], None, None, None, "", None, False, None, "", ""])
    return head, rows


def report_tables(report: Mapping[str, Any]) -> dict[str, Table]:
    """``{"parameters": (header, rows), "modes": ..., "bands": ..., "health": ...}`` (SI values).

    A report with a data problem gives one table, ``data_problems``: no result is tabulated.
    """
    if report.get("status") == "data_problem":
        head = ["log", "kind", "channel", "message", "fix"]
        return {"data_problems": (head, [[p.get("log"), p.get("kind"), p.get("channel") or "", p.get("message"),
                                          p.get("fix", "")] for p in report.get("data_problems") or []])}
    return {"parameters": _parameters(report), "modes": _modes(report), "bands": _bands(report),
            "health": _health(report)}


def _csv_text(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for r in rows:
        w.writerow(["" if x is None else repr(x) if isinstance(x, float) else x for x in r])
    return buf.getvalue()


def write_csv_tables(report: Mapping[str, Any], folder: str | Path) -> list[Path]:
    """One CSV file per table in ``folder`` (created if missing): ``parameters.csv``, ``modes.csv``,
    ``bands.csv``, ``health.csv`` (or ``data_problems.csv``).  Floats are written exactly (``repr``);
    an empty cell is a null."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, (head, rows) in report_tables(report).items():
        p = folder / f"{name}.csv"
        write_text_atomic(p, _csv_text(head, rows))
        out.append(p)
    return out


def require_openpyxl() -> Any:
    """The ``openpyxl`` module, or MissingExtraError saying how to install it."""
    try:
        import openpyxl
    except ImportError:
        raise MissingExtraError("--xlsx needs openpyxl, which is not installed; pip install openpyxl "
                                "(or, in rigid's source folder, pip install '.[xlsx]')") from None
    return openpyxl


def write_xlsx(report: Mapping[str, Any], path: str | Path) -> Path:
    """One workbook, one sheet per table (needs openpyxl: ``pip install openpyxl``)."""
    wb = require_openpyxl().Workbook()
    wb.remove(wb.active)
    for name, (head, rows) in report_tables(report).items():
        ws = wb.create_sheet(name)
        ws.append(list(head))
        for r in rows:
            ws.append(list(r))
    path = Path(path)
    write_atomic(path, lambda tmp: wb.save(str(tmp)))
    return path


def write_figures(report: Mapping[str, Any], log: "SweepLog", diagnosis: "Diagnosis | None", folder: str | Path,
                  *, fmt: str = "png", prefix: str = "") -> tuple[list[Path], dict[str, str]]:
    """The HTML report's figures of ``log`` as files ``<folder>/<prefix><id>.<fmt>`` (``fmt``:
    ``"png"`` or ``"svg"``; ``prefix``: e.g. the log's stem and a dash, so that the figures of
    every log of a joint run can share a folder).

    Returns
    -------
    (list of Path, dict)
        The files written, and ``{figure id: why it was not drawn}`` for the figures the log
        cannot support.
    """
    from rigid.diagnose.flags import mode_list
    from rigid.report import _figures
    from rigid.report._plot import finish, svg

    if fmt not in ("png", "svg"):
        raise ValueError(f"fmt must be 'png' or 'svg', not {fmt!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    modes = mode_list(report.get("modes"))
    written, skipped = [], {}
    for fid, _title, alt, fn in _figures.FIGURES:
        try:
            chart, _caption = fn(log, diagnosis, modes)
        except (_figures.FigureSkipped, RigidError) as exc:
            skipped[fid] = str(exc)
            continue
        if fmt == "svg":  # the report's own SVG, as a file
            data = svg(chart, fid, alt, standalone=True).encode("utf-8")
        else:             # the same figure drawn by matplotlib's raster backend
            buf = io.BytesIO()
            finish(chart)
            chart.savefig(buf, format="png", metadata={"Software": None})
            data = buf.getvalue()
        p = folder / f"{prefix}{fid.removeprefix('fig-')}.{fmt}"
        write_bytes_atomic(p, data)
        written.append(p)
    return written, skipped
