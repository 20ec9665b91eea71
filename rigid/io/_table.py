"""The raw table every reader returns before renaming, unit conversion and validation."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pandas as pd

from rigid.exceptions import SweepFormatError
from rigid.units import split_unit

__all__ = ["RawTable", "Selector", "parse_headers", "datetimes_to_seconds"]

#: called with a column's name (unit stripped); True to read the column
Selector = Callable[[str], bool]


@dataclass(slots=True)
class RawTable:
    """Columns as found in the file.

    Attributes
    ----------
    columns : dict of str to ndarray
        Column name (unit stripped) -> values as read (float64, or object for text cells).
    units : dict of str to str or None
        Column name -> unit from the header brackets or the file's metadata.
    headers : dict of str to str
        Column name -> the header as written in the file (for messages).
    rig_text : str or None
        A rig description (TOML) embedded in the file.
    inspected : dict of str to (ndarray, object)
        Column name -> (its values, what the reader's ``inspect`` callback found in them);
        valid for exactly that array (a converted column is a new one).
    notes : list of str
        What the reader found and the loader passes on as the log's validation notes (a row
        left out of a file cut mid-row, the decoding library's own messages).
    time_start : str
        The first time stamp of a date-time time column in ISO 8601 with the UTC offset the
        file wrote ("" when the reader leaves it to :func:`datetimes_to_seconds`).
    """

    columns: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str | None] = field(default_factory=dict)
    headers: dict[str, str] = field(default_factory=dict)
    rig_text: str | None = None
    inspected: dict[str, tuple[np.ndarray, object]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    time_start: str = ""


def parse_headers(path: str, headers: list[str]) -> tuple[list[str], dict[str, str | None]]:
    """Split ``headers`` into names and units; SweepFormatError on empty or duplicated names."""
    names: list[str] = []
    units: dict[str, str | None] = {}
    for i, h in enumerate(headers, start=1):
        name, unit = split_unit(str(h))
        if not name:
            raise SweepFormatError(path, f"column {i} of the header has no name (header: {h!r})",
                                   "give every column a name, e.g. z_left [mm]")
        if name in units:
            raise SweepFormatError(path, f"column name {name!r} appears twice in the header",
                                   "rename one of the columns")
        names.append(name)
        units[name] = unit
    return names, units


#: a text cell that starts like an ISO 8601 date and time ("2024-05-02 08:15:00", "2024-05-02T08:15")
_ISO_START = re.compile(r"^\s*\d{4}-\d{2}-\d{2}[ T]\d{2}:\d{2}")


def _as_datetimes(col: np.ndarray) -> pd.DatetimeIndex | None:
    """``col`` as datetimes when it holds datetimes (datetime64, Timestamps or ISO text), else None."""
    if col.dtype.kind == "M":
        return pd.DatetimeIndex(col)
    if col.dtype.kind != "O" or col.size == 0:
        return None
    first = next((x for x in col[: 1000] if x is not None and not (isinstance(x, float) and x != x)), None)
    import datetime as _dt

    if isinstance(first, (_dt.datetime, np.datetime64)):
        pass
    elif not (isinstance(first, str) and _ISO_START.match(first)):
        return None
    try:
        return pd.DatetimeIndex(pd.to_datetime(pd.Series(col), format="ISO8601" if isinstance(first, str) else None))
    except (ValueError, TypeError, OverflowError):
        return None  # mixed cells: left to the numeric check, which names the row


def datetimes_to_seconds(raw: RawTable, is_time: Callable[[str], bool]) -> str:
    """Turn datetime columns of ``raw`` into seconds from their first sample (in place).

    Parameters
    ----------
    raw : RawTable
        As a reader returned it; datetime columns are ``datetime64`` arrays, arrays of
        ``datetime``/``Timestamp`` objects or ISO 8601 text.
    is_time : callable
        True for the column that is the log's time channel ``t``.

    Returns
    -------
    str
        The time channel's first time stamp in ISO 8601 (with its UTC offset when the file gives
        one, none for a naive time), "" when the time channel is not a datetime column.
    """
    start = ""
    for name in list(raw.columns):
        ts = _as_datetimes(raw.columns[name])
        if ts is None:
            continue
        valid = ~ts.isna()
        if not valid.any():
            continue
        t0 = ts[int(np.flatnonzero(valid)[0])]
        ns = (ts - t0).to_numpy(dtype="timedelta64[ns]").astype(np.int64).astype(np.float64)
        ns[~valid] = np.nan
        raw.columns[name] = ns * 1e-9
        raw.units[name] = "s"
        if is_time(name) and not start:
            start = t0.isoformat()
    return start
