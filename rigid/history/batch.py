"""``rigid batch``: analyse every log under some paths into the history database.

Workers (processes, or Dask workers) analyse; the coordinating process alone writes the
database, one transaction per log, as results arrive.  A log already recorded by this rigid
version with the same rig file (same content hashes) is skipped unless ``force``; a bad log is
recorded with its one-line error and the batch goes on.  A failure that is not the log's (the
disk full, a file still being written, a worker process killed) is not recorded: the log is
counted as not analysed and the next batch tries it again.  Killed at any moment, the database
holds every log finished before; a re-run analyses the rest.  Only regular files are read: a
FIFO, a device or a link to one is listed as skipped, never opened.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import stat
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from rigid.exceptions import OptionalDependencyError, RigidError, SweepFormatError
from rigid.history._text import printable
from rigid.history.store import History, LogOutcome, open_history, start_in_utc
from rigid.history.worker import (NotRegularFile, analyse_log, file_kind, rig_sha256_of, run_task, sha256_of,
                                  worker_init)

__all__ = ["run_batch", "BatchSummary", "discover_logs", "find_logs", "EXIT_WORSE", "EXIT_INCOMPLETE",
           "MainGuardMissing", "SMALL_BATCH_BYTES"]

#: exit status of ``rigid batch`` / ``rigid trend`` when a rig turned worse
EXIT_WORSE = 4
#: exit status of ``rigid batch`` when some logs were not analysed (re-run to complete)
EXIT_INCOMPLETE = 5
#: a log's start time before this year is implausible (a logger's clock not set)
PLAUSIBLE_FROM_YEAR = 1990
#: with ``workers=None`` (the default) logs to analyse totalling less than this many bytes are
#: analysed in the calling process: starting worker processes (each imports rigid and loads its
#: compiled kernels) costs more than such a batch gains from them (benchmarks/README.md, "Batch")
SMALL_BATCH_BYTES = 16 * 2**20

#: the environment variable through which a worker process that found itself re-running an
#: unguarded script (multiprocessing's spawn bootstrap) tells the batch so, and its exit status
_GUARD_MARK_ENV = "RIGID_BATCH_MAIN_GUARD_MARK"
_GUARD_EXIT = 78


class MainGuardMissing(RigidError, RuntimeError):
    """``run_batch`` with worker processes was called from a script without an
    ``if __name__ == "__main__":`` guard: every worker process runs the script again when it
    starts (multiprocessing's spawn method), so no worker can start.  A re-run fails the same way."""


def _in_spawn_bootstrap() -> bool:
    """True while a spawned process imports its parent's main script (multiprocessing's own test
    of "the bootstrapping phase", ``multiprocessing.spawn._check_not_importing_main``)."""
    import multiprocessing

    return bool(getattr(multiprocessing.current_process(), "_inheriting", False))


def _refuse_in_spawn_bootstrap() -> None:
    """In a worker process re-running an unguarded script: tell the batch (the marker file) and
    end the process quietly, before any work (no traceback: the batch says what is wrong)."""
    if not _in_spawn_bootstrap():
        return
    mark = os.environ.get(_GUARD_MARK_ENV)
    if mark:
        try:
            with open(mark, "a", encoding="utf-8") as f:
                f.write("1")
        except OSError:
            pass
    raise SystemExit(_GUARD_EXIT)


def _main_script() -> str:
    """The file of the ``__main__`` module (what spawned workers run again), or ``"the main script"``."""
    main = sys.modules.get("__main__")
    return printable(str(getattr(main, "__file__", "") or "the main script"))


def _guard_missing_error() -> MainGuardMissing:
    return MainGuardMissing(
        f"run_batch with worker processes was called at the top level of {_main_script()}, which every worker "
        "process runs again when it starts, so none can: put the call under `if __name__ == \"__main__\":` "
        "(docs/history.md, Python), or pass workers=0 to analyse in this process")


def find_logs(paths: Iterable[str | os.PathLike]) -> tuple[list[str], list[tuple[str, str]]]:
    """Every log file (any format rigid reads) under ``paths``, recursively, sorted, once each,
    and ``(path, why)`` of every log name that is not a regular file (skipped, never opened).

    Raises
    ------
    SweepFormatError
        A path does not exist.
    """
    from rigid.io import format_of

    def is_log(name: str) -> bool:
        try:
            format_of(name)
        except RigidError:
            return False
        return True

    found: dict[str, str] = {}
    skipped: list[tuple[str, str]] = []

    def add(full: str) -> None:
        try:
            mode = os.stat(full).st_mode  # follows a link; never opens the file
        except OSError as e:
            skipped.append((full, f"cannot be read ({e.strerror or e})"))
            return
        if stat.S_ISREG(mode):
            found.setdefault(os.path.realpath(full), full)
        else:
            skipped.append((full, f"{file_kind(mode)}, not a regular file: skipped, never opened"))

    for p in (os.fspath(q) for q in paths):
        if os.path.isdir(p):
            for root, dirs, files in os.walk(p):
                dirs.sort()
                dirs[:] = [d for d in dirs if not d.startswith(".")]
                for f in sorted(files):
                    if is_log(f) and not f.startswith("."):
                        add(os.path.join(root, f))
        elif os.path.lexists(p):
            add(p)
        else:
            raise SweepFormatError(printable(p), "no such file or folder", "check the path")
    return sorted(found.values()), skipped


def discover_logs(paths: Iterable[str | os.PathLike]) -> list[str]:
    """Every log file (any format rigid reads, regular files only) under ``paths``, recursively,
    sorted, once each (:func:`find_logs` without the skipped list).

    Raises
    ------
    SweepFormatError
        A path does not exist.
    """
    return find_logs(paths)[0]


@dataclass(slots=True)
class BatchSummary:
    """What a batch did.

    Attributes
    ----------
    found : int
        Log files found under the paths.
    analysed, failed, skipped : int
        Logs analysed and recorded, recorded as failed, skipped (already in the database, or
        the same content as another file of this batch).
    errors : list of (str, str)
        ``(path, one-line error)`` of every failed log.
    retry : list of (str, str)
        ``(path, why)`` of every log not analysed for a reason outside it (disk full, file
        changing, worker killed, database away): not recorded, the next batch tries again.
    not_files : list of (str, str)
        ``(path, why)`` of every log name that is not a regular file (never opened).
    notes : list of (str, str)
        ``(path, finding)`` of analysed logs with something to check (an implausible start time).
    before, after : dict
        Status of each rig touched before and after the batch.
    worse : list of str
        Rigs whose status got worse (healthy -> look at -> act).
    seconds : float
        Wall time.
    interrupted : bool
        Stopped by Ctrl-C / SIGTERM (what finished is recorded).
    not_run : int
        Logs found and due but not analysed (``retry``, or the batch stopped early).
    """

    found: int = 0
    analysed: int = 0
    failed: int = 0
    skipped: int = 0
    errors: list[tuple[str, str]] = field(default_factory=list)
    before: dict[str, str] = field(default_factory=dict)
    after: dict[str, str] = field(default_factory=dict)
    worse: list[str] = field(default_factory=list)
    seconds: float = 0.0
    interrupted: bool = False
    not_run: int = 0
    retry: list[tuple[str, str]] = field(default_factory=list)
    not_files: list[tuple[str, str]] = field(default_factory=list)
    notes: list[tuple[str, str]] = field(default_factory=list)

    @property
    def exit_status(self) -> int:
        """0; :data:`EXIT_WORSE` (4) when a rig turned worse; else :data:`EXIT_INCOMPLETE` (5)
        when logs were not analysed (a re-run completes the batch)."""
        return EXIT_WORSE if self.worse else EXIT_INCOMPLETE if self.not_run else 0

    def line(self) -> str:
        """The one-line summary."""
        rate = self.analysed + self.failed
        per_min = f", {60 * rate / self.seconds:.1f} logs/min" if self.seconds > 0 and rate else ""
        text = (f"{self.found} logs: {self.analysed} analysed, {self.failed} failed, {self.skipped} skipped "
                f"in {self.seconds:.1f} s{per_min}")
        if self.not_run:
            text += f"; {self.not_run} not analysed (re-run to complete)"
        if self.not_files:
            text += f"; {len(self.not_files)} not regular files skipped"
        if self.worse:
            text += "; worse: " + ", ".join(f"{r} ({self.before.get(r, 'new')} -> {self.after[r]})" for r in self.worse)
        return printable(text)


def _executor(workers: int, dask: str | None) -> tuple[Callable[..., Iterator[LogOutcome]], Callable[[], None]]:
    """``(run(tasks) -> outcomes as they finish, close)`` for the chosen execution."""
    if dask:
        return _dask_executor(dask, workers)
    if workers <= 0:
        return (lambda tasks, kw: (analyse_log(p, s, **kw) for p, s in tasks)), (lambda: None)
    return _pool_executor(workers)


_KILLED = ("the worker process analysing it died (killed, or out of memory?); "
           "it is tried again by the next batch")


def _pool_executor(workers: int, analyse: Callable[..., LogOutcome] = analyse_log,
                   ) -> tuple[Callable[..., Iterator[LogOutcome]], Callable[[], None]]:
    """Worker processes that survive the death of one: when a worker is killed (the OOM killer,
    an operator) the pool is started again; the logs that were being analysed then run one at a
    time, and the one whose worker dies alone is not analysed (tried again by the next batch).
    ``analyse(path, sha256, **kw)``: what a worker runs (a module-level function)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    import tempfile

    ctx = mp.get_context("spawn")
    current: list[ProcessPoolExecutor] = []
    fd, mark = tempfile.mkstemp(prefix="rigid-batch-guard-")  # a worker re-running an unguarded script writes here
    os.close(fd)
    env_before = os.environ.get(_GUARD_MARK_ENV)
    os.environ[_GUARD_MARK_ENV] = mark  # inherited by the workers spawned below

    def close_pools() -> None:
        while current:
            current.pop().shutdown(wait=False, cancel_futures=True)

    def close() -> None:
        close_pools()
        if os.environ.get(_GUARD_MARK_ENV) == mark:
            if env_before is None:
                os.environ.pop(_GUARD_MARK_ENV, None)
            else:
                os.environ[_GUARD_MARK_ENV] = env_before
        with contextlib.suppress(OSError):
            os.unlink(mark)

    def guard_missing() -> bool:
        try:
            return os.path.getsize(mark) > 0
        except OSError:
            return False

    def run(tasks: Sequence[tuple[str, str]], kw: dict) -> Iterator[LogOutcome]:
        pending, alone, blind = list(tasks), list[tuple[str, str]](), 0
        while pending or alone:
            if alone:
                batch = [alone.pop(0)]
            else:
                batch, pending = pending, []
            started: set[str] = set()
            queue = ctx.SimpleQueue()
            close_pools()
            current.append(ProcessPoolExecutor(max_workers=min(workers, len(batch)), mp_context=ctx,
                                               initializer=worker_init, initargs=(queue,)))
            futures = {current[-1].submit(run_task, analyse, p, s, kw): (p, s) for p, s in batch}
            done: set[tuple[str, str]] = set()
            broken = False
            for f in as_completed(futures):
                while not queue.empty():
                    started.add(queue.get())
                try:
                    out = f.result()
                except BrokenProcessPool:
                    broken = True
                    break
                except Exception as e:  # noqa: BLE001 - what analyse_log cannot raise: not the log's verdict
                    out = LogOutcome(path=futures[f][0], sha256=futures[f][1], format="unknown", status="error",
                                     error=f"the worker failed ({type(e).__name__}: {e})", transient=True)
                done.add(futures[f])
                yield out
            if not broken:
                continue
            if guard_missing():
                raise _guard_missing_error()
            while not queue.empty():
                started.add(queue.get())
            unfinished = [t for t in batch if t not in done]
            suspects = [t for t in unfinished if t[0] in started]
            if len(batch) == 1 or len(suspects) == 1:
                culprit = batch[0] if len(batch) == 1 else suspects[0]
                yield LogOutcome(path=culprit[0], sha256=culprit[1], format="unknown", status="error",
                                 error=_KILLED, transient=True)
                pending = [t for t in unfinished if t != culprit] + pending
            elif suspects:  # which one died is not known: each again on its own
                alone += suspects
                pending = [t for t in unfinished if t not in suspects] + pending
            else:  # died before starting any log: once more, then give up
                blind += 1
                if blind >= 2:
                    raise BrokenProcessPool("worker processes die before analysing any log")
                pending = unfinished + pending
        close_pools()

    return run, close


def _result(f: Any, path: str, sha: str) -> LogOutcome:
    try:
        return f.result()
    except Exception as e:  # noqa: BLE001 - a worker that died (Dask's KilledWorker, ...): not the log's verdict
        return LogOutcome(path=path, sha256=sha, format="unknown", status="error", transient=True,
                          error=f"the worker died analysing this log ({type(e).__name__}: {e}); "
                                "it is tried again by the next batch")


def _dask_executor(address: str, workers: int) -> tuple[Callable[..., Iterator[LogOutcome]], Callable[[], None]]:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise OptionalDependencyError("rigid batch --dask", "dask", "dask[distributed]") from None
    cluster = None
    if address == "local":
        import logging

        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout=30)
        except (OSError, TimeoutError) as e:
            raise RigidError(f"--dask {address}: cannot reach the Dask scheduler ({e}); check the address, "
                             "or use --dask local") from None

    def run(tasks: Sequence[tuple[str, str]], kw: dict) -> Iterator[LogOutcome]:
        futures = {client.submit(analyse_log, p, s, pure=False, **kw): (p, s) for p, s in tasks}
        for f in as_completed(list(futures)):
            yield _result(f, *futures[f])

    def close() -> None:
        client.close()
        if cluster is not None:
            cluster.close()

    return run, close


def _progress(total: int, show: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="log", file=sys.stderr, disable=not show, dynamic_ncols=True, leave=False)


def _plan(history: History, files: Sequence[str], force: bool,
          summary: BatchSummary) -> list[tuple[str, str]]:
    """``[(path, sha256)]`` to analyse: not recorded yet by this rigid version with this rig
    file; counts the skipped ones and lists the files that cannot be read now."""
    done = set() if force else history.analysed_keys()
    todo, seen = [], set()
    for p in files:
        try:
            sha = sha256_of(p)
        except NotRegularFile as e:  # replaced since it was listed
            summary.not_files.append((p, str(e.strerror)))
            continue
        except OSError as e:  # not readable now: not the log's verdict
            summary.retry.append((p, f"cannot be read ({e.strerror or e}); it is tried again by the next batch"))
            continue
        try:
            rig_sha = rig_sha256_of(p)
        except (RigidError, OSError):
            rig_sha = ""  # the analysis records what is wrong with it
        if (sha, rig_sha) in done or sha in seen:
            summary.skipped += 1
            continue
        seen.add(sha)
        todo.append((os.path.abspath(p), sha))
    return todo


def _total_bytes(todo: Sequence[tuple[str, str]]) -> int:
    """The logs' total size in bytes (a file that cannot be looked at now counts 0)."""
    total = 0
    for p, _ in todo:
        with contextlib.suppress(OSError):
            total += os.stat(p).st_size
    return total


def _implausible(start: str) -> str:
    """Why a log's start time is implausible ("" when it is not)."""
    utc, _, _ = start_in_utc(start)
    year = int(utc[:4]) if utc[:4].isdigit() else 0
    if not year:
        return ""
    last = _dt.datetime.now(_dt.timezone.utc).year + 1
    if year < PLAUSIBLE_FROM_YEAR:
        return f"its start time {start} is before {PLAUSIBLE_FROM_YEAR}: check the logger's clock"
    if year > last:
        return f"its start time {start} is after {last}: check the logger's clock"
    return ""


def _consume(history: History, todo: Sequence[tuple[str, str]], kw: dict, summary: BatchSummary, *,
             workers: int, dask: str | None, force: bool, show: bool,
             on_outcome: Callable[[LogOutcome], None] | None, t0: float) -> set[str]:
    """Run the analyses and record each outcome as it arrives; the rigs touched."""
    from concurrent.futures.process import BrokenProcessPool

    from rigid.history.store import rig_name

    touched: set[str] = set()
    if not todo:
        return touched
    run, close = _executor(workers, dask)
    bar = _progress(len(todo), show)
    retried, skipped = len(summary.retry), summary.skipped
    try:
        for outcome in run(todo, kw):
            if outcome.transient:
                summary.retry.append((outcome.path, outcome.error))
            elif not history.record(outcome, force=force):  # the same content recorded already (the
                summary.skipped += 1                           # file changed into it since it was listed)
            else:
                if outcome.rig:
                    touched.add(rig_name(outcome.rig))
                if outcome.status == "ok":
                    summary.analysed += 1
                    note = _implausible(outcome.start_time)
                    if note:
                        summary.notes.append((outcome.path, note))
                else:
                    summary.failed += 1
                    summary.errors.append((outcome.path, outcome.error))
            bar.update(1)
            if on_outcome is not None:
                on_outcome(outcome)
    except KeyboardInterrupt as e:
        summary.interrupted = True
        summary.not_run = len(todo) + retried - summary.analysed - summary.failed - (summary.skipped - skipped)
        summary.seconds = time.perf_counter() - t0
        e.summary = summary  # type: ignore[attr-defined]
        raise
    except BrokenProcessPool:
        summary.retry.append(("<workers>", "the worker processes keep dying (out of memory?); re-run to complete"))
    finally:
        bar.close()
        close()
    return touched


def run_batch(paths: Sequence[str | os.PathLike], db: str | os.PathLike, *, workers: int | None = None,
              force: bool = False, reports: str | os.PathLike | None = None, html_reports: bool = True,
              dask: str | None = None, fit: bool = False, progress: bool | None = None,
              on_outcome: Callable[[LogOutcome], None] | None = None) -> BatchSummary:
    """Analyse every log under ``paths`` into the history database ``db``.

    Parameters
    ----------
    paths : sequence of path
        Files and folders (searched recursively for every format rigid reads).
    db : str or PathLike
        A SQLAlchemy URL or a SQLite file path.
    workers : int, optional
        Worker processes; 0 analyses in this process.  Default: in this process when the logs to
        analyse total less than :data:`SMALL_BATCH_BYTES` (16 MiB), else the CPU count.  Worker
        processes are started with the ``spawn`` method, which runs the calling script again in
        each of them: a script calls ``run_batch`` under ``if __name__ == "__main__":``
        (without it, :class:`MainGuardMissing`).
    force : bool
        Re-analyse logs already recorded by this rigid version.
    reports : path, optional
        Write each log's JSON (and HTML, ``html_reports``) report under this folder.
    dask : str, optional
        A Dask scheduler address, or ``"local"`` for a ``LocalCluster`` of ``workers``
        processes on 127.0.0.1 (extra ``rigid[dask]``).
    fit : bool
        Run the output-error refinement for each log (the report's ``fit``; slow).
    progress : bool, optional
        Show a progress bar on stderr (default: when stderr is a terminal).
    on_outcome : callable, optional
        Called with each :class:`LogOutcome` after it is recorded.

    Returns
    -------
    BatchSummary
        ``exit_status`` is 4 when a rig turned worse.  On Ctrl-C the summary so far is
        attached to the KeyboardInterrupt as ``exc.summary``.

    Raises
    ------
    MainGuardMissing
        Worker processes could not start: the calling script has no ``__main__`` guard.
    """
    from rigid.history.trend import STATUS_RANK, fleet_status

    _refuse_in_spawn_bootstrap()
    t0 = time.perf_counter()
    files, not_files = find_logs(paths)
    if not files:
        raise SweepFormatError(printable(", ".join(os.fspath(p) for p in paths)), "no log files found",
                               "logs end in .csv, .csv.gz, .parquet, .mcap, .mf4 or .tdms")
    summary = BatchSummary(found=len(files), not_files=not_files)
    history = open_history(db)
    try:
        todo = _plan(history, files, force, summary)
        due = len(todo) + len(summary.retry) + summary.skipped  # the skipped counted below again
        summary.before = fleet_status(history)
        if workers is None and not dask and _total_bytes(todo) < SMALL_BATCH_BYTES:
            workers = 0  # a small batch: in this process (SMALL_BATCH_BYTES)
        workers = (os.cpu_count() or 1) if workers is None else int(workers)
        workers = min(workers, len(todo)) if not dask else workers
        kw = {"reports_dir": os.path.abspath(reports) if reports else None, "html": html_reports, "fit": fit}
        show = sys.stderr.isatty() if progress is None else progress
        touched = _consume(history, todo, kw, summary, workers=workers, dask=dask, force=force, show=show,
                           on_outcome=on_outcome, t0=t0)
        summary.after = fleet_status(history, sorted(touched | set(summary.before)))
        # worse: a rig now flagged (look at, act) that was not, or less so; a rig whose baseline is
        # still being collected ("not assessed") has not turned worse
        summary.worse = sorted(r for r, s in summary.after.items()
                               if STATUS_RANK[s] > max(STATUS_RANK["not assessed"],
                                                       STATUS_RANK.get(summary.before.get(r, "healthy"), 0)))
    finally:
        history.close()
    summary.not_run = due - summary.analysed - summary.failed - summary.skipped
    summary.seconds = time.perf_counter() - t0
    return summary
