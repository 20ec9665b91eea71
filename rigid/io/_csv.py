"""CSV and gzip-compressed CSV logs (parsed by pyarrow's CSV reader as the text is read
and hashed; pandas as the fallback that names a bad cell).

Precision: floats are written by Arrow's shortest round-trip formatting (the same digits as
Python's ``repr``), so a written-then-read log is bit-exact in the units it was written in.
"""

from __future__ import annotations

import contextlib
import csv
import gzip
import io
import os
import re
import threading
import zlib
from dataclasses import dataclass
from typing import Any, Iterator, Protocol

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv

from rigid.exceptions import SweepFormatError
from rigid.io._table import RawTable, Selector, parse_headers

__all__ = ["read_csv", "write_csv"]


def _is_gz(path: str) -> bool:
    return path.lower().endswith(".gz")


#: header names (case-insensitive, unit stripped) taken as the time column when there is no ``t``
TIME_NAMES = ("t", "time", "timestamp", "zeit")
#: lines read to find the preamble, the header and the units row
_SNIFF_LINES = 200


@dataclass(frozen=True, slots=True)
class _Layout:
    """Where the table starts and how its cells are written."""

    delim: str
    skip: int                      # raw lines before the header (``#`` preamble, blank lines)
    headers: list[str]
    units_row: list[str] | None    # the row under the header, when it holds units
    decimal: str                   # "." or ","
    first: list[str]               # the cells of the first data row ([] when none was sniffed)
    offset: int = 0                # bytes before the first data row (preamble, header, units row)
    quoted: bool = False           # a double quote in the lines sniffed (a cell may hold a line break)


def _head_lines(path: str) -> tuple[list[str], list[int]]:
    """The first lines (decoded, line ends stripped) and their lengths in bytes."""
    opener = gzip.open if _is_gz(path) else open
    out: list[str] = []
    sizes: list[int] = []
    try:
        with opener(path, "rb") as f:
            for _ in range(_SNIFF_LINES):
                raw = f.readline(1 << 20)
                if not raw:
                    break
                try:
                    text = raw.decode("utf-8-sig" if not out else "utf-8")
                except UnicodeDecodeError:
                    text = raw.decode("latin-1")
                out.append(text.rstrip("\r\n"))
                sizes.append(len(raw))
    except (OSError, EOFError, zlib.error) as e:
        raise SweepFormatError(path, f"corrupt or truncated file ({e})", "re-export the log") from None
    return out, sizes


def _looks_numeric(s: str, decimal: str = ".") -> bool:
    s = s.strip()
    if decimal == ",":
        s = s.replace(",", ".")
    try:
        float(s)
    except ValueError:
        return False
    return True


def _delimiter(line: str) -> str:
    """``,`` unless the header has none; then ``;`` or tab."""
    if "," in line and line.count(",") >= line.count(";"):
        return ","
    return ";" if ";" in line else ("\t" if "\t" in line else ",")


def _split(line: str, delim: str) -> list[str]:
    return next(csv.reader([line], delimiter=delim)) if line else []


def _is_units_row(cells: list[str], n: int) -> bool:
    """A row of unit names (``s;mm;bar`` or ``[s];[mm];[bar]``): no number, at least one word."""
    if len(cells) != n:
        return False
    words = [c.strip() for c in cells if c.strip()]
    return bool(words) and not any(_looks_numeric(c) or _looks_numeric(c, ",") for c in words) \
        and all(len(c) <= 16 for c in words)


def _layout(path: str) -> _Layout:
    lines, sizes = _head_lines(path)
    skip = 0
    while skip < len(lines) and (not lines[skip].strip() or lines[skip].lstrip().startswith("#")):
        skip += 1
    if skip >= len(lines):
        raise SweepFormatError(path, "no header row (only comment or blank lines)",
                               "expected a header row such as t,z_left [mm],...")
    header = lines[skip]
    if skip == 0 and not header.strip():
        raise SweepFormatError(path, "first line is empty; expected a header row such as t,z_left [mm],...")
    delim = _delimiter(header)
    headers = _split(header, delim)
    if all(_looks_numeric(h) or not h.strip() for h in headers):
        raise SweepFormatError(path, f"line {skip + 1} has no column names ({header[:60]!r})",
                               "the first row (after any # comment lines) must be a header such as "
                               "t,z_left [mm],...")
    rest = lines[skip + 1:]
    units_row = None
    if rest and _is_units_row(_split(rest[0], delim), len(headers)):
        units_row = _split(rest[0], delim)
        rest = rest[1:]
    decimal = "."
    if delim != "," and rest:
        cells = [c.strip() for c in _split(rest[0], delim)]
        if any(re.fullmatch(r"[-+]?\d*,\d+([eE][-+]?\d+)?", c) for c in cells):
            decimal = ","
    first = _split(rest[0], delim) if rest else []
    data = len(lines) - len(rest)
    return _Layout(delim=delim, skip=skip, headers=headers, units_row=units_row, decimal=decimal, first=first,
                   offset=sum(sizes[:data]), quoted=any('"' in line for line in lines[skip:]))


def _names_and_units(path: str, lay: _Layout) -> tuple[list[str], dict[str, str | None]]:
    """Names (time column renamed ``t``) and units (brackets, else the units row)."""
    names, units = parse_headers(path, lay.headers)
    if lay.units_row is not None:
        for i, (n, cell) in enumerate(zip(names, lay.units_row)):
            u = cell.strip().strip("[]").strip() or None
            if u is None:
                continue
            if units[n] is not None and units[n] != u:
                raise SweepFormatError(path, f"column {lay.headers[i]!r}: the header says [{units[n]}] but the "
                                       f"units row says {cell.strip()!r}", "keep one of the two")
            units[n] = u
    if "t" not in units:
        for i, n in enumerate(names):
            if n.lower() in TIME_NAMES:
                units["t"] = units.pop(n)
                names[i] = "t"
                break
    return names, units


#: a plain decimal number (no ``nan``/``inf``/``1_000``, which Python's ``float`` also takes)
_PLAIN_NUMBER = {d: re.compile(r"[-+]?(\d+\%s?\d*|\%s\d+)([eE][-+]?\d+)?" % (d, d)) for d in ".,"}


def _numeric_time(lay: _Layout, i: int) -> bool:
    """The time column (index ``i``) starts with a plain number: it is parsed as float64 at once
    (no type inference; date-time text goes through :func:`_time_column`, and a later text
    cell makes the parser fail over to the tolerant pandas path, which names its row)."""
    return i < len(lay.first) and _PLAIN_NUMBER[lay.decimal].fullmatch(lay.first[i]) is not None


class _Hash(Protocol):
    def update(self, data: Any, /) -> None: ...


class _Reader:
    """The text of a log as pyarrow reads it: the first ``skip`` bytes (preamble, header, units
    row) are not handed out, and every byte, those included, updates ``sha256`` in order as it is
    read (the file is read once).  A read returns ``n`` bytes unless the text ends; reads are
    serialised (the order of the bytes hashed is the order of the reads)."""

    closed = False

    def __init__(self, raw: Any, skip: int, sha256: _Hash | None) -> None:
        self._raw, self._skip, self._sha256 = raw, skip, sha256
        self._lock = threading.Lock()

    def _take(self, n: int) -> bytes:
        """``n`` bytes (all that is left when ``n`` < 0; fewer at the end), hashed."""
        parts: list[bytes] = []
        got = 0
        while n < 0 or got < n:
            b = bytes(self._raw.read() if n < 0 else self._raw.read(n - got))
            if not b:
                break
            if self._sha256 is not None:
                self._sha256.update(b)
            parts.append(b)
            got += len(b)
        return parts[0] if len(parts) == 1 else b"".join(parts)

    def read(self, n: int = -1) -> bytes:
        with self._lock:
            if self._skip:
                self._take(self._skip)
                self._skip = 0
            return self._take(n)

    def drain(self) -> None:
        """Read (and hash) what is left."""
        while self.read(1 << 22):
            pass

    def readable(self) -> bool:
        return True

    def close(self) -> None:
        self.closed = True


def read_csv(path: str, select: Selector | None = None, *, source: pa.Buffer | None = None,
             sha256: _Hash | None = None) -> RawTable:
    """Read a CSV (or ``.csv.gz``) log; only the selected columns are parsed.

    Real-world shapes are recognised: ``#`` comment lines (and blank lines) before the header,
    a units row under the header (``s;mm;bar``), ``;`` or tab separators with a decimal comma,
    a time column named ``t``, ``time``, ``Time`` or ``TIME [s]``, and a time column of date-time
    text (ISO 8601 or ``dd.mm.yyyy hh:mm:ss``), which comes back as ``datetime64[ns]`` (UTC
    when the text carries an offset).

    The data rows are parsed by ``pyarrow.csv.read_csv`` (float64 given, not inferred, except
    for a date-time time column) from a stream that hands the text over in blocks of
    :data:`BLOCK_SIZE` and hashes it as it goes: the file is read once and its text is never
    held whole.  A cell that is not a number makes the tolerant pandas reader read the file
    again, so that validation can name the row.

    Parameters
    ----------
    path : str
        The file.
    select : callable, optional
        Called with each column name (unit stripped); columns for which it is False are skipped.
    source : pyarrow.Buffer, optional
        The bytes of a plain CSV file to parse instead of reading ``path``, which then names the
        file in messages.
    sha256 : hashlib object, optional
        Updated with every byte of the plain CSV file (or ``source``), in order, as it is read:
        :func:`rigid.io.load_sweep` takes ``Source.sha256`` from it (the file is read once).
        Not for a ``.csv.gz`` (whose compressed bytes the caller hashes).

    Returns
    -------
    RawTable
        Float64 columns; a column with a non-numeric cell comes back as an object column so
        that validation can name the row; a date-time time column as ``datetime64[ns]``.
    """
    if sha256 is not None and _is_gz(path):
        raise ValueError("sha256= hashes a plain CSV file; a .csv.gz is hashed by the caller")
    if os.path.getsize(path) == 0:
        raise SweepFormatError(path, "file is empty", "expected a header row such as t,z_left [mm],...")
    lay = _layout(path)
    headers = lay.headers
    names, units = _names_and_units(path, lay)
    keep = [i for i, n in enumerate(names) if select is None or select(n)]
    include = [headers[i] for i in keep]
    out = RawTable(units={names[i]: units[names[i]] for i in keep},
                   headers={names[i]: headers[i].strip() for i in keep})
    it = names.index("t") if "t" in names and names.index("t") in keep else None
    time_header = headers[it] if it is not None and not _numeric_time(lay, it) else None
    with _text_stream(path, source, len(include)) as raw:
        stream = _Reader(raw, lay.offset, sha256)
        table = _parse(lay, include, time_header, stream) if include else None
        stream.drain()  # no column, or a cell pyarrow refused: the rest hashed too
    if table is not None:
        cols = {h: table.column(h) for h in include}
        del table  # each column's chunks are released once it is converted
        _from_columns(cols, lay, keep, names, time_header, out)
    elif include:
        _read_pandas(path, lay, keep, names, out, source=_budgeted(path, len(include)))
    return out


def _from_columns(cols: dict[str, pa.ChunkedArray], lay: _Layout, keep: list[int], names: list[str],
                  time_header: str | None, out: RawTable) -> None:
    """The parsed columns (by header, taken out of ``cols`` one by one) into ``out`` as numpy
    (the date-time text of the time column converted)."""
    headers = lay.headers
    for i in keep:
        arr = cols.pop(headers[i])
        if headers[i] == time_header and not pa.types.is_floating(arr.type):
            out.columns[names[i]] = _time_column(arr.to_pandas(), lay.decimal)
        else:  # one chunk: pyarrow's buffer, no copy; else the chunks concatenated once (nulls: NaN)
            out.columns[names[i]] = arr.chunk(0).to_numpy(zero_copy_only=False) if arr.num_chunks == 1 \
                else arr.to_numpy()
        del arr


@contextlib.contextmanager
def _text_stream(path: str, source: pa.Buffer | None, n_cols: int) -> Iterator[Any]:
    """The file's text as a binary stream (a .csv.gz decompressed, through the budget's
    line-counting stream when it could exceed the memory budget); read errors become
    "corrupt or truncated file"."""
    if source is not None:
        stream: Any = pa.BufferReader(source)
    elif _is_gz(path):
        src = _budgeted(path, n_cols)
        stream = gzip.open(src, "rb") if isinstance(src, str) else src
    else:
        stream = open(path, "rb")
    try:
        yield stream
    except (OSError, EOFError, zlib.error) as e:
        raise SweepFormatError(path, f"corrupt or truncated file ({e})", "re-export the log") from None
    finally:
        stream.close()


def _budgeted(path: str, n_cols: int) -> str | io.RawIOBase:
    """What a file is parsed from: a .csv.gz that could exceed the memory budget through a stream
    that counts its lines and stops at the budget (one decompression: no separate counting pass)."""
    from rigid.io._budget import gzip_csv_source

    return gzip_csv_source(path, n_cols) if _is_gz(path) else path


#: bytes per parse block of pyarrow's CSV reader (its default; tests set it smaller)
BLOCK_SIZE = 1 << 20


def _parse(lay: _Layout, include: list[str], time_header: str | None, stream: _Reader) -> pa.Table | None:
    """pyarrow's parse of the selected columns of the data rows (float64 given,
    not inferred, except for a date-time time column); None when a cell or a row does not fit
    (the caller falls back to the tolerant reader).  Quoted line breaks are looked for only
    when the lines sniffed hold a quote (else a block may end inside a quoted cell: refused,
    and read by the tolerant reader)."""
    types = {h: pa.float64() for h in include if h != time_header}
    try:
        return pacsv.read_csv(
            stream,
            # one thread: pyarrow's threaded reader pulling from a Python stream failed now and then
            # under load ("a chunk failed converting for an unknown reason")
            read_options=pacsv.ReadOptions(column_names=lay.headers, block_size=BLOCK_SIZE, use_threads=False),
            parse_options=pacsv.ParseOptions(delimiter=lay.delim, newlines_in_values=lay.quoted),
            convert_options=pacsv.ConvertOptions(include_columns=include, column_types=types,
                                                 decimal_point=lay.decimal),
            # the system allocator hands freed blocks back at once: lower peak memory
            memory_pool=pa.system_memory_pool(),
        )
    except pa.ArrowInvalid:
        return None


def _time_column(col: pd.Series, decimal: str) -> np.ndarray:
    """A time column that is not plain floats: numbers -> float64, date-time text ->
    datetime64[ns] (UTC when offsets are given), anything else -> object (validation names the row)."""
    out: np.ndarray  # pandas has no type information: the arrays' type is declared here
    if col.dtype.kind in "iuf":
        out = col.to_numpy(dtype=np.float64)
        return out
    if col.dtype.kind == "M" or isinstance(col.dtype, pd.DatetimeTZDtype):
        return _naive_utc(col)
    text = col.astype(str).str.strip()
    num = pd.to_numeric(text.str.replace(",", ".", regex=False) if decimal == "," else text, errors="coerce")
    if num.notna().all():
        out = num.to_numpy(dtype=np.float64)
        return out
    first = text.iloc[0] if len(text) else ""
    try:
        if re.match(r"\d{1,2}\.\d{1,2}\.\d{4}", first):      # 01.03.2024 12:00:00,001 (day first)
            dt = pd.to_datetime(text.str.replace(",", ".", regex=False), format="%d.%m.%Y %H:%M:%S.%f",
                                errors="coerce")
            if dt.isna().any():
                dt = pd.to_datetime(text.str.replace(",", ".", regex=False), format="%d.%m.%Y %H:%M:%S")
        else:
            dt = pd.to_datetime(text, format="ISO8601", utc=bool(re.search(r"(Z|[+-]\d\d:?\d\d)$", first)))
    except (ValueError, TypeError):
        out = col.to_numpy(dtype=object)
        return out
    if dt.isna().any():
        out = col.to_numpy(dtype=object)
        return out
    return _naive_utc(dt)


def _naive_utc(col: pd.Series) -> np.ndarray:
    if isinstance(col.dtype, pd.DatetimeTZDtype):
        col = col.dt.tz_convert("UTC").dt.tz_localize(None)
    out: np.ndarray = col.to_numpy(dtype="datetime64[ns]")  # pandas has no type information
    return out


def _read_pandas(path: str, lay: _Layout, keep: list[int], names: list[str], out: RawTable,
                 source: str | io.RawIOBase | None = None) -> None:
    """Slow path that tolerates text cells (so validation can say where they are); ``source``:
    the stream to read instead of ``path`` (a budget-capped .csv.gz)."""
    skip = list(range(lay.skip)) + ([lay.skip + 1] if lay.units_row is not None else [])
    try:
        # no usecols: pandas then rejects rows with too many fields instead of ignoring them
        src = path if source is None or isinstance(source, str) else io.BufferedReader(source, 1 << 20)
        df = pd.read_csv(src, sep=lay.delim, encoding="utf-8-sig", low_memory=False, header=0, names=None,
                         skiprows=skip, decimal=lay.decimal, skip_blank_lines=False)
        df = df.iloc[:, keep]
    except (pd.errors.ParserError, UnicodeDecodeError) as e:
        raise SweepFormatError(path, f"malformed CSV ({str(e).strip()})", "check the row lengths and the delimiter") from None
    except (OSError, EOFError, zlib.error) as e:
        raise SweepFormatError(path, f"corrupt or truncated file ({e})", "re-export the log") from None
    for j, i in enumerate(keep):
        col = df.iloc[:, j]
        if names[i] == "t" and col.dtype.kind != "f":
            out.columns["t"] = _time_column(col, lay.decimal)
            continue
        if col.dtype.kind == "f":
            out.columns[names[i]] = col.to_numpy(dtype=np.float64)
        elif lay.decimal == "," and col.dtype.kind in "OU":
            # pandas converts a decimal comma only in all-numeric columns: do the cells here
            out.columns[names[i]] = col.map(lambda c: c.replace(",", ".") if isinstance(c, str) else c
                                            ).to_numpy(dtype=object)
        else:
            out.columns[names[i]] = col.to_numpy(dtype=object)


def write_csv(path: str, columns: dict[str, np.ndarray], headers: dict[str, str]) -> None:
    """Write columns (already in file units) with ``headers`` (name -> ``"name [unit]"``)."""
    table = pa.table({headers[k]: pa.array(v, type=pa.float64()) for k, v in columns.items()})
    if _is_gz(path):
        with pa.CompressedOutputStream(path, "gzip") as sink:
            pacsv.write_csv(table, sink)
    else:
        pacsv.write_csv(table, path)
