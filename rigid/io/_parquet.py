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

__all__ = ["read_parquet", "write_parquet", "UNITS_KEY", "RIG_KEY"]

UNITS_KEY = b"units"
RIG_KEY = b"rig"


def _bad(path: str, e: Exception) -> SweepFormatError:
    return SweepFormatError(path, f"corrupt or truncated Parquet file ({e})", "re-export the log")


def read_parquet(path: str, select: Selector | None = None) -> RawTable:
    """Read a Parquet log; only the selected columns are read from disk.

    Units: ``name [unit]`` column names, else the ``units`` metadata entry
    (``{"z_left": "mm"}``), else SI.  Columns are converted to float64 (bit-exact for
    float64 files).
    """
    if os.path.getsize(path) == 0:
        raise SweepFormatError(path, "file is empty")
    try:
        schema = pq.read_schema(path)
    except (pa.ArrowException, OSError) as e:
        raise _bad(path, e) from None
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
    columns = [schema.names[i] for i in keep]
    try:
        table = pq.read_table(path, columns=columns)
    except (pa.ArrowException, OSError) as e:
        raise _bad(path, e) from None
    cols = [table.column(j) for j in range(table.num_columns)]
    del table
    for j, i in enumerate(keep):
        arr = cols[j]
        cols[j] = None  # type: ignore[call-overload]
        if pa.types.is_floating(arr.type) or pa.types.is_integer(arr.type):
            arr = arr.cast(pa.float64()) if arr.type != pa.float64() else arr
            np_arr = arr.chunk(0).to_numpy(zero_copy_only=False) if arr.num_chunks == 1 else arr.to_numpy()
        elif pa.types.is_timestamp(arr.type):  # Timestamp objects keep the time zone and the nanoseconds
            np_arr = np.asarray(arr.to_pandas().array, dtype=object)
        else:
            np_arr = arr.to_numpy().astype(object)
        out.columns[names[i]] = np_arr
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
