"""Units of the channels in log files: parse ``"name [unit]"``, convert to SI and back.

Inside rigid everything is SI (s, m, Pa, m^3/s, N).  Files may carry engineering units in
brackets after the column name, e.g. ``z_left [mm]`` or ``q_left_a [l/min]``; a column without a
unit is taken as SI.  Conversion happens here and in the readers/writers of :mod:`rigid.io`
only.

Examples
--------
>>> from rigid.units import split_unit, to_si
>>> split_unit("z_left [mm]")
('z_left', 'mm')
>>> float(to_si(12.5, "mm", quantity="length"))
0.0125
"""

from __future__ import annotations

import re
from typing import overload

import numpy as np
import numpy.typing as npt

from rigid.exceptions import UnitError

__all__ = [
    "UNITS",
    "SI_UNIT",
    "split_unit",
    "join_unit",
    "unit_factor",
    "to_si",
    "from_si",
    "quantity_of_unit",
]

#: SI unit of each quantity
SI_UNIT: dict[str, str] = {
    "time": "s",
    "length": "m",
    "pressure": "Pa",
    "flow": "m3/s",
    "force": "N",
}

_PSI_PA = 6894.757293168361  # 1 lbf/in^2 in Pa (NIST SP 811)

#: unit -> (quantity, factor to SI); ``value_si = value * factor``
UNITS: dict[str, tuple[str, float]] = {
    # time
    "s": ("time", 1.0),
    "ms": ("time", 1e-3),
    "us": ("time", 1e-6),
    "µs": ("time", 1e-6),
    "μs": ("time", 1e-6),
    "ns": ("time", 1e-9),
    # length
    "m": ("length", 1.0),
    "cm": ("length", 1e-2),
    "mm": ("length", 1e-3),
    "um": ("length", 1e-6),
    "µm": ("length", 1e-6),
    "μm": ("length", 1e-6),
    # pressure
    "Pa": ("pressure", 1.0),
    "kPa": ("pressure", 1e3),
    "MPa": ("pressure", 1e6),
    "bar": ("pressure", 1e5),
    "mbar": ("pressure", 1e2),
    "psi": ("pressure", _PSI_PA),
    # flow
    "m3/s": ("flow", 1.0),
    "m^3/s": ("flow", 1.0),
    "m³/s": ("flow", 1.0),
    "l/min": ("flow", 1e-3 / 60.0),
    "L/min": ("flow", 1e-3 / 60.0),
    "l/s": ("flow", 1e-3),
    "L/s": ("flow", 1e-3),
    "cm3/s": ("flow", 1e-6),
    "cm^3/s": ("flow", 1e-6),
    "cm³/s": ("flow", 1e-6),
    # force
    "N": ("force", 1.0),
    "kN": ("force", 1e3),
}

_BRACKET = re.compile(r"^\s*(?P<name>.*?)\s*\[(?P<unit>[^\[\]]*)\]\s*$")


def split_unit(column: str) -> tuple[str, str | None]:
    """Split a column header into the channel name and its bracketed unit.

    Parameters
    ----------
    column : str
        Header such as ``"z_left [mm]"`` or ``"t"``.

    Returns
    -------
    name : str
        The name without the unit, stripped of surrounding blanks.
    unit : str or None
        The unit inside the brackets (stripped), or None when there is none.

    Examples
    --------
    >>> split_unit("p_left_a [bar]")
    ('p_left_a', 'bar')
    >>> split_unit("t")
    ('t', None)
    """
    m = _BRACKET.match(column)
    if m is None:
        return column.strip(), None
    unit = m.group("unit").strip()
    return m.group("name"), (unit or None)


def join_unit(name: str, unit: str | None) -> str:
    """Inverse of :func:`split_unit`: ``("z_left", "mm") -> "z_left [mm]"``."""
    return f"{name} [{unit}]" if unit else name


def quantity_of_unit(unit: str, *, path: str = "", channel: str = "") -> str:
    """The quantity (``"time"``, ``"length"``, ...) a unit measures; UnitError if unknown."""
    try:
        return UNITS[unit][0]
    except KeyError:
        raise UnitError(
            unit,
            f"is unknown; known units: {', '.join(sorted(UNITS))}",
            path=path,
            channel=channel,
        ) from None


def unit_factor(
    unit: str | None, *, quantity: str | None = None, path: str = "", channel: str = ""
) -> float:
    """Factor that converts values in ``unit`` to SI (``si = value * factor``).

    Parameters
    ----------
    unit : str or None
        The unit; None (no unit) means SI, factor 1.
    quantity : str, optional
        The quantity the channel must carry (see ``CHANNEL_QUANTITY``); a unit of another
        quantity raises :class:`~rigid.exceptions.UnitError`.  None accepts any known unit.
    path, channel : str, optional
        Where the unit was found, for the error message.

    Raises
    ------
    UnitError
        Unknown unit, or a unit of the wrong quantity.
    """
    if unit is None:
        return 1.0
    q = quantity_of_unit(unit, path=path, channel=channel)
    if quantity is not None and q != quantity:
        choices = ", ".join(u for u, (qq, _) in UNITS.items() if qq == quantity)
        raise UnitError(
            unit,
            f"is a {q} unit but the channel is a {quantity}; use one of: {choices}",
            path=path,
            channel=channel,
        )
    return UNITS[unit][1]


@overload
def to_si(value: float, unit: str | None, *, quantity: str | None = ...) -> float: ...
@overload
def to_si(
    value: npt.NDArray[np.float64], unit: str | None, *, quantity: str | None = ...
) -> npt.NDArray[np.float64]: ...


def to_si(value, unit, *, quantity=None, path="", channel=""):
    """Convert ``value`` from ``unit`` to SI.

    Parameters
    ----------
    value : float or ndarray
        Values in ``unit``.
    unit : str or None
        Unit of the values (None: already SI; returned unchanged, no copy).
    quantity : str, optional
        Expected quantity, checked (see :func:`unit_factor`).

    Returns
    -------
    float or ndarray
        ``value * factor``; a new array unless the factor is exactly 1.
    """
    f = unit_factor(unit, quantity=quantity, path=path, channel=channel)
    if f == 1.0:
        return value
    return value * f


def from_si(value: float | npt.NDArray[np.float64], unit: str | None, *, quantity: str | None = None,
            path: str = "", channel: str = "") -> float | npt.NDArray[np.float64]:
    """Convert SI ``value`` to ``unit`` (inverse of :func:`to_si`).

    Round trips ``to_si(from_si(x, u), u)`` agree with ``x`` to a few ulp (one multiply and
    one divide); they are exact when the factor is 1.
    """
    f = unit_factor(unit, quantity=quantity, path=path, channel=channel)
    if f == 1.0:
        return value
    return value / f
