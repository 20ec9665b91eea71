"""Record a start time in a log already written (``rigid simulate --start-time``).

The time goes where :mod:`rigid.io._start_time` reads it (docs/formats.md): a
``# start_time = ...`` comment line before a CSV header, the Parquet schema metadata entry
``start_time``, an MCAP metadata record ``start_time``, the MDF4 header's start time, the TDMS
root property ``start_time``.  The file is rewritten atomically (a temporary file beside it,
then renamed).
"""

from __future__ import annotations

import datetime as _dt
import gzip
import shutil
from pathlib import Path

from rigid._atomic import special_target, write_atomic

__all__ = ["stamp_start_time"]


def _csv(src: Path, dst: Path, when: _dt.datetime) -> None:
    gz = src.name.lower().endswith(".gz")
    opener = gzip.open if gz else open
    with opener(src, "rb") as fin, opener(dst, "wb") as fout:
        fout.write(f"# start_time = {when.isoformat()}\n".encode())
        shutil.copyfileobj(fin, fout, 1 << 20)


def _parquet(src: Path, dst: Path, when: _dt.datetime) -> None:
    import pyarrow.parquet as pq

    table = pq.read_table(src)
    meta = dict(table.schema.metadata or {})
    meta[b"start_time"] = when.isoformat().encode()
    pq.write_table(table.replace_schema_metadata(meta), dst)


def _mcap(src: Path, dst: Path, when: _dt.datetime) -> None:
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    from rigid.io._mcap import BINARY_ENCODING

    with open(src, "rb") as fin, open(dst, "wb") as fout:
        reader = make_reader(fin)
        summary = reader.get_summary()
        channels = list(summary.channels.values()) if summary is not None else []
        binary = any(c.message_encoding == BINARY_ENCODING for c in channels)
        w = Writer(fout, compression=CompressionType.LZ4) if binary else Writer(fout)
        header = reader.get_header()
        w.start(profile=header.profile, library=header.library)
        ids: dict[int, int] = {}
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id not in ids:
                ids[channel.id] = w.register_channel(topic=channel.topic, message_encoding=channel.message_encoding,
                                                     schema_id=0, metadata=dict(channel.metadata))
            w.add_message(ids[channel.id], log_time=message.log_time, publish_time=message.publish_time,
                          data=message.data, sequence=message.sequence)
        for md in reader.iter_metadata():
            if md.name != "start_time":
                w.add_metadata(md.name, dict(md.metadata))
        w.add_metadata("start_time", {"start_time": when.isoformat()})
        w.finish()


def _mdf(src: Path, dst: Path, when: _dt.datetime) -> None:
    import asammdf

    mdf = asammdf.MDF(str(src))
    try:
        mdf.header.start_time = when
        mdf.save(str(dst), overwrite=True)
    finally:
        mdf.close()


def _tdms(src: Path, dst: Path, when: _dt.datetime) -> None:
    import nptdms
    import numpy as np

    shutil.copyfile(src, dst)
    utc = when.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    with nptdms.TdmsWriter(str(dst), mode="a") as w:  # a segment carrying only the root property
        w.write_segment([nptdms.RootObject(properties={"start_time": np.datetime64(utc, "us")})])


_STAMPS = {"csv": _csv, "csv.gz": _csv, "parquet": _parquet, "mcap": _mcap, "mdf": _mdf, "tdms": _tdms}


def stamp_start_time(path: str | Path, fmt: str, when: _dt.datetime) -> None:
    """Rewrite the log ``path`` (format ``fmt``, :func:`rigid.io.format_of`) with the start time
    ``when`` (timezone-aware) in its metadata."""
    if when.tzinfo is None:
        raise ValueError("`when` must carry its UTC offset")
    src = Path(path)
    if special_target(src):
        raise ValueError(f"{src} is not a regular file: a start time cannot be added to it")
    stamp = _STAMPS[fmt]
    write_atomic(src, lambda tmp: stamp(src, tmp, when))
