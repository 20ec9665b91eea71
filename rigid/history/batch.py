"""``rigid batch``: analyse every log under some paths into the history database.

Workers (processes, or Dask workers) analyse; the coordinating process alone writes the
database, one transaction per log, as results arrive.  A log already recorded by this rigid
version (same content hash) is skipped unless ``force``; a bad log is recorded with its
one-line error and the batch goes on.  Killed at any moment, the database holds every log
finished before; a re-run analyses the rest.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from rigid.exceptions import OptionalDependencyError, RigidError, SweepFormatError
from rigid.history.store import History, LogOutcome, open_history
from rigid.history.worker import analyse_log, sha256_of, worker_init

__all__ = ["run_batch", "BatchSummary", "discover_logs", "EXIT_WORSE"]

#: exit status of ``rigid batch`` / ``rigid trend`` when a rig turned worse
EXIT_WORSE = 4


def discover_logs(paths: Iterable[str | os.PathLike]) -> list[str]:
    """Every log file (any format rigid reads) under ``paths``, recursively, sorted, once each.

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
    for p in map(os.fspath, paths):
        if os.path.isfile(p):
            found.setdefault(os.path.realpath(p), p)
            continue
        if not os.path.isdir(p):
            raise SweepFormatError(p, "no such file or folder", "check the path")
        for root, dirs, files in os.walk(p):
            dirs.sort()
            dirs[:] = [d for d in dirs if not d.startswith(".")]
            for f in sorted(files):
                if is_log(f) and not f.startswith("."):
                    full = os.path.join(root, f)
                    found.setdefault(os.path.realpath(full), full)
    return sorted(found.values())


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
    before, after : dict
        Status of each rig touched before and after the batch.
    worse : list of str
        Rigs whose status got worse (healthy -> look at -> act).
    seconds : float
        Wall time.
    interrupted : bool
        Stopped by Ctrl-C / SIGTERM (what finished is recorded).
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

    @property
    def exit_status(self) -> int:
        """0, or :data:`EXIT_WORSE` when a rig turned worse."""
        return EXIT_WORSE if self.worse else 0

    def line(self) -> str:
        """The one-line summary."""
        rate = self.analysed + self.failed
        per_min = f", {60 * rate / self.seconds:.1f} logs/min" if self.seconds > 0 and rate else ""
        text = (f"{self.found} logs: {self.analysed} analysed, {self.failed} failed, {self.skipped} skipped "
                f"in {self.seconds:.1f} s{per_min}")
        if self.not_run:
            text += f"; {self.not_run} not analysed (re-run to complete)"
        if self.worse:
            text += "; worse: " + ", ".join(f"{r} ({self.before.get(r, 'new')} -> {self.after[r]})" for r in self.worse)
        return text


def _executor(workers: int, dask: str | None) -> tuple[Callable[..., Iterator[LogOutcome]], Callable[[], None]]:
    """``(run(tasks) -> outcomes as they finish, close)`` for the chosen execution."""
    if dask:
        return _dask_executor(dask, workers)
    if workers <= 0:
        return (lambda tasks, kw: (analyse_log(p, s, **kw) for p, s in tasks)), (lambda: None)
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=worker_init)

    def run(tasks: Sequence[tuple[str, str]], kw: dict) -> Iterator[LogOutcome]:
        futures = {pool.submit(analyse_log, p, s, **kw): (p, s) for p, s in tasks}
        for f in as_completed(futures):
            yield _result(f, *futures[f])

    return run, lambda: pool.shutdown(wait=False, cancel_futures=True)


def _result(f: Any, path: str, sha: str) -> LogOutcome:
    from concurrent.futures.process import BrokenProcessPool

    try:
        return f.result()
    except BrokenProcessPool:
        raise
    except Exception as e:  # noqa: BLE001 - a worker that died on one log: that log failed
        return LogOutcome(path=path, sha256=sha, format="unknown", status="error",
                          error=f"the worker died analysing this log ({type(e).__name__}: {e})")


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


def _plan(history: History, files: Sequence[str], force: bool) -> tuple[list[tuple[str, str]], int]:
    """``[(path, sha256)]`` to analyse, and how many are skipped."""
    done = set() if force else history.analysed()
    todo, seen, skipped = [], set(), 0
    for p in files:
        try:
            sha = sha256_of(p)
        except OSError:
            sha = ""
        if sha and (sha in done or sha in seen):
            skipped += 1
            continue
        seen.add(sha)
        todo.append((p, sha))
    return todo, skipped


def _consume(history: History, todo: Sequence[tuple[str, str]], kw: dict, summary: BatchSummary, *,
             workers: int, dask: str | None, force: bool, show: bool,
             on_outcome: Callable[[LogOutcome], None] | None, t0: float) -> set[str]:
    """Run the analyses and record each outcome as it arrives; the rigs touched."""
    from concurrent.futures.process import BrokenProcessPool

    touched: set[str] = set()
    if not todo:
        return touched
    run, close = _executor(workers, dask)
    bar = _progress(len(todo), show)
    try:
        for outcome in run(todo, kw):
            history.record(outcome, force=force)
            if outcome.rig:
                touched.add(outcome.rig)
            if outcome.status == "ok":
                summary.analysed += 1
            else:
                summary.failed += 1
                summary.errors.append((outcome.path, outcome.error))
            bar.update(1)
            if on_outcome is not None:
                on_outcome(outcome)
    except KeyboardInterrupt as e:
        summary.interrupted = True
        summary.not_run = len(todo) - summary.analysed - summary.failed
        summary.seconds = time.perf_counter() - t0
        e.summary = summary  # type: ignore[attr-defined]
        raise
    except BrokenProcessPool:
        summary.not_run = len(todo) - summary.analysed - summary.failed
        summary.errors.append(("<workers>", "a worker process died (out of memory?); re-run to complete"))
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
        Worker processes (default: the CPU count); 0 analyses in this process.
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
    """
    from rigid.history.trend import STATUS_RANK, fleet_status

    t0 = time.perf_counter()
    files = discover_logs(paths)
    if not files:
        raise SweepFormatError(", ".join(map(os.fspath, paths)), "no log files found",
                               "logs end in .csv, .csv.gz, .parquet, .mcap, .mf4 or .tdms")
    summary = BatchSummary(found=len(files))
    history = open_history(db)
    try:
        todo, summary.skipped = _plan(history, files, force)
        summary.before = fleet_status(history)
        workers = (os.cpu_count() or 1) if workers is None else int(workers)
        workers = min(workers, len(todo)) if not dask else workers
        kw = {"reports_dir": os.fspath(reports) if reports else None, "html": html_reports, "fit": fit}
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
    summary.seconds = time.perf_counter() - t0
    return summary
