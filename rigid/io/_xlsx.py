"""Excel ``.xlsx`` logs as input, read by openpyxl (optional extra ``rigid[xlsx]``).

One sheet holds the log: the sheet whose header row holds channel names rigid knows (found as in
a CSV file after a preamble: :func:`rigid.io._csv.find_header`), or the one sheet with cells,
or the sheet the rig file names (``[log] sheet = "Data"``).  Rows above the header are a
preamble and skipped; a units row under the header gives the units of columns without
brackets, as in CSV.  Numbers are read as Excel stores them (the shortest round-trip text of a
float64: bit-exact); date-time cells, and date-time text (:mod:`rigid.io._stamps`), in the time
column become seconds from the first stamp.  A workbook with several sheets of log data and no
``[log] sheet`` is refused with one line naming them.

The sheet is streamed (openpyxl's read-only mode) and collected in blocks of float64 columns;
the memory budget is checked before, from the size the archive declares for its sheets'
decompressed XML (:func:`declared_values`).
"""

from __future__ import annotations

import datetime as _dt
import zipfile
from types import ModuleType
from typing import Any, Iterator, Sequence

import numpy as np
import pyarrow as pa

from rigid.exceptions import OptionalDependencyError, SweepFormatError
from rigid.io._table import RawTable, Selector

__all__ = ["read_xlsx", "declared_values", "MIN_CELL_BYTES"]

#: rows looked at for the header (as many lines as a CSV file's sniff)
_SNIFF_ROWS = 200
#: rows collected as Python values before they become float64 blocks
_BLOCK_ROWS = 1 << 16
#: the fewest bytes of sheet XML a cell with a value takes (``<c r="A1"><v>0</v></c>`` is 20)
MIN_CELL_BYTES = 16


def _openpyxl() -> ModuleType:
    try:
        import openpyxl
    except ImportError:
        raise OptionalDependencyError("reading .xlsx logs", "xlsx", "openpyxl") from None
    return openpyxl


def declared_values(path: str) -> tuple[float, str]:
    """An upper bound of the values a workbook's sheet holds, from the decompressed sizes its
    archive declares for its largest sheet and its shared strings (zipfile hands out no more
    than an entry declares), and where the count came from."""
    with zipfile.ZipFile(path) as z:
        sizes = [i.file_size for i in z.infolist() if i.filename.startswith("xl/worksheets/")
                 and i.filename.endswith(".xml")]
        shared = sum(i.file_size for i in z.infolist() if i.filename == "xl/sharedStrings.xml")
    largest = float(max(sizes, default=0))
    # the shared strings (held whole by openpyxl) counted as cells too
    return (largest + shared) / MIN_CELL_BYTES, f"workbook sheet of {largest / 1e6:.3g} MB of XML" + (
        f" and {shared / 1e6:.3g} MB of shared strings" if shared else "")


def _text(v: object) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (_dt.datetime, _dt.date, _dt.time)):
        return v.isoformat()
    return str(v)


def _cells(row: Sequence[object]) -> list[str] | None:
    """A row's cells as text (trailing empty cells dropped), None for an empty row."""
    cells = [_text(v) for v in row]
    while cells and not cells[-1].strip():
        cells.pop()
    return cells or None


def _sniff(ws: Any) -> list[list[str] | None]:
    out: list[list[str] | None] = []
    for row in ws.iter_rows(max_row=_SNIFF_ROWS, values_only=True):
        out.append(_cells(row))
    return out


def _choose(path: str, wb: Any, sheet: str | None, known: frozenset[str]) -> tuple[Any, list[list[str] | None], int]:
    """The sheet of the log, its first rows and the header's index among them."""
    from rigid.io._csv import find_header

    names = [ws.title for ws in wb.worksheets]
    if sheet is not None:
        if sheet not in names:
            raise SweepFormatError(path, f"the rig file's [log] sheet = {sheet!r} is not a sheet of the workbook",
                                   f"sheets: {', '.join(names)}")
        ws = wb[sheet]
        rows = _sniff(ws)
        head = find_header(rows, known)
        return ws, rows, head if head is not None else _first_row(path, rows, sheet)
    found: list[tuple[Any, list[list[str] | None], int]] = []
    filled: list[tuple[Any, list[list[str] | None]]] = []
    for ws in wb.worksheets:
        rows = _sniff(ws)
        if any(r is not None for r in rows):
            filled.append((ws, rows))
        head = find_header(rows, known)
        if head is not None:
            found.append((ws, rows, head))
    if len(found) > 1:
        which = ", ".join(repr(ws.title) for ws, _, _ in found)
        raise SweepFormatError(path, f"{len(found)} sheets hold log data ({which})",
                               f"name the one to read in the rig file: [log] sheet = {found[0][0].title!r}")
    if found:
        return found[0]
    if len(filled) == 1:
        ws, rows = filled[0]
        return ws, rows, _first_row(path, rows, ws.title)
    raise SweepFormatError(path, "no sheet has a header row of channel names rigid knows" if filled else
                           "the workbook has no cells",
                           "name the columns as rigid does (t, z_left [mm], ...) or in the rig file's [channels] "
                           "table, or name the sheet: [log] sheet = \"...\"")


def _first_row(path: str, rows: list[list[str] | None], sheet: str) -> int:
    for k, r in enumerate(rows):
        if r is not None:
            return k
    raise SweepFormatError(path, f"sheet {sheet!r} has no header row in its first {_SNIFF_ROWS} rows",
                           "expected a header row such as t, z_left [mm], ...")


def _column(path: str, parts: list[np.ndarray], is_time: bool, date_order: str | None,
            out: RawTable, name: str) -> None:
    """A column's blocks into ``out``: float64 when every cell is a number (empty: NaN),
    datetime64 for date-time cells, date-time text parsed in the time column, else object
    (validation names the first cell that is not a number)."""
    col = np.concatenate(parts) if len(parts) != 1 else parts[0]
    if col.dtype.kind == "f":
        out.columns[name] = col
        return
    kinds = {type(v) for v in col if v is not None}
    if kinds and all(issubclass(k, (_dt.datetime, _dt.date)) for k in kinds):
        out.columns[name] = col  # datetime cells: seconds from the first in the loader
        return
    if is_time and kinds == {str}:
        from rigid.io._csv import _time_column

        text = pa.array([v if isinstance(v, str) else None for v in col], type=pa.string())
        out.columns[name], out.time_start = _time_column(path, text, ".", date_order)
        return
    out.columns[name] = col


def _block(rows: list[tuple], n: int) -> list[np.ndarray]:
    """``rows`` (n cells each) as one array per column: float64 when all numbers, else object."""
    out = []
    for j in range(n):
        cells = [r[j] if j < len(r) else None for r in rows]
        if all(c is None or (isinstance(c, (int, float)) and not isinstance(c, bool)) for c in cells):
            out.append(np.array([np.nan if c is None else c for c in cells], dtype=np.float64))
        else:
            out.append(np.array(cells, dtype=object))
    return out


def _data_rows(ws: Any, start: int) -> Iterator[tuple]:
    """The rows after ``start`` (0-based), trailing empty rows dropped."""
    empty: list[tuple] = []
    for row in ws.iter_rows(min_row=start + 1, values_only=True):
        if all(v is None or (isinstance(v, str) and not v.strip()) for v in row):
            empty.append(row)
            continue
        yield from empty
        empty.clear()
        yield row


def read_xlsx(path: str, select: Selector | None = None, *, known: frozenset[str] | None = None,
              date_order: str | None = None, sheet: str | None = None) -> RawTable:
    """Read an ``.xlsx`` log; see the module docstring.

    Parameters
    ----------
    path : str
        The workbook.
    select : callable, optional
        Called with each column name (unit stripped); columns for which it is False are skipped.
    known : frozenset of str, optional
        The column names that mark the header row (:func:`rigid.io._csv.known_names`).
    date_order : {"day-first", "month-first"}, optional
        As for CSV (the rig file's ``[log] date_order``).
    sheet : str, optional
        The sheet to read (the rig file's ``[log] sheet``).
    """
    from rigid.io._csv import _is_units_row, _Layout, _names_and_units, known_names

    openpyxl = _openpyxl()
    try:
        wb = openpyxl.load_workbook(path, read_only=True, data_only=True)
    except (zipfile.BadZipFile, KeyError, OSError, ValueError, EOFError) as e:
        raise SweepFormatError(path, f"damaged or not an Excel .xlsx workbook ({type(e).__name__}: {e})",
                               "re-export the log, or save it as .xlsx (Excel 2007 or later)") from None
    try:
        ws, rows, head = _choose(path, wb, sheet, known if known is not None else known_names())
        headers = rows[head] or []
        nxt = rows[head + 1] if head + 1 < len(rows) else None
        units_row = nxt if nxt is not None and _is_units_row(nxt + [""] * (len(headers) - len(nxt)), len(headers)) \
            else None
        if units_row is not None:
            units_row = units_row + [""] * (len(headers) - len(units_row))
        lay = _Layout(delim=",", skip=head, headers=headers, units_row=units_row, decimal=".", first=[])
        names, units = _names_and_units(path, lay)
        keep = [i for i, n in enumerate(names) if select is None or select(n)]
        parts: list[list[np.ndarray]] = [[] for _ in keep]
        pending: list[tuple] = []
        first_data = head + 1 + (1 if units_row is not None else 0)
        for row in _data_rows(ws, first_data):
            if len(row) > len(headers) and any(v is not None for v in row[len(headers):]):
                raise SweepFormatError(path, f"sheet {ws.title!r}: a data row has cells beyond the header's "
                                       f"{len(headers)} columns", "give every column a header", row=None)
            pending.append(tuple(row[i] if i < len(row) else None for i in keep))
            if len(pending) >= _BLOCK_ROWS:
                for j, arr in enumerate(_block(pending, len(keep))):
                    parts[j].append(arr)
                pending.clear()
        if pending or not any(parts):
            for j, arr in enumerate(_block(pending, len(keep))):
                parts[j].append(arr)
        out = RawTable(units={names[i]: units[names[i]] for i in keep},
                       headers={names[i]: headers[i].strip() for i in keep})
        for j, i in enumerate(keep):
            _column(path, parts[j], names[i] == "t", date_order, out, names[i])
            parts[j] = []
        return out
    finally:
        wb.close()
