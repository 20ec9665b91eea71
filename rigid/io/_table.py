"""The raw table every reader returns before renaming, unit conversion and validation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from rigid.exceptions import SweepFormatError
from rigid.units import split_unit

__all__ = ["RawTable", "Selector", "parse_headers"]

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
    """

    columns: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str | None] = field(default_factory=dict)
    headers: dict[str, str] = field(default_factory=dict)
    rig_text: str | None = None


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
