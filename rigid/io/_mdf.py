"""MDF4 logs via asammdf (optional extra ``rigid[mdf]``).

Layout written: one channel group; the master channel holds ``t`` in seconds; every other
channel is a float64 signal with its unit in the channel's unit field; the rig description is an
embedded attachment named ``rig.toml``.  Reading takes every non-master channel (only the
selected ones are loaded); channels of several groups must share the same time stamps.  Before
a sample is read, the record counts the channel groups declare, and the decompressed sizes their
data blocks declare, are checked against the memory budget (:mod:`rigid.io._budget`).
"""

from __future__ import annotations

import os
import struct
import zlib
from types import ModuleType

import numpy as np

from rigid.exceptions import DataQualityError, OptionalDependencyError, SweepFormatError
from rigid.io._budget import _gb
from rigid.io._table import RawTable, Selector
from rigid.units import split_unit, unit_factor

__all__ = ["read_mdf", "write_mdf"]

RIG_ATTACHMENT = "rig.toml"


def _asammdf() -> ModuleType:
    try:
        import asammdf
    except ImportError:
        raise OptionalDependencyError("reading and writing MDF4 logs", "mdf", "asammdf") from None
    from rigid.io._quiet import hear_library

    hear_library("asammdf")  # its import set its logger to ERROR: its warnings reach the log's notes
    return asammdf


def _errors(asammdf: ModuleType) -> tuple[type[Exception], ...]:
    from asammdf.blocks.utils import MdfException

    return (MdfException, OSError, ValueError, KeyError, IndexError, struct.error, zlib.error)


def read_mdf(path: str, select: Selector | None = None) -> RawTable:
    """Read an MDF4 log; see the module docstring."""
    asammdf = _asammdf()
    if os.path.getsize(path) == 0:
        raise SweepFormatError(path, "file is empty")
    out = RawTable()
    try:
        mdf = asammdf.MDF(path)
    except _errors(asammdf) as e:
        raise SweepFormatError(path, f"corrupt or truncated MDF file ({e})", "re-export the log") from None
    try:
        _check_declared_size(path, mdf, select)
        masters = getattr(mdf._mdf, "masters_db", {})
        t_ref = None
        for header, entries in mdf.channels_db.items():
            g, i = entries[0]
            if masters.get(g) == i:
                continue
            name, unit = split_unit(header)
            if select is not None and not select(name) and name != "t":
                continue
            sig = mdf.get(header, group=g, index=i)
            ts = np.asarray(sig.timestamps, dtype=np.float64)
            if t_ref is None:
                t_ref = ts
            elif ts.shape != t_ref.shape or not np.array_equal(ts, t_ref):
                raise SweepFormatError(path, f"channel {header} has other time stamps than the first channel",
                                       "resample all channels onto one raster before export", channel=name)
            out.columns[name] = np.asarray(sig.samples, dtype=np.float64)
            out.units[name] = unit or (sig.unit or None)
            out.headers[name] = header
        if t_ref is not None and "t" not in out.columns:
            out.columns = {"t": t_ref, **out.columns}
            out.units["t"], out.headers["t"] = "s", "t"
        for k, att in enumerate(getattr(mdf, "attachments", [])):
            if os.path.basename(str(getattr(att, "file_name", ""))) == RIG_ATTACHMENT:
                data = mdf.extract_attachment(k)[0]
                out.rig_text = bytes(data).decode("utf-8") if isinstance(data, (bytes, bytearray, memoryview)) else str(data)
    except (SweepFormatError, DataQualityError):  # DataQualityError: the memory budget
        raise
    except _errors(asammdf) as e:
        raise SweepFormatError(path, f"corrupt MDF file ({e})", "re-export the log") from None
    finally:
        mdf.close()
    return out


def _check_declared_size(path: str, mdf: object, select: Selector | None) -> None:
    """The memory budget against what the block headers declare (nothing is read yet): per
    channel group, the larger of its record count and the records its data blocks hold once
    decompressed (a deflate block's declared original size), x the channels to be read, and the
    largest data block held decompressed; DataQualityError when beyond it."""
    from rigid.io._budget import check_budget

    n_values = 0.0
    n_rows = 0.0
    n_ch = 0
    block_bytes = largest = 0.0
    for group in getattr(mdf, "groups", []):
        cg = group.channel_group
        rows = float(int(getattr(cg, "cycles_nr", 0) or 0))
        record = int(getattr(cg, "samples_byte_nr", 0) or 0) + int(getattr(cg, "invalidation_bytes_nr", 0) or 0)
        sizes = [float(getattr(b, "original_size", 0) or 0) for b in getattr(group, "data_blocks", None) or []]
        if sizes and record > 0:
            rows = max(rows, sum(sizes) / record)
        block_bytes += sum(sizes)
        largest = max([largest, *sizes])
        names = [split_unit(str(getattr(c, "name", "")))[0] for c in getattr(group, "channels", [])]
        kept = sum(1 for n in names if select is None or select(n) or n in ("t", "time"))
        n_values += rows * kept
        n_rows, n_ch = max(n_rows, rows), n_ch + kept
    what = f"MDF4 channel groups: {n_rows:.3g} records x {n_ch} channels"
    if block_bytes:
        what += f", data blocks of {_gb(block_bytes)} decompressed"
    check_budget(path, n_values, what=what, extra_bytes=largest)


def write_mdf(path: str, columns: dict[str, np.ndarray], units: dict[str, str | None], rig_text: str | None) -> None:
    """Write columns (file units) as one MDF4 channel group, ``t`` as the master [s]."""
    asammdf = _asammdf()
    t = np.asarray(columns["t"], dtype=np.float64) * unit_factor(units.get("t"), quantity="time")
    sigs = [asammdf.Signal(samples=np.asarray(v, dtype=np.float64), timestamps=t, name=k, unit=units.get(k) or "")
            for k, v in columns.items() if k != "t"]
    mdf = asammdf.MDF(version="4.10")
    try:
        mdf.append(sigs, comment="rigid sweep log")
        if rig_text is not None:
            mdf.attach(rig_text.encode("utf-8"), file_name=RIG_ATTACHMENT, comment="rig description",
                       mime="application/toml", embedded=True)
        mdf.save(path, overwrite=True)
    finally:
        mdf.close()
