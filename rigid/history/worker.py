"""Analyse one log where a batch runs it (a worker process, a Dask worker or in-process).

:func:`analyse_log` never raises for a bad log: it returns a :class:`LogOutcome` with
``status="error"`` and the one-line error.  It never writes the database (the coordinating
process does); it writes the per-log reports when asked to.
"""

from __future__ import annotations

import os
import re
import time
import warnings
from pathlib import Path
from typing import Any

from rigid.exceptions import RigidError
from rigid.history.store import LogOutcome

__all__ = ["analyse_log", "worker_init", "sha256_of"]


def sha256_of(path: str) -> str:
    """SHA-256 of the file's bytes (the log's identity in the history database): the same digest
    as the log's ``Source.sha256``."""
    from rigid.io.load import file_sha256

    return file_sha256(path)


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return text[:500]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "rig"


def _rig_hint(path: str) -> tuple[str, dict]:
    """The rig name and limits from the sidecar rig file, for a log that did not load."""
    from rigid.io import read_rig, sidecar_rig_path

    side = sidecar_rig_path(path)
    if not os.path.isfile(side):
        return "", {}
    try:
        rig = read_rig(side)
    except RigidError:
        return "", {}
    return rig.name, _limits_of(rig)


def _limits_of(rig: Any) -> dict:
    extra = getattr(rig, "extra", None) or {}
    lim = extra.get("limits") if hasattr(extra, "get") else None
    return {str(k): v for k, v in dict(lim).items()} if hasattr(lim, "items") else {}


def _write_reports(res: Any, reports_dir: str, rig: str, path: str, sha: str, html: bool) -> tuple[str, str]:
    from rigid.io import log_stem
    from rigid.report import render_html, write_json

    folder = Path(reports_dir) / _slug(rig)
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{log_stem(path)}.{sha[:8]}"
    json_out = folder / f"{stem}.report.json"
    write_json(res.report, json_out)
    html_out = ""
    if html:
        html_out = str(folder / f"{stem}.report.html")
        render_html(res.report, list(res.logs), res.diagnoses[0], path=html_out)
    return str(json_out), html_out


def analyse_log(path: str, sha256: str = "", *, reports_dir: str | None = None, html: bool = True,
                fit: bool = False) -> LogOutcome:
    """Load and analyse one log; never raises for a bad log.

    Parameters
    ----------
    path : str
        The log file; its rig file is ``<log stem>.rig.toml`` beside it (or embedded).
    sha256 : str, optional
        The file's hash if already known (else computed).
    reports_dir : str, optional
        Write ``<rig>/<stem>.<hash8>.report.json`` (and ``.html``) under this folder.
    html : bool
        With ``reports_dir``: write the HTML report too.
    fit : bool
        Run the output-error refinement (the report's ``fit``); slow, off by default.

    Returns
    -------
    LogOutcome
    """
    from rigid.io import format_of, load_sweep
    from rigid.io._start_time import start_time_of
    from rigid.pipeline import analyze

    t0 = time.perf_counter()
    fmt = ""
    try:
        fmt = format_of(path)
        sha = sha256 or sha256_of(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # validation notes reach the report; nothing on stderr
            log = load_sweep(path)
            rig = log.rig.name if log.rig is not None else ""
            if not rig:
                raise RigidError(f"{path}: the rig file gives no [rig] name; add name = \"...\" under [rig] "
                                 "so the log joins its rig's history")
            res = analyze([log], output_error=fit)
        rj, rh = _write_reports(res, reports_dir, rig, path, sha, html) if reports_dir else ("", "")
        src = log.source
        return LogOutcome(path=path, sha256=sha, format=fmt, rig=rig, limits=_limits_of(log.rig),
                          start_time=src.start_time, start_time_from=src.start_time_from, status="ok",
                          report=res.report, seconds=time.perf_counter() - t0, timings=dict(res.timings),
                          report_json=rj, report_html=rh)
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as e:  # noqa: BLE001 - one bad log never stops the batch (MemoryError included)
        err = _one_line(e) if isinstance(e, (RigidError, OSError)) else f"internal error ({type(e).__name__}: {_one_line(e)})"
        try:
            sha = sha256 or sha256_of(path)
        except OSError:
            sha = ""
        rig, limits = _rig_hint(path)
        start, start_from = start_time_of(path, fmt) if fmt else ("", "")
        return LogOutcome(path=path, sha256=sha, format=fmt or "unknown", rig=rig, limits=limits,
                          start_time=start, start_time_from=start_from, status="error", error=err,
                          seconds=time.perf_counter() - t0)


def worker_init() -> None:
    """Initialiser of a batch worker process: Ctrl-C is the coordinator's to handle, and the
    worker ends when the coordinator is gone (killed), instead of lingering."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="rigid-parent-watch", daemon=True).start()
