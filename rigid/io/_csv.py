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
from typing import Any, Iterable, Iterator, Protocol, Sequence

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from rigid.exceptions import SweepFormatError
from rigid.io._table import RawTable, Selector, parse_headers
from rigid.units import split_unit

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
    preamble: tuple[str, ...] = () # lines before the header that are not ``#`` comments or blank
    split_time: int | None = None  # the time column's index when its decimal comma is also the delimiter

    @property
    def columns(self) -> list[str]:
        """The column names pyarrow is given: the header, and the fraction of a second that a
        comma-delimited file's unquoted ``08:15:02,123`` splits off after the time column."""
        if self.split_time is None:
            return self.headers
        i = self.split_time + 1
        return [*self.headers[:i], _FRACTION, *self.headers[i:]]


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


#: the pseudo column of a split-off fraction of a second (see :attr:`_Layout.columns`)
_FRACTION = "\x00fraction of a second"
#: a cell ending in a time of day (``2026-03-14 08:15:02``) and the digits (and offset) after its comma
_TIME_OF_DAY = re.compile(r".*\d{1,2}:\d{2}:\d{2}")
_FRACTION_CELL = re.compile(r"\d{1,9}\s*(Z|z|[+-]\d{2}:?\d{2})?")


def _is_comment(line: str) -> bool:
    return not line.strip() or line.lstrip().startswith("#")


def known_names(extra: Iterable[str] = ()) -> frozenset[str]:
    """The column names (lower case, unit stripped) that mark a header row: rigid's channel
    names, the time-column names and ``extra`` (the file columns of a rig file's ``[channels]``)."""
    from rigid.io.sweeplog import CHANNEL_QUANTITY

    return frozenset(n.lower() for n in (*CHANNEL_QUANTITY, *TIME_NAMES, *extra))


def header_score(cells: Sequence[str], known: frozenset[str]) -> int:
    """How many of ``cells`` are column names rigid knows (unit stripped, any case)."""
    return sum(1 for c in cells if split_unit(c.strip())[0].strip().lower() in known)


def find_header(rows: Sequence[Sequence[str] | None], known: frozenset[str],
                lines: Sequence[str] | None = None) -> int | None:
    """The index of the header among ``rows`` (cells; None for a comment or blank line), found by
    its channel names: the first row holding two names rigid knows (else one, in a row of three
    columns or more) whose next row (after a units row) has as many cells; None when no row does.
    ``lines``: the text of the rows, whose next rows are then split with the candidate header's
    delimiter (a decimal comma in them is no delimiter)."""
    best: int | None = None
    for k, cells in enumerate(rows):
        if cells is None or len(cells) < 2:
            continue
        score = header_score(cells, known)
        if score == 0 or (score == 1 and len(cells) < 3):
            continue
        later = [j for j in range(k + 1, min(k + 3, len(rows))) if rows[j] is not None]
        if lines is not None:
            delim = _delimiter(lines[k])
            nxt = [_split(lines[j], delim) for j in later]
        else:
            nxt = [list(rows[j] or ()) for j in later]
        if nxt and _is_units_row(nxt[0], len(cells)):
            nxt = nxt[1:]
        if nxt and len(nxt[0]) != len(cells):
            continue
        if score >= 2:
            return k
        if best is None:
            best = k
    return best


def _layout(path: str, known: frozenset[str] | None = None) -> _Layout:
    lines, sizes = _head_lines(path)
    skip = 0
    while skip < len(lines) and _is_comment(lines[skip]):
        skip += 1
    if skip >= len(lines):
        raise SweepFormatError(path, "no header row (only comment or blank lines)",
                               "expected a header row such as t,z_left [mm],...")
    known = known if known is not None else known_names()
    score = header_score(_split(lines[skip], _delimiter(lines[skip])), known)
    if score < 2:
        # a preamble without "#" (a logger's "Device;ACME 3.1" or "Time;08:15:02" lines): the header
        # is the row of channel names (a first line with one name gives way only to a row with two)
        rows = [None if _is_comment(line) else _split(line, _delimiter(line)) for line in lines[skip:]]
        found = find_header(rows, known, lines[skip:])
        if found and (score == 0 or header_score(rows[found] or [], known) >= 2):
            skip += found
    preamble = tuple(line for line in lines[:skip] if not _is_comment(line))
    header = lines[skip]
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
    split_time = None
    if len(first) > len(headers):
        split_time = _split_time(headers, first)
        if split_time is None or len(first) != len(headers) + 1:
            line = len(lines) - len(rest) + 1
            raise SweepFormatError(path, f"the header (line {skip + 1}: {header[:60]!r}) has {len(headers)} columns "
                                   f"but the first data row (line {line}) has {len(first)}",
                                   "start the lines before the header with #, or name the columns as rigid does "
                                   "(t, z_left [mm], ...) or in the rig file's [channels] table")
    data = len(lines) - len(rest)
    return _Layout(delim=delim, skip=skip, headers=headers, units_row=units_row, decimal=decimal, first=first,
                   offset=sum(sizes[:data]), quoted=any('"' in line for line in lines[skip:]), preamble=preamble,
                   split_time=split_time)


def _split_time(headers: list[str], first: list[str]) -> int | None:
    """The time column's index when a comma delimiter splits its stamps' decimal comma off
    (``2026-03-14 08:15:02,123`` unquoted: one cell more than the header), else None."""
    for i, h in enumerate(headers):
        if split_unit(h.strip())[0].strip().lower() in TIME_NAMES and i + 1 < len(first) \
                and _TIME_OF_DAY.fullmatch(first[i].strip()) and _FRACTION_CELL.fullmatch(first[i + 1].strip()):
            return i
    return None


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
        self.last = b""  # the last byte read

    @property
    def cut(self) -> bool:
        """Whether the text read so far ends inside a line (no line end after its last row)."""
        return self.last not in (b"", b"\n", b"\r")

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
            self.last = b[-1:]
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
             sha256: _Hash | None = None, known: frozenset[str] | None = None,
             date_order: str | None = None) -> RawTable:
    """Read a CSV (or ``.csv.gz``) log; only the selected columns are parsed.

    Real-world shapes are recognised: ``#`` comment lines (and blank lines) before the header,
    a preamble without ``#`` (the header is then the first row of channel names rigid knows:
    ``known``), a units row under the header (``s;mm;bar``), ``;`` or tab separators with a
    decimal comma, a time column named ``t``, ``time``, ``Time`` or ``TIME [s]``, and a time
    column of date-time text (:mod:`rigid.io._stamps`: ISO 8601 with a decimal point or comma,
    ``dd.mm.yyyy hh:mm:ss,fff``, ``dd/mm/yyyy ...``), which comes back as ``datetime64[ns]``
    (UTC when the text carries an offset; ``RawTable.time_start`` keeps the first stamp with
    its own offset).  A file that ends inside a row (cut by another program, or a copy
    interrupted) gives its complete rows and a note naming the row left out.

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
    known : frozenset of str, optional
        The column names that mark the header row (:func:`known_names`; default: rigid's
        channel and time-column names).
    date_order : {"day-first", "month-first"}, optional
        The order of ``dd/mm/yyyy``-like dates the time column cannot tell by itself (the rig
        file's ``[log] date_order``).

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
    lay = _layout(path, known)
    headers = lay.headers
    names, units = _names_and_units(path, lay)
    keep = [i for i, n in enumerate(names) if select is None or select(n)]
    include = [headers[i] for i in keep]
    out = RawTable(units={names[i]: units[names[i]] for i in keep},
                   headers={names[i]: headers[i].strip() for i in keep})
    it = names.index("t") if "t" in names and names.index("t") in keep else None
    time_header = headers[it] if it is not None and not _numeric_time(lay, it) else None
    bad: list[tuple[int, int, int]] = []
    with _text_stream(path, source, len(include)) as raw:
        stream = _Reader(raw, lay.offset, sha256)
        table = _parse(lay, include, time_header, stream, bad) if include else None
        stream.drain()  # no column, or a cell pyarrow refused: the rest hashed too
    if table is not None:
        table = _complete_rows(path, table, bad, stream.cut, out.notes)
        cols = {h: table.column(h) for h in table.column_names}
        del table  # each column's chunks are released once it is converted
        _from_columns(path, cols, lay, keep, names, time_header, out, date_order)
    elif include:
        _read_pandas(path, lay, keep, names, out, source=_budgeted(path, len(include)), cut=stream.cut,
                     date_order=date_order)
    return out


def _cut_note(path: str, row: int) -> str:
    return (f"{path}: the file ends inside data row {row} (no line end after it: cut by another program, or a copy "
            f"interrupted?); that row is left out and the {row - 1} complete rows are read")


def _complete_rows(path: str, table: pa.Table, bad: list[tuple[int, int, int]], cut: bool,
                   notes: list[str]) -> pa.Table:
    """The table of the complete rows: a file that ends inside a row (``cut``) loses that row,
    with a note; any other row of the wrong length (``bad``: row, fields, fields expected) is
    a SweepFormatError naming it."""
    rows = table.num_rows + len(bad)
    if cut and bad and bad[-1][0] in (rows, -1) and bad[-1][1] < bad[-1][2]:
        bad = bad[:-1]  # the last row, cut short
        notes.append(_cut_note(path, rows))
    elif cut and table.num_rows:
        table = table.slice(0, table.num_rows - 1)  # its last cell may be cut mid-number
        notes.append(_cut_note(path, rows))
    if bad:
        row, got, expected = bad[0]
        where = f"data row {row}" if row > 0 else "a data row"
        raise SweepFormatError(path, f"malformed CSV ({where} has {got} fields, the header {expected})",
                               "check the row lengths and the delimiter")
    return table


def _from_columns(path: str, cols: dict[str, pa.ChunkedArray], lay: _Layout, keep: list[int], names: list[str],
                  time_header: str | None, out: RawTable, date_order: str | None) -> None:
    """The parsed columns (by header, taken out of ``cols`` one by one) into ``out`` as numpy
    (the date-time text of the time column converted)."""
    headers = lay.headers
    for i in keep:
        arr = cols.pop(headers[i])
        if headers[i] == time_header and not pa.types.is_floating(arr.type):
            if lay.split_time is not None:  # "2026-03-14 08:15:02" and "123": the stamp rejoined
                arr = pc.binary_join_element_wise(arr, cols.pop(_FRACTION), ",")
            out.columns[names[i]], out.time_start = _time_column(path, arr, lay.decimal, date_order)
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


def _parse(lay: _Layout, include: list[str], time_header: str | None, stream: _Reader,
           bad: list[tuple[int, int, int]]) -> pa.Table | None:
    """pyarrow's parse of the selected columns of the data rows (float64 given, not inferred;
    a date-time time column as text); None when a cell does not fit (the caller falls back to
    the tolerant reader).  Rows of the wrong length are left out and listed in ``bad`` (data
    row, fields, fields expected) for the caller to judge.  Quoted line breaks are looked for
    only when the lines sniffed hold a quote (else a block may end inside a quoted cell:
    refused, and read by the tolerant reader)."""
    types = {h: pa.float64() for h in include if h != time_header}
    if time_header is not None:
        types[time_header] = pa.string()
    include = list(include)
    if lay.split_time is not None and time_header is not None:
        types[_FRACTION] = pa.string()
        include.append(_FRACTION)

    def wrong_length(row: Any) -> str:
        bad.append((int(row.number), int(row.actual_columns), int(row.expected_columns)))
        return "skip"

    try:
        return pacsv.read_csv(
            stream,
            # one thread: pyarrow's threaded reader pulling from a Python stream failed now and then
            # under load ("a chunk failed converting for an unknown reason")
            read_options=pacsv.ReadOptions(column_names=lay.columns, block_size=BLOCK_SIZE, use_threads=False),
            parse_options=pacsv.ParseOptions(delimiter=lay.delim, newlines_in_values=lay.quoted,
                                             invalid_row_handler=wrong_length),
            convert_options=pacsv.ConvertOptions(include_columns=include, column_types=types,
                                                 decimal_point=lay.decimal),
            # the system allocator hands freed blocks back at once: lower peak memory
            memory_pool=pa.system_memory_pool(),
        )
    except pa.ArrowInvalid:
        bad.clear()
        return None


def _time_column(path: str, col: pa.ChunkedArray | pa.Array | pd.Series, decimal: str,
                 date_order: str | None) -> tuple[np.ndarray, str]:
    """A time column that is not plain floats: numbers -> float64, date-time text ->
    datetime64[ns] (:func:`rigid.io._stamps.parse_stamps`), anything else -> object (validation
    names the row); and the first stamp with its UTC offset ("" for numbers)."""
    out: np.ndarray  # pandas has no type information: the arrays' type is declared here
    if isinstance(col, pd.Series):
        if col.dtype.kind in "iuf":
            out = col.to_numpy(dtype=np.float64)
            return out, ""
        if col.dtype.kind == "M" or isinstance(col.dtype, pd.DatetimeTZDtype):
            return _naive_utc(col), ""
        cells = col.to_numpy(dtype=object)
        text = pa.array([c if isinstance(c, str) else None for c in cells], type=pa.string())
    else:
        text = col.combine_chunks() if isinstance(col, pa.ChunkedArray) else col
        cells = None
    if pa.types.is_integer(text.type) or pa.types.is_floating(text.type):
        out = text.to_numpy(zero_copy_only=False).astype(np.float64)
        return out, ""
    text = pc.utf8_trim_whitespace(text)
    try:
        numbers = pc.cast(pc.replace_substring(text, ",", ".") if decimal == "," else text, pa.float64())
        if numbers.null_count == text.null_count:
            out = numbers.to_numpy(zero_copy_only=False)
            return out, ""
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        pass
    from rigid.io._stamps import parse_stamps

    found = parse_stamps(path, text, date_order=date_order)
    if found is not None:
        return found.values, found.start
    out = cells if cells is not None else text.to_numpy(zero_copy_only=False).astype(object)
    return out, ""


def _naive_utc(col: pd.Series) -> np.ndarray:
    if isinstance(col.dtype, pd.DatetimeTZDtype):
        col = col.dt.tz_convert("UTC").dt.tz_localize(None)
    out: np.ndarray = col.to_numpy(dtype="datetime64[ns]")  # pandas has no type information
    return out


def _read_pandas(path: str, lay: _Layout, keep: list[int], names: list[str], out: RawTable,
                 source: str | io.RawIOBase | None = None, *, cut: bool = False,
                 date_order: str | None = None) -> None:
    """Slow path that tolerates text cells (so validation can say where they are); ``source``:
    the stream to read instead of ``path`` (a budget-capped .csv.gz); ``cut``: the file ends
    inside its last row (left out, with a note)."""
    import warnings

    skip = list(range(lay.skip + 1)) + ([lay.skip + 1] if lay.units_row is not None else [])
    try:
        # no usecols: pandas then rejects rows with too many fields instead of ignoring them;
        # index_col=False and its warning an error: a longer row never shifts the columns
        src = path if source is None or isinstance(source, str) else io.BufferedReader(source, 1 << 20)
        with warnings.catch_warnings():
            warnings.simplefilter("error", pd.errors.ParserWarning)
            df = pd.read_csv(src, sep=lay.delim, encoding="utf-8-sig", low_memory=False, header=None,
                             names=lay.columns, index_col=False, skiprows=skip, decimal=lay.decimal,
                             skip_blank_lines=False, dtype=str if lay.split_time is not None else None)
        if cut and len(df):
            df = df.iloc[:-1]
            out.notes.append(_cut_note(path, len(df) + 1))
        if lay.split_time is not None:
            i = lay.split_time
            joined = df.iloc[:, i].str.cat(df[_FRACTION], sep=",")
            df = df.drop(columns=[_FRACTION])
            df.iloc[:, i] = joined
        df = df.iloc[:, keep]
    except (pd.errors.ParserError, pd.errors.ParserWarning, UnicodeDecodeError) as e:
        raise SweepFormatError(path, f"malformed CSV ({str(e).strip().splitlines()[0]})",
                               "check the row lengths and the delimiter") from None
    except (OSError, EOFError, zlib.error) as e:
        raise SweepFormatError(path, f"corrupt or truncated file ({e})", "re-export the log") from None
    for j, i in enumerate(keep):
        col = df.iloc[:, j]
        if names[i] == "t" and col.dtype.kind != "f":
            out.columns["t"], out.time_start = _time_column(path, col, lay.decimal, date_order)
            continue
        if col.dtype.kind == "f":
            out.columns[names[i]] = col.to_numpy(dtype=np.float64)
        elif lay.decimal == "," and col.dtype.kind in "OU" or isinstance(col.dtype, pd.StringDtype):
            # pandas converts a decimal comma only in all-numeric columns: do the cells here
            out.columns[names[i]] = col.map(lambda c: c.replace(",", ".") if isinstance(c, str) and lay.decimal == ","
                                            else c).to_numpy(dtype=object)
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
