"""When a log started: a time stored in the file, else the file's modification time.

Where each format keeps it (``docs/formats.md``):

- CSV / ``.csv.gz``: a line ``# start_time = 2026-06-01T08:00:00+02:00`` among the lines
  before the header, a comment or a preamble line without ``#`` (``start_time;2026-06-01 ...``;
  read here; the table reader itself is not involved).
- Parquet: the schema metadata entry ``start_time``.
- MCAP: a metadata record named ``start_time`` (key ``start_time``, or its only value).
- MDF4: the header's start time (every MDF4 file has one; asammdf writes it).
- TDMS: the root (file) property ``start_time``, else the first channel's ``wf_start_time``.

A time without a UTC offset is taken as UTC.  A stored time that cannot be read is ignored
(the modification time is used and the report says so through ``start_time_from``).
"""

from __future__ import annotations

import datetime as _dt
import gzip
import os
import re

__all__ = ["start_time_of", "parse_start_time"]

#: how many leading lines of a CSV log may carry ``# key = value`` comments
_CSV_HEAD_LINES = 50
_CSV_RE = re.compile(r"^\s*#\s*start_time\s*[=:]\s*(.+?)\s*$")
#: the same key in a preamble line without ``#``, as a logger writes it (``start_time;...``)
_PREAMBLE_RE = re.compile(r"^\s*start_time\s*[=:;,\t]\s*(.+?)\s*[;,\t]*$")


def parse_start_time(value: object) -> str:
    """``value`` as ISO 8601 with its UTC offset, or "" when it is not a time.

    Parameters
    ----------
    value : str, bytes, datetime or numpy.datetime64
        A stored time; a naive time is taken as UTC.

    Returns
    -------
    str
        E.g. ``"2026-06-01T08:00:00+00:00"``; "" when ``value`` cannot be read as a time.
    """
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if hasattr(value, "astype") and type(value).__name__ == "datetime64":  # numpy scalar
        value = str(value)
    if isinstance(value, str):
        text = value.strip().strip("\"'")
        if text.endswith(("Z", "z")):
            text = text[:-1] + "+00:00"
        try:
            value = _dt.datetime.fromisoformat(text)
        except ValueError:
            return ""
    if not isinstance(value, _dt.datetime):
        return ""
    if value.tzinfo is None:
        value = value.replace(tzinfo=_dt.timezone.utc)
    return value.isoformat()


def _csv(path: str) -> str:
    from rigid.exceptions import SweepFormatError
    from rigid.io._csv import _layout

    try:  # the lines before the header (found as the reader finds it); after it is data
        before = _layout(path).skip
    except SweepFormatError:
        before = _CSV_HEAD_LINES
    opener = gzip.open if path.lower().endswith(".gz") else open
    with opener(path, "rb") as f:
        for _ in range(min(before, _CSV_HEAD_LINES)):
            raw = f.readline(1 << 16)
            if not raw:
                break
            line = raw.decode("utf-8-sig", "replace")
            m = _CSV_RE.match(line) or _PREAMBLE_RE.match(line)
            if m:
                found = parse_start_time(m.group(1)) or _plant_stamp(path, m.group(1))
                if found:
                    return found
    return ""


def _plant_stamp(path: str, text: str) -> str:
    """A stamp as plants write it (``14.03.2026 08:15:02,123``: :mod:`rigid.io._stamps`) in
    ISO 8601, "" when it is none or its day/month order cannot be told."""
    import pyarrow as pa

    from rigid.exceptions import SweepFormatError
    from rigid.io._stamps import parse_stamps

    try:
        found = parse_stamps(path, pa.array([text.strip().strip("\"'")]))
    except SweepFormatError:
        return ""
    return parse_start_time(found.start) if found is not None else ""


def _parquet(path: str, opened=None) -> str:  # noqa: ANN001 - a pyarrow.parquet.ParquetFile
    import pyarrow.parquet as pq

    meta = (opened.schema_arrow if opened is not None else pq.read_schema(path)).metadata or {}
    return parse_start_time(meta[b"start_time"]) if b"start_time" in meta else ""


def _mcap(path: str) -> str:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        for md in make_reader(f).iter_metadata():
            if md.name == "start_time" and md.metadata:
                return parse_start_time(md.metadata.get("start_time", next(iter(md.metadata.values()))))
    return ""


def _mdf(path: str) -> str:
    import asammdf

    from rigid.io._quiet import quiet_decoders

    with quiet_decoders():  # a damaged header: the loader says so in one line, asammdf stays quiet
        mdf = asammdf.MDF(path)
    try:
        return parse_start_time(mdf.header.start_time)
    finally:
        mdf.close()


def _tdms(path: str) -> str:
    import nptdms

    from rigid.io._quiet import quiet_decoders

    with quiet_decoders():
        f = nptdms.TdmsFile.read_metadata(path)
    if "start_time" in f.properties:
        return parse_start_time(f.properties["start_time"])
    for group in f.groups():
        for ch in group.channels():
            if "wf_start_time" in ch.properties:
                return parse_start_time(ch.properties["wf_start_time"])
    return ""


_READERS = {"csv": _csv, "csv.gz": _csv, "parquet": _parquet, "mcap": _mcap, "mdf": _mdf, "tdms": _tdms}


def start_time_of(path: str, fmt: str, *, parquet=None) -> tuple[str, str]:  # noqa: ANN001 - ``parquet``: a pyarrow ParquetFile, imported lazily
    """The log's start time and where it came from.

    Parameters
    ----------
    path : str
        The log file.
    fmt : str
        Its format (:func:`rigid.io.format_of`).
    parquet : pyarrow.parquet.ParquetFile, optional
        A Parquet log already opened (its footer is not read again).

    Returns
    -------
    (str, str)
        ``(iso_time, "metadata")`` when the file stores it, else ``(mtime_iso, "mtime")``;
        ``("", "")`` when neither can be read.
    """
    reader = _READERS.get(fmt)
    found = ""
    if reader is not None:
        try:
            found = _parquet(path, parquet) if fmt == "parquet" else reader(path)
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception:  # noqa: BLE001 - a damaged or absent time field falls back to the mtime
            found = ""
    if found:
        return found, "metadata"
    try:
        mtime = os.path.getmtime(path)
    except OSError:
        return "", ""
    return _dt.datetime.fromtimestamp(mtime, tz=_dt.timezone.utc).isoformat(), "mtime"

