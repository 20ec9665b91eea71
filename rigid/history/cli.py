"""The ``rigid batch``, ``rigid trend`` and ``rigid fleet`` commands (added to the parser by
:func:`add_commands`; exit status 0, 1 data or database problem, 2 bad usage, 4 a rig turned
worse / is not healthy, 5 (batch) some logs were not analysed: re-run to complete).

Names are data: every rig name, file name and message printed goes through
:func:`rigid.history._text.printable`, so that none can forge a line of output."""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_commands", "cmd_batch", "cmd_trend", "cmd_fleet"]


#: the exception class the ``rigid`` entry point turns into exit status 2 (set by add_commands)
_USAGE_ERROR: type[Exception] | None = None


def _usage(msg: str) -> Exception:
    if _USAGE_ERROR is not None:
        return _USAGE_ERROR(msg)
    from rigid.cli import UsageError

    return UsageError(msg)


def _workers(text: str | None) -> int | None:
    if text is None:
        return None
    try:
        n = int(text)
    except ValueError:
        raise _usage(f"--workers {text!r}: expected a whole number of processes (0: in this process)") from None
    if n < 0:
        raise _usage(f"--workers {text!r} must be >= 0")
    return n


def _check_out(path: str | None, what: str) -> Path | None:
    if path is None:
        return None
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise _usage(f"{what} {p}: the folder {parent} does not exist")
    if p.is_dir():
        raise _usage(f"{what} {p} is a folder; give a file name")
    return p


def _say(*parts: object) -> None:
    """Print one line, every part on it escaped (no newline or control character of a name)."""
    from rigid.history._text import printable

    print("".join(printable(p) for p in parts))


def _not_stdout(path: str | None, what: str) -> str | None:
    """``path``, refusing ``-`` where stdout is not an output (it would be a file named "-")."""
    if path == "-":
        raise _usage(f"{what} -: this output cannot go to stdout; give a file name")
    return path


def _sigterm_as_interrupt() -> None:
    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (an embedding application): leave it alone
        pass


def cmd_batch(args: argparse.Namespace) -> int:
    from rigid.history.batch import run_batch

    workers = _workers(args.workers)
    if args.reports is not None:
        rep = Path(args.reports)
        if rep.exists() and not rep.is_dir():
            raise _usage(f"--reports {rep} is a file; give a folder")
        rep.mkdir(parents=True, exist_ok=True)
    _sigterm_as_interrupt()
    try:
        s = run_batch(args.paths, args.db, workers=workers, force=args.force, reports=args.reports,
                      dask=args.dask, fit=args.fit, progress=None if not args.quiet else False)
    except KeyboardInterrupt as e:
        so_far = getattr(e, "summary", None)
        if so_far is not None:
            print(f"rigid batch: interrupted; recorded so far: {so_far.line()}", file=sys.stderr)
        raise
    for path, err in s.errors:
        _say("  failed: ", err) if err.startswith(path) else _say("  failed: ", path, ": ", err)
    for path, why in s.retry:
        _say("  not analysed: ", path, ": ", why)
    for path, why in s.not_files:
        _say("  skipped: ", path, ": ", why)
    for path, note in s.notes:
        _say("  note: ", path, ": ", note)
    _say(s.line())
    return s.exit_status


def _open(db: str):  # noqa: ANN202 - a History; rigid.history.store is imported inside (CLI start-up)
    from rigid.history.store import open_history

    return open_history(db, create=False)


def _escaped(t: Any) -> Any:
    """A :class:`~rigid.history.trend.RigTrend` whose texts (rig name, problem, reason, series
    labels and messages) are each on one line, for its multi-line :meth:`summary`."""
    from dataclasses import replace

    from rigid.history._text import printable

    series = tuple(replace(s, label=printable(s.label), message=printable(s.message), reason=printable(s.reason))
                   for s in t.series)
    return replace(t, rig=printable(t.rig), problem=printable(t.problem), reason=printable(t.reason), series=series)


def _baseline_options(args: argparse.Namespace) -> dict[str, Any]:
    """``--baseline-logs N`` / ``--baseline-until DATE`` (``rigid trend`` and ``rigid fleet``)."""
    n = None
    if args.baseline_logs is not None:
        try:
            n = int(args.baseline_logs)
        except ValueError:
            raise _usage(f"--baseline-logs {args.baseline_logs!r}: expected a whole number of logs") from None
        if n < 4:
            raise _usage("--baseline-logs must be at least 4 (a baseline needs 4 values)")
    return {"baseline_logs": n or None, "baseline_until": args.baseline_until}


def cmd_trend(args: argparse.Namespace) -> int:
    from rigid.history.html import render_trend_html
    from rigid.history.trend import trend
    from rigid.history._text import printable

    to_stdout = args.json == "-"  # --json -: stdout carries the JSON only, the summary goes to stderr
    html_out = _check_out(_not_stdout(args.html, "--html"), "--html")
    json_out = None if to_stdout else _check_out(args.json, "--json")
    kw = _baseline_options(args)
    with _open(args.db) as h:
        t = trend(h, args.rig, **kw)
        logs = h.logs(args.rig) if html_out is not None else None
    text = sys.stderr if to_stdout else sys.stdout
    print(_escaped(t).summary(), file=text)
    body = json.dumps(t.to_json(), indent=1, allow_nan=False) + "\n" if to_stdout or json_out else ""
    if json_out is not None:
        from rigid._atomic import write_text_atomic

        write_text_atomic(json_out, body)
        print("wrote " + printable(json_out), file=text)
    if html_out is not None:
        render_trend_html(t, html_out, logs=logs)
        print("wrote " + printable(html_out), file=text)
    if to_stdout:
        sys.stdout.write(body)
        sys.stdout.flush()
    return 4 if t.status != "healthy" else 0


def cmd_fleet(args: argparse.Namespace) -> int:
    import os

    from rigid.history.html import render_fleet_html, rig_status, verdict_status
    from rigid.history.trend import fleet_trends

    out = _check_out(_not_stdout(args.html, "--html"), "--html")
    assert out is not None  # --html is required
    kw = _baseline_options(args)
    with _open(args.db) as h:
        trends = fleet_trends(h, **kw)  # a rig with a bad [limits] entry is "look at", the others go on
        latest = {t.rig: h.logs(t.rig) for t in trends}
        url = h.url
    render_fleet_html(trends, out, latest=latest, db=url)
    shown = {t.rig: rig_status(t, latest[t.rig]) for t in trends}
    for t in trends:
        ok = latest[t.rig][latest[t.rig]["status"] == "ok"]
        last = ok.iloc[-1] if len(ok) else None
        v = None if last is None else verdict_status(str(last["verdict"] or ""))
        report = "" if v in (None, "healthy") else \
            f"latest report: {v} ({os.path.basename(str(last['path']))})"  # type: ignore[index]
        if t.problem:
            _say(t.rig, ": look at: ", t.problem)   # the rig file to fix: the one thing to say
        elif t.flagged() or t.reason:  # the trend's finding first, the latest report's verdict after it
            _say(t.rig, ": ", t.status, " - ", t.flagged()[0].message if t.flagged() else t.reason,
                 f"; {report}" if report else "")
        else:                          # nothing in the trend: the latest report's verdict is the news
            _say(t.rig, ": ", shown[t.rig], f" - {report}; trend: {t.status}" if report else "")
    _say("wrote ", out)
    return 4 if any(v != "healthy" for v in shown.values()) else 0


def add_commands(sub: Any, usage_error: type[Exception] | None = None) -> None:
    """Add ``batch``, ``trend`` and ``fleet`` to the ``rigid`` sub-command parser.

    Parameters
    ----------
    sub : argparse sub-parsers action
        ``ArgumentParser.add_subparsers()`` of the ``rigid`` parser.
    usage_error : exception class, optional
        What the entry point reports as bad usage (exit status 2).
    """
    global _USAGE_ERROR
    if usage_error is not None:
        _USAGE_ERROR = usage_error
    p = sub.add_parser("batch", help="analyse every log under some folders into a history database")
    p.add_argument("paths", nargs="+", metavar="PATH", help="log files and folders (searched recursively)")
    p.add_argument("--db", required=True, metavar="URL", help="history database: a SQLite file or a SQLAlchemy URL")
    p.add_argument("--workers", metavar="N", help="worker processes (0: in this process; default: in this process for logs totalling "
                   "under 16 MiB, else the CPU count)")
    p.add_argument("--force", action="store_true", help="re-analyse logs already in the database")
    p.add_argument("--reports", metavar="DIR", help="write each log's JSON and HTML report under DIR")
    p.add_argument("--dask", metavar="ADDRESS", help="run on a Dask cluster (scheduler address, or 'local')")
    p.add_argument("--fit", action="store_true", help="also run the output-error refinement (slow; the report's fit)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_batch)

    p = sub.add_parser("trend", help="a rig's parameters and modes against time, changes and forecasts")
    p.add_argument("rig", metavar="RIG", help="the rig's name ([rig] name of its rig file)")
    p.add_argument("--db", required=True, metavar="URL", help="history database (rigid batch --db)")
    p.add_argument("--html", metavar="OUT.html", help="write the trend page here")
    p.add_argument("--json", metavar="OUT.json", help="write the trend as JSON here ('-': to stdout, the summary "
                   "then goes to stderr)")
    _add_baseline_options(p)
    p.set_defaults(func=cmd_trend)

    p = sub.add_parser("fleet", help="one page with every rig: status, what changed, trends")
    p.add_argument("--db", required=True, metavar="URL", help="history database (rigid batch --db)")
    p.add_argument("--html", required=True, metavar="OUT.html", help="write the fleet page here (and each rig's "
                   "trend page in the folder OUT_trends beside it, linked both ways)")
    _add_baseline_options(p)
    p.set_defaults(func=cmd_fleet)


def _add_baseline_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--baseline-logs", metavar="N", help="the first N logs form the baseline (default 8); until "
                   "there are N, a rig is 'not assessed' unless a limit or a growth already shows")
    g.add_argument("--baseline-until", metavar="DATE", help="the logs up to DATE (ISO 8601) form the baseline")

