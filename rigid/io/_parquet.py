"""Parquet logs (pyarrow): bracket units in the column names and/or a ``units`` JSON entry in the
file's key-value metadata; the rig description as TOML text under the key ``rig``.
Only the requested columns are read."""

from __future__ import annotations

import json
import os

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from rigid.exceptions import SweepFormatError
from rigid.io._table import RawTable, Selector, parse_headers

__all__ = ["read_parquet", "write_parquet", "open_parquet", "schema_of", "UNITS_KEY", "RIG_KEY"]

UNITS_KEY = b"units"
RIG_KEY = b"rig"


def _bad(path: str, e: Exception) -> SweepFormatError:
    return SweepFormatError(path, f"corrupt or truncated Parquet file ({e})", "re-export the log")


def open_parquet(path: str, source: pa.Buffer | bytes | None = None) -> pq.ParquetFile:
    """Open a Parquet file (its footer is parsed; no column is read yet).

    ``source``: the file's bytes (e.g. a read-only memory map of it) to parse instead of reading
    ``path``, which then only names the file in messages.
    """
    try:
        return pq.ParquetFile(pa.BufferReader(source) if source is not None else path)
    except (pa.ArrowException, OSError) as e:
        raise _bad(path, e) from None


def schema_of(path: str, pf: pq.ParquetFile) -> pa.Schema:
    """The Arrow schema of an opened file; SweepFormatError when its footer is damaged."""
    try:
        return pf.schema_arrow
    except (pa.ArrowException, OSError) as e:
        raise _bad(path, e) from None


def _to_numpy(arr: pa.ChunkedArray) -> np.ndarray:
    """One column as numpy: float64 without a copy when it is one chunk without nulls (a file
    of one row group), else one copy (the chunks concatenated, nulls as NaN)."""
    if pa.types.is_floating(arr.type) or pa.types.is_integer(arr.type):
        if arr.type != pa.float64():
            arr = arr.cast(pa.float64())
        if arr.num_chunks == 1:
            return arr.chunk(0).to_numpy(zero_copy_only=False)
        return arr.to_numpy()
    if pa.types.is_timestamp(arr.type):  # Timestamp objects keep the time zone and the nanoseconds
        return np.asarray(arr.to_pandas().array, dtype=object)
    return arr.to_numpy().astype(object)


def read_parquet(path: str, select: Selector | None = None, *,
                 source: pq.ParquetFile | pa.Buffer | bytes | None = None) -> RawTable:
    """Read a Parquet log; only the selected columns are decoded.

    Units: ``name [unit]`` column names, else the ``units`` metadata entry
    (``{"z_left": "mm"}``), else SI.  Columns are converted to float64 (bit-exact for
    float64 files); a float64 column of a one-row-group file is handed over without a copy.

    Parameters
    ----------
    path : str
        The file (read from disk unless ``source`` is given; named in messages).
    select : callable, optional
        Column name (unit stripped) -> True to read it; default all.
    source : pyarrow.parquet.ParquetFile, pyarrow.Buffer or bytes, optional
        The file already opened (:func:`open_parquet`), or its bytes: :func:`rigid.io.load_sweep`
        parses a read-only memory map of the file and hashes the same bytes, so the disk is
        read once.
    """
    if isinstance(source, pq.ParquetFile):
        pf = source
    else:
        if (len(source) if source is not None else os.path.getsize(path)) == 0:
            raise SweepFormatError(path, "file is empty")
        pf = open_parquet(path, source)
    schema = schema_of(path, pf)
    meta = schema.metadata or {}
    headers = list(schema.names)
    if "__index_level_0__" in headers and "t" not in headers:
        # a pandas DataFrame whose (unnamed) index is the time: that index is t
        headers[headers.index("__index_level_0__")] = "t"
    names, units = parse_headers(path, headers)
    if UNITS_KEY in meta:
        try:
            mu = json.loads(meta[UNITS_KEY])
        except ValueError:
            raise SweepFormatError(path, "the 'units' metadata entry is not JSON") from None
        for n in names:
            if units[n] is None and mu.get(n):
                units[n] = str(mu[n])
    keep = [i for i, n in enumerate(names) if select is None or select(n)]
    out = RawTable(units={names[i]: units[names[i]] for i in keep},
                   headers={names[i]: headers[i] for i in keep},
                   rig_text=meta[RIG_KEY].decode("utf-8") if RIG_KEY in meta else None)
    if not keep:
        return out
    try:
        table = pf.read(columns=[schema.names[i] for i in keep])
    except (pa.ArrowException, OSError) as e:
        raise _bad(path, e) from None
    cols = [table.column(j) for j in range(table.num_columns)]
    del table, pf
    for j, i in enumerate(keep):
        arr, cols[j] = cols[j], None  # type: ignore[call-overload]  # each chunked column freed once converted
        out.columns[names[i]] = _to_numpy(arr)
        del arr
    return out


def write_parquet(path: str, columns: dict[str, np.ndarray], headers: dict[str, str],
                  units: dict[str, str | None], rig_text: str | None) -> None:
    """Write float64 columns; names carry bracket units, metadata holds units and rig."""
    meta = {UNITS_KEY: json.dumps({k: u for k, u in units.items() if u}).encode()}
    if rig_text is not None:
        meta[RIG_KEY] = rig_text.encode("utf-8")
    table = pa.table({headers[k]: pa.array(v, type=pa.float64()) for k, v in columns.items()})
    table = table.replace_schema_metadata(meta)
    pq.write_table(table, path)
