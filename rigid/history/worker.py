"""Analyse one log where a batch runs it (a worker process, a Dask worker or in-process).

:func:`analyse_log` never raises for a bad log: it returns a :class:`LogOutcome` with
``status="error"`` and the one-line error.  A failure that is not the log's (the disk full
while writing a report, the file changing while it is read, a file that cannot be opened) is
``transient``: not recorded, tried again by the next batch.  It never writes the database (the
coordinating process does); it writes the per-log reports when asked to, always inside the
reports folder (names are data: :func:`rigid.history._text.safe_filename`).
"""

from __future__ import annotations

import errno
import hashlib
import os
import stat
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rigid.exceptions import RigidError
from rigid.history._text import printable, safe_filename
from rigid.history.store import LogOutcome

__all__ = ["analyse_log", "worker_init", "sha256_of", "rig_sha256_of", "NotRegularFile", "file_kind"]


class NotRegularFile(OSError):
    """A path that is not a regular file (a FIFO, a device, a socket): never read."""


def file_kind(mode: int) -> str:
    """What a ``st_mode`` is, in words ("a FIFO", "a character device", ...)."""
    for test, words in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                        (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
                        (stat.S_ISDIR, "a folder")):
        if test(mode):
            return words
    return "not a regular file"


def sha256_of(path: str) -> str:
    """SHA-256 of the file's bytes (the log's identity in the history database): the same digest
    as the log's ``Source.sha256``.

    The file is opened without blocking and hashed only when it is a regular file: a FIFO or a
    symbolic link to a device raises :class:`NotRegularFile` at once instead of hanging.
    """
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise NotRegularFile(errno.EINVAL, f"{file_kind(mode)}, not a regular file: never read", path)
        with os.fdopen(fd, "rb", buffering=0, closefd=False) as f:
            return hashlib.file_digest(f, "sha256").hexdigest()
    finally:
        os.close(fd)


def rig_sha256_of(path: str) -> str:
    """SHA-256 of the log's rig file (``<stem>.rig.toml`` beside it), "" when there is none (the
    rig is embedded in the log, whose hash covers it)."""
    from rigid.io import sidecar_rig_path

    side = sidecar_rig_path(path)
    try:
        return sha256_of(side)
    except FileNotFoundError:
        return ""
    except NotRegularFile as e:  # the reader would block on it: the log's own problem, recorded
        raise RigidError(f"{printable(side)}: the rig file is {e.strerror}; "
                         "put the rig file itself there") from None


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return text[:500]


class _Transient(Exception):
    """A failure that is not the log's: not recorded, the next batch tries again."""


def _rig_hint(path: str) -> tuple[str, dict]:
    """The rig name and limits from the sidecar rig file, for a log that did not load."""
    from rigid.io import read_rig, sidecar_rig_path

    side = sidecar_rig_path(path)
    try:
        if not stat.S_ISREG(os.stat(side).st_mode):  # a FIFO would block the reader
            return "", {}
        rig = read_rig(side)
    except (RigidError, OSError):
        return "", {}
    return rig.name, _limits_of(rig)


def _limits_of(rig: Any) -> dict:
    extra = getattr(rig, "extra", None) or {}
    lim = extra.get("limits") if hasattr(extra, "get") else None
    return {str(k): v for k, v in dict(lim).items()} if lim is not None and hasattr(lim, "items") else {}


def report_paths(reports_dir: str, rig: str, path: str, sha: str) -> tuple[Path, Path]:
    """``(json, html)`` report paths of a log: ``DIR/<rig>/<stem>.<hash8>.report.*``, the rig
    name and the file stem made safe file names, so that no name leaves ``DIR``."""
    from rigid.io import log_stem

    root = Path(reports_dir).resolve()
    folder = root / safe_filename(rig or "rig")
    stem = f"{safe_filename(log_stem(path))}.{sha[:8]}"
    json_out, html_out = folder / f"{stem}.report.json", folder / f"{stem}.report.html"
    if json_out.parent.parent != root:  # pragma: no cover - safe_filename gives one component
        raise RigidError(f"{printable(rig)}: the rig name gives no file name inside --reports {root}")
    return json_out, html_out


def _write_reports(res: Any, reports_dir: str, rig: str, path: str, sha: str, html: bool) -> tuple[str, str]:
    from rigid.report import render_html, write_json

    json_out, html_path = report_paths(reports_dir, rig, path, sha)
    try:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        write_json(res.report, json_out)
        html_out = ""
        if html:
            html_out = str(html_path)
            render_html(res.report, list(res.logs), res.diagnoses[0], path=html_out)
    except OSError as e:  # the disk full, the folder gone: not the log's fault
        raise _Transient(f"cannot write its report under {reports_dir} ({e.strerror or e}); "
                         "free space or fix the folder, then re-run") from None
    return str(json_out), html_out


def _fingerprint(path: str) -> tuple[int, int, int, int]:
    """What changes when a file is rewritten: (size, modification time, inode, change time)."""
    st = os.stat(path)
    return st.st_size, st.st_mtime_ns, st.st_ino, st.st_ctime_ns


#: reads of a log that changes while it is read, before it is left to the next batch
READ_TRIES = 3
#: seconds between two reads of a log that changed while it was read
_SETTLE_S = 0.5


def _hash_or_empty(path: str) -> str:
    try:
        return sha256_of(path)
    except OSError:
        return ""


class _Changed(_Transient):
    """The log (or its rig file) changed while it was read: what was read has no hash."""


def _load_stable(path: str, planned: str, ident: dict[str, str]) -> Any:
    """The log, read while neither it nor its rig file changed: size, times and content hash
    taken before and after the read agree (else read again, up to :data:`READ_TRIES` times,
    then :class:`_Changed`); ``ident`` gets the ``sha256`` and ``rig_sha256`` of what was read
    (also when the read fails).  A load error of a file that changed while it was read is read
    again too (the error may be the half-written file's)."""
    from rigid.io import load_sweep

    for attempt in range(READ_TRIES):
        if attempt:
            time.sleep(_SETTLE_S)
        before = _fingerprint(path)
        ident["sha256"] = sha = planned if attempt == 0 and planned else sha256_of(path)
        ident["rig_sha256"] = rig_sha = rig_sha256_of(path)
        try:
            log = load_sweep(path)
        except RigidError:
            if _fingerprint(path) != before or sha256_of(path) != sha:
                continue  # the error may be the change's: read again
            raise
        read = log.source.sha256 or sha256_of(path)  # the hash of the bytes the loader read
        if _fingerprint(path) == before and read == sha and rig_sha256_of(path) == rig_sha:
            return log
    raise _Changed(f"the file changed while it was read, {READ_TRIES} times (still being written?); "
                   "it is analysed by the next batch")


def analyse_log(path: str, sha256: str = "", *, reports_dir: str | None = None, html: bool = True,
                fit: bool = False) -> LogOutcome:
    """Load and analyse one log; never raises for a bad log.

    The log is read while it does not change: size, times and content hash before and after
    the read must agree (the hash recorded is the hash of the bytes analysed); a log that keeps
    changing is a transient failure (the next batch tries it), never stored under a hash it does
    not have.

    Parameters
    ----------
    path : str
        The log file; its rig file is ``<log stem>.rig.toml`` beside it (or embedded).
    sha256 : str, optional
        The file's hash when it was listed (checked again; computed when not given).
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
    from rigid.io import format_of
    from rigid.io._start_time import start_time_of
    from rigid.pipeline import analyze

    t0 = time.perf_counter()
    fmt, ident = "", {"sha256": sha256, "rig_sha256": ""}
    try:
        fmt = format_of(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # validation notes reach the report; nothing on stderr
            log = _load_stable(path, sha256, ident)
            sha, rig_sha = ident["sha256"], ident["rig_sha256"]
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
                          report_json=rj, report_html=rh, rig_sha256=rig_sha)
    except (KeyboardInterrupt, SystemExit):
        raise
    except (_Transient, OSError, MemoryError) as e:  # not the log's fault: not recorded, tried again
        err = _one_line(e) if not isinstance(e, MemoryError) else "out of memory analysing it"
        return LogOutcome(path=path, sha256=ident["sha256"], format=fmt or "unknown", status="error", error=err,
                          seconds=time.perf_counter() - t0, rig_sha256=ident["rig_sha256"], transient=True)
    except Exception as e:  # noqa: BLE001 - one bad log never stops the batch
        err = _one_line(e) if isinstance(e, RigidError) else f"internal error ({type(e).__name__}: {_one_line(e)})"
        rig, limits = _rig_hint(path)
        start, start_from = start_time_of(path, fmt) if fmt else ("", "")
        # the hashes of the bytes that failed (the file may have changed since it was listed)
        return LogOutcome(path=path, sha256=ident["sha256"] or _hash_or_empty(path), format=fmt or "unknown", rig=rig,
                          limits=limits, start_time=start, start_time_from=start_from, status="error", error=err,
                          seconds=time.perf_counter() - t0, rig_sha256=ident["rig_sha256"])


#: where a worker process says which log it starts (set by :func:`worker_init`)
_STARTED: Any = None


def run_task(analyse: Callable[..., LogOutcome], path: str, sha256: str, kw: dict[str, Any]) -> LogOutcome:
    """``analyse(path, sha256, **kw)`` (:func:`analyse_log`) in a batch worker process, saying
    first which log it starts (so that the coordinator knows which log a killed worker was
    analysing)."""
    if _STARTED is not None:
        _STARTED.put(path)
    return analyse(path, sha256, **kw)


def worker_init(started: Any = None) -> None:
    """Initialiser of a batch worker process: Ctrl-C is the coordinator's to handle, and the
    worker ends when the coordinator is gone (killed), instead of lingering.  ``started``: a
    ``multiprocessing.SimpleQueue`` that :func:`run_task` tells each log it starts."""
    import signal
    import threading

    global _STARTED
    _STARTED = started
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="rigid-parent-watch", daemon=True).start()
