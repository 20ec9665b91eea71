"""CSV and gzip-compressed CSV logs (pyarrow's multithreaded CSV reader, pandas as fallback).

Precision: floats are written by Arrow's shortest round-trip formatting (the same digits as
Python's ``repr``), so a written-then-read log is bit-exact in the units it was written in.
"""

from __future__ import annotations

import csv
import gzip
import os
import zlib

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv

from rigid.exceptions import SweepFormatError
from rigid.io._table import RawTable, Selector, parse_headers

__all__ = ["read_csv", "write_csv"]


def _is_gz(path: str) -> bool:
    return path.lower().endswith(".gz")


def _first_line(path: str) -> str:
    opener = gzip.open if _is_gz(path) else open
    try:
        with opener(path, "rb") as f:
            raw = f.readline(1 << 20)
    except (OSError, EOFError, zlib.error) as e:
        raise SweepFormatError(path, f"corrupt or truncated file ({e})", "re-export the log") from None
    try:
        return raw.decode("utf-8-sig").rstrip("\r\n")
    except UnicodeDecodeError:
        return raw.decode("latin-1").rstrip("\r\n")


def _looks_numeric(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def read_csv(path: str, select: Selector | None = None) -> RawTable:
    """Read a CSV (or ``.csv.gz``) log; only the selected columns are parsed.

    Parameters
    ----------
    path : str
        The file.
    select : callable, optional
        Called with each column name (unit stripped); columns for which it is False are skipped.

    Returns
    -------
    RawTable
        Float64 columns; a column with a non-numeric cell comes back as an object column so
        that validation can name the row.
    """
    if os.path.getsize(path) == 0:
        raise SweepFormatError(path, "file is empty", "expected a header row such as t,z_left [mm],...")
    line = _first_line(path)
    if not line.strip():
        raise SweepFormatError(path, "first line is empty; expected a header row such as t,z_left [mm],...")
    delim = ","
    if "," not in line:
        delim = ";" if ";" in line else ("\t" if "\t" in line else ",")
    headers = next(csv.reader([line], delimiter=delim))
    if all(_looks_numeric(h) for h in headers):
        raise SweepFormatError(path, f"the first line has no column names ({line[:60]!r})",
                               "the first row must be a header such as t,z_left [mm],...")
    names, units = parse_headers(path, headers)
    keep = [i for i, n in enumerate(names) if select is None or select(n)]
    include = [headers[i] for i in keep]
    out = RawTable(units={names[i]: units[names[i]] for i in keep},
                   headers={names[i]: headers[i].strip() for i in keep})
    if not include:
        return out
    try:
        table = pacsv.read_csv(
            path,
            parse_options=pacsv.ParseOptions(delimiter=delim),
            convert_options=pacsv.ConvertOptions(
                include_columns=include, column_types={h: pa.float64() for h in include}
            ),
            # the system allocator hands freed blocks back at once: lower peak memory
            memory_pool=pa.system_memory_pool(),
        )
    except pa.ArrowInvalid:
        _read_pandas(path, delim, keep, names, out)
        return out
    except OSError as e:
        raise SweepFormatError(path, f"corrupt or truncated file ({e})", "re-export the log") from None
    cols = {h: table.column(h) for h in include}
    del table
    for i in keep:
        arr = cols.pop(headers[i])
        out.columns[names[i]] = arr.to_numpy() if arr.num_chunks != 1 else arr.chunk(0).to_numpy(zero_copy_only=False)
        del arr
    return out


def _read_pandas(path: str, delim: str, keep: list[int], names: list[str], out: RawTable) -> None:
    """Slow path that tolerates text cells (so validation can say where they are)."""
    try:
        # no usecols: pandas then rejects rows with too many fields instead of ignoring them
        df = pd.read_csv(path, sep=delim, encoding="utf-8-sig",
                         low_memory=False, header=0, names=None)
        df = df.iloc[:, keep]
    except (pd.errors.ParserError, UnicodeDecodeError) as e:
        raise SweepFormatError(path, f"malformed CSV ({str(e).strip()})", "check the row lengths and the delimiter") from None
    except (OSError, EOFError, zlib.error) as e:
        raise SweepFormatError(path, f"corrupt or truncated file ({e})", "re-export the log") from None
    for j, i in enumerate(keep):
        col = df.iloc[:, j]
        out.columns[names[i]] = col.to_numpy(dtype=np.float64) if col.dtype.kind == "f" else col.to_numpy(dtype=object)


def write_csv(path: str, columns: dict[str, np.ndarray], headers: dict[str, str]) -> None:
    """Write columns (already in file units) with ``headers`` (name -> ``"name [unit]"``)."""
    table = pa.table({headers[k]: pa.array(v, type=pa.float64()) for k, v in columns.items()})
    if _is_gz(path):
        with pa.CompressedOutputStream(path, "gzip") as sink:
            pacsv.write_csv(table, sink)
    else:
        pacsv.write_csv(table, path)
