"""Date-time text of a time column as plants export it.

Recognised (the whole column in one form):

- ISO 8601, year first, with a decimal point or a decimal comma before the fraction of a
  second and an optional UTC offset: ``2026-03-14 08:15:02,123``, ``2026-03-14T08:15:02.123+01:00``
  (also ``2026/03/14 ...``);
- day first: ``14.03.2026 08:15:02,123`` (a dotted date is always day first),
  ``14/03/2026 08:15:02.123`` or ``14-03-2026 ...``, whose day/month order is taken from the
  column (a first field above 12 is a day, a second field above 12 a day of a month-first
  date) or from the rig file's ``[log] date_order``; a column that cannot tell and has no
  declaration is refused with one line saying how to declare it.

The text is taken apart and put together again as ISO 8601 by pyarrow's compute functions
(no Python loop over the rows) and parsed by pyarrow's ISO 8601 cast.
"""

from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from rigid.exceptions import SweepFormatError

__all__ = ["parse_stamps", "Stamps", "DATE_ORDERS"]

#: ``[log] date_order`` values of the rig file
DATE_ORDERS = ("day-first", "month-first")

_TIME = r"(?P<hh>\d{1,2}):(?P<mi>\d{2})(?::(?P<ss>\d{2}))?(?:[.,](?P<frac>\d{1,9}))?\s*(?P<tz>Z|z|[+-]\d{2}:?\d{2})?"
_YEAR_FIRST = r"^\s*(?P<y>\d{4})[-/](?P<a>\d{1,2})[-/](?P<b>\d{1,2})[T ]\s*" + _TIME + r"\s*$"
_DAY_FIRST = r"^\s*(?P<a>\d{1,2})(?P<s1>[./-])(?P<b>\d{1,2})(?P<s2>[./-])(?P<y>\d{4})[T ]\s*" + _TIME + r"\s*$"


@dataclass(frozen=True, slots=True)
class Stamps:
    """A parsed date-time column: ``values`` datetime64[ns] (UTC when the text has offsets,
    else as written) and ``start``: the first stamp in ISO 8601, with its own UTC offset when
    the text gives one."""

    values: np.ndarray
    start: str


def _field(parts: pa.StructArray, name: str) -> pa.Array:
    return parts.field(name)


def _pad2(a: pa.Array) -> pa.Array:
    return pc.utf8_lpad(a, width=2, padding="0")


def _ints(a: pa.Array) -> np.ndarray:
    out: np.ndarray = pc.cast(a, pa.int64()).to_numpy(zero_copy_only=False)
    return out


def _day_first(path: str, parts: pa.StructArray, sep: str, date_order: str | None, example: str) -> bool:
    """Whether the dates ``a<sep>b<sep>yyyy`` are day first: a dotted date always is; else the
    column decides (a field above 12 can only be the day), else the rig file's declaration."""
    a, b = _ints(_field(parts, "a")), _ints(_field(parts, "b"))
    day_a, day_b = bool((a > 12).any()), bool((b > 12).any())
    if day_a and day_b:
        raise SweepFormatError(path, f"the time column's dates (first {example!r}) have days above 12 in both "
                               "the first and the second field", "write the dates as yyyy-mm-dd")
    if day_a or day_b:
        found = "day-first" if day_a else "month-first"
        if date_order is not None and date_order != found:
            raise SweepFormatError(path, f"the rig file says [log] date_order = {date_order!r} but the time column "
                                   f"has a date ({example!r} ...) that only reads {found}",
                                   f"remove the declaration or set it to {found!r}")
        return day_a
    if sep == "." or bool((a == b).all()):
        return True  # a dotted date is day first; equal fields read the same either way
    if date_order is None:
        raise SweepFormatError(path, f"the time column's dates (first {example!r}) read day first or month first "
                               "(no field above 12)",
                               'say which in the rig file: [log] date_order = "day-first" (or "month-first")')
    return date_order == "day-first"


def parse_stamps(path: str, text: pa.Array | pa.ChunkedArray, *, date_order: str | None = None) -> Stamps | None:
    """``text`` (a string column) as date-times, or None when it is not date-time text in one
    of the recognised forms (the caller keeps the cells, and validation names the first bad one).

    Raises
    ------
    SweepFormatError
        Dates whose day/month order the column cannot tell and the rig file does not declare, or
        that contradict the declaration.
    """
    if isinstance(text, pa.ChunkedArray):
        text = text.combine_chunks()
    if len(text) == 0 or not pa.types.is_string(text.type) and not pa.types.is_large_string(text.type):
        return None
    first = text[0].as_py()
    if not isinstance(first, str):
        return None
    if _ISO.match(first):  # year first: pyarrow's own ISO 8601 parse, ten times the speed of the pattern
        fast = pc.replace_substring(text, ",", ".") if "," in first else text
        for typ in (pa.timestamp("ns"), pa.timestamp("ns", tz="UTC")):
            try:
                stamps = pc.cast(fast, typ)
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
                continue
            head = _parse(path, text.slice(0, 1), date_order)  # the first stamp as written (its offset)
            if head is None or stamps.null_count:
                break
            if typ.tz is not None:
                stamps = pc.cast(stamps, pa.timestamp("ns"))  # UTC, naive
            values: np.ndarray = stamps.to_numpy(zero_copy_only=False).astype("datetime64[ns]")
            return Stamps(values=values, start=head.start)
    return _parse(path, text, date_order)


#: a cell that starts like a year-first ISO 8601 date-time
_ISO = re.compile(r"^\s*\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}")


def _parse(path: str, text: pa.Array, date_order: str | None) -> Stamps | None:
    """:func:`parse_stamps` by taking every cell apart with the patterns."""
    first = str(text[0].as_py())
    for pattern, year_first in ((_YEAR_FIRST, True), (_DAY_FIRST, False)):
        parts = pc.extract_regex(text, pattern)
        if parts.null_count == 0 and bool(pc.all(parts.is_valid()).as_py()):
            break
    else:
        return None
    if not year_first:
        s1, s2 = pc.unique(_field(parts, "s1")), pc.unique(_field(parts, "s2"))
        if len(s1) != 1 or len(s2) != 1 or s1[0] != s2[0]:
            return None
        day_first = _day_first(path, parts, str(s1[0].as_py()), date_order, first.strip())
        month, day = (_field(parts, "b"), _field(parts, "a")) if day_first else (_field(parts, "a"), _field(parts, "b"))
    else:
        month, day = _field(parts, "a"), _field(parts, "b")
    ss = pc.if_else(pc.equal(_field(parts, "ss"), ""), "00", _field(parts, "ss"))
    frac = _field(parts, "frac")
    frac = pc.if_else(pc.equal(frac, ""), "", pc.binary_join_element_wise(".", frac, ""))
    tz = pc.utf8_upper(_field(parts, "tz"))
    tz = pc.replace_substring_regex(tz, r"^([+-]\d\d)(\d\d)$", r"\1:\2")
    n_tz = len(tz) - int(pc.sum(pc.equal(tz, "")).as_py() or 0)
    if n_tz not in (0, len(tz)):
        return None  # offsets on some stamps only: validation names the first cell
    iso = pc.binary_join_element_wise(_field(parts, "y"), "-", _pad2(month), "-", _pad2(day), "T",
                                      _pad2(_field(parts, "hh")), ":", _field(parts, "mi"), ":", ss, frac, tz, "")
    try:
        stamps = pc.cast(iso, pa.timestamp("ns", tz="UTC") if n_tz else pa.timestamp("ns"))
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        return None  # e.g. month 13, hour 25: not date-times
    if n_tz:
        stamps = pc.cast(stamps, pa.timestamp("ns"))  # UTC, naive
    values: np.ndarray = stamps.to_numpy(zero_copy_only=False).astype("datetime64[ns]")
    start_text = str(iso[0].as_py())
    try:
        start = _dt.datetime.fromisoformat(start_text.replace("Z", "+00:00")).isoformat()
    except ValueError:
        start = start_text
    return Stamps(values=values, start=start)
