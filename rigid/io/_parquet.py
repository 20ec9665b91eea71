"""Parquet logs (pyarrow): bracket units in the column names and/or a ``units`` JSON entry in the
file's key-value metadata; the rig description as TOML text under the key ``rig``.
Only the requested columns are read."""

from __future__ import annotations

import json
import os
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from rigid.exceptions import SweepFormatError
from rigid.io._table import RawTable, Selector, parse_headers

__all__ = ["read_parquet", "write_parquet", "open_parquet", "schema_of", "Inspect", "UNITS_KEY", "RIG_KEY",
           "PARALLEL_MIN_VALUES"]

#: called with each decoded float64 column (name, values); what it returns is kept in
#: :attr:`RawTable.inspected` beside the values
Inspect = Callable[[str, np.ndarray], object]

#: the columns are inspected by several threads when the selected columns hold at least this
#: many values (below it, thread hand-offs cost more than they save)
PARALLEL_MIN_VALUES = 1 << 21

UNITS_KEY = b"units"
RIG_KEY = b"rig"


def _bad(path: str, e: Exception) -> SweepFormatError:
    return SweepFormatError(path, f"corrupt or truncated Parquet file ({e})", "re-export the log")


def open_parquet(path: str, source: pa.Buffer | bytes | None = None) -> pq.ParquetFile:
    """Open a Parquet file (its footer is parsed; no column is read yet).

    ``source``: the file's bytes to parse instead of reading ``path``, which then only names the
    file in messages.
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
    """One column as numpy: float64 without a copy when it is one chunk without nulls (pyarrow
    reads a column of several row groups as one chunk), else one copy (the chunks concatenated,
    nulls as NaN)."""
    if pa.types.is_floating(arr.type) or pa.types.is_integer(arr.type):
        if arr.type != pa.float64():
            arr = arr.cast(pa.float64())
        if arr.num_chunks == 1:
            return arr.chunk(0).to_numpy(zero_copy_only=False)
        return arr.to_numpy()
    if pa.types.is_timestamp(arr.type):  # Timestamp objects keep the time zone and the nanoseconds
        return np.asarray(arr.to_pandas().array, dtype=object)
    return arr.to_numpy().astype(object)


def _threads() -> int:
    """Threads that inspect a large file's columns: pyarrow's own count (the cores, or
    ``OMP_NUM_THREADS``)."""
    return pa.cpu_count()


_POOL: tuple[int, ThreadPoolExecutor] | None = None


def _inspect_pool() -> ThreadPoolExecutor:
    """The threads that inspect columns beside the calling thread: started on the first large
    read, one set per process (starting threads per read costs milliseconds on a busy machine;
    a forked worker starts its own)."""
    global _POOL
    if _POOL is None or _POOL[0] != os.getpid():
        _POOL = (os.getpid(), ThreadPoolExecutor(max_workers=max(_threads() - 1, 1),
                                                 thread_name_prefix="rigid-parquet"))
    return _POOL[1]


def _inspect_parallel(names: list[str], arrays: list[np.ndarray], inspect: Inspect) -> list[object]:
    """``inspect(name, values)`` of every float64 column of at least 2 values (None for the
    others), the columns shared out, largest first, between the calling thread and the pool
    (numpy releases the GIL in its reductions); every helper has finished (or was never started)
    when this returns or raises."""
    found: list[object] = [None] * len(arrays)
    todo = iter(sorted(range(len(arrays)), key=lambda j: -arrays[j].size))
    lock = threading.Lock()
    failed = threading.Event()

    def work() -> None:
        while not failed.is_set():
            with lock:
                j = next(todo, None)
            if j is None:
                return
            x = arrays[j]
            try:
                found[j] = inspect(names[j], x) if x.dtype == np.float64 and x.size > 1 else None
            except BaseException:
                failed.set()  # the other threads take no further column
                raise

    helpers: list[Future[None]] = [_inspect_pool().submit(work) for _ in range(min(_threads(), len(arrays)) - 1)]
    try:
        work()
    finally:
        for h in helpers:
            if not h.cancel():  # not started (the pool busy elsewhere): nothing to wait for
                h.exception()  # started: wait until it has finished
    for h in helpers:
        if not h.cancelled() and h.exception() is not None:
            raise h.exception()  # type: ignore[misc]
    return found


def read_parquet(path: str, select: Selector | None = None, *,
                 source: pq.ParquetFile | pa.Buffer | bytes | None = None,
                 opened: pq.ParquetFile | None = None, inspect: Inspect | None = None) -> RawTable:
    """Read a Parquet log; only the selected columns are decoded.

    Units: ``name [unit]`` column names, else the ``units`` metadata entry
    (``{"z_left": "mm"}``), else SI.  Columns are converted to float64 (bit-exact for
    float64 files); a float64 column without nulls is handed over without a copy.

    Parameters
    ----------
    path : str
        The file (read from disk unless ``source`` is given; named in messages).
    select : callable, optional
        Column name (unit stripped) -> True to read it; default all.
    source : pyarrow.Buffer, bytes or pyarrow.parquet.ParquetFile, optional
        The file's bytes: :func:`rigid.io.load_sweep` reads the file once, hashes the bytes and
        parses them.  (Or the file already opened.)
    opened : pyarrow.parquet.ParquetFile, optional
        ``source`` already opened (:func:`open_parquet`): its footer is not parsed again.
    inspect : callable, optional
        ``inspect(name, values)`` for each float64 column of at least 2 values, once the columns
        are decoded; the results are in :attr:`~rigid.io._table.RawTable.inspected`.

    Notes
    -----
    The columns are decoded in one pyarrow call (its own threads).  With at least
    :data:`PARALLEL_MIN_VALUES` values selected, ``inspect`` runs on ``pyarrow.cpu_count()``
    threads, a column each, largest first; else in the calling thread.
    """
    if isinstance(source, pq.ParquetFile):
        pf = source
    else:
        if opened is None and (len(source) if source is not None else os.path.getsize(path)) == 0:
            raise SweepFormatError(path, "file is empty")
        pf = opened if opened is not None else open_parquet(path, source)
    schema = schema_of(path, pf)
    names, out = _layout(path, schema, select)
    keep = [i for i, n in enumerate(names) if n in out.headers]
    if not keep:
        return out
    try:
        arrays = _decode(pf, [schema.names[i] for i in keep])
    except (pa.ArrowException, OSError) as e:
        raise _bad(path, e) from None
    kept = [names[i] for i in keep]
    if inspect is None:
        found: list[object] = [None] * len(kept)
    elif pf.metadata.num_rows * len(kept) >= PARALLEL_MIN_VALUES and len(kept) > 1 and _threads() > 1:
        found = _inspect_parallel(kept, arrays, inspect)
    else:
        found = [inspect(n, x) if x.dtype == np.float64 and x.size > 1 else None for n, x in zip(kept, arrays)]
    for name, x, f in zip(kept, arrays, found):
        out.columns[name] = x
        if f is not None:
            out.inspected[name] = (x, f)
    return out


def _decode(pf: pq.ParquetFile, file_cols: list[str]) -> list[np.ndarray]:
    """The columns in one pyarrow call (its own threads), as numpy; each decoded column is
    released once converted."""
    table = pf.read(columns=file_cols)
    cols = [table.column(j) for j in range(table.num_columns)]
    del table
    out = []
    for j in range(len(cols)):
        arr, cols[j] = cols[j], None  # type: ignore[call-overload]
        out.append(_to_numpy(arr))
        del arr
    return out


def _layout(path: str, schema: pa.Schema, select: Selector | None) -> tuple[list[str], RawTable]:
    """Column names (units stripped) and the table of the selected columns' units, headers and
    the embedded rig, still without values."""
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
    return names, RawTable(units={names[i]: units[names[i]] for i in keep},
                           headers={names[i]: headers[i] for i in keep},
                           rig_text=meta[RIG_KEY].decode("utf-8") if RIG_KEY in meta else None)


def write_parquet(path: str, columns: dict[str, np.ndarray], headers: dict[str, str],
                  units: dict[str, str | None], rig_text: str | None) -> None:
    """Write float64 columns; names carry bracket units, metadata holds units and rig."""
    meta = {UNITS_KEY: json.dumps({k: u for k, u in units.items() if u}).encode()}
    if rig_text is not None:
        meta[RIG_KEY] = rig_text.encode("utf-8")
    table = pa.table({headers[k]: pa.array(v, type=pa.float64()) for k, v in columns.items()})
    table = table.replace_schema_metadata(meta)
    pq.write_table(table, path)
