"""The rig description (docs/contract.md section 2): TOML in, frozen dataclasses out, and back.

A rig file says what the log cannot: the rig's name and number of degrees of freedom, the
cylinder geometry, the lever arms of a 2-DoF rig, values not to identify (``[known]``) and how
file columns map to canonical channel names (``[channels]``)::

    [rig]
    name = "caster 2 oscillator"
    dof = 2

    [cylinder]                   # shared; [cylinder.left] / [cylinder.right] override
    piston_area_m2 = 0.016       # or bore_m + rod_m; a single-rod cylinder: piston_area_a_m2 and
    chamber_volume_m3 = 1.15e-3  # piston_area_b_m2 (or bore_m + rod_a_m), chamber_volume_a/b_m3

    [geometry]
    l_h_left_m = 1.25
    l_h_right_m = 1.15
    l_s_left_m = 1.0             # extension: spring lever arms
    l_s_right_m = 1.0

    [known]
    mass_kg = 12000.0

    [channels]
    "LVDT_L" = "z_left"

Any other top-level table is kept verbatim in :attr:`RigDescription.extra` and written back.
``area_m2`` and ``volume_m3`` under ``[cylinder]`` are older names of ``piston_area_m2`` and
``chamber_volume_m3`` (:data:`rigid.parameters.OLDER_NAMES`), read as those.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

from rigid.exceptions import RigFileError
from rigid.parameters import with_current_names

__all__ = [
    "CylinderSpec",
    "RigDescription",
    "read_rig",
    "rig_from_dict",
    "rig_to_dict",
    "write_rig",
    "rig_to_toml",
    "rig_from_toml",
    "valid_known_names",
]

_HERE = "<RigDescription>"
_CYL_KEYS = ("piston_area_m2", "piston_area_a_m2", "piston_area_b_m2", "chamber_volume_m3", "chamber_volume_a_m3",
             "chamber_volume_b_m3", "bore_m", "rod_m", "rod_a_m", "rod_b_m")
#: an area given both as a number and by bore and rod is accepted when the two agree within this
#: relative difference (an area written to three significant digits); beyond it they contradict
_AREA_AGREE_RTOL = 5e-3
_GEOM_KEYS = ("l_h_left_m", "l_h_right_m", "l_s_left_m", "l_s_right_m")
_KNOWN_TABLES = ("rig", "cylinder", "geometry", "known", "channels")

# The [known] names the identification consumes today, by degrees of freedom: the keys of
# ``rigid.identify.mechanics.COLUMN_OF`` (io may not import identify, so the list is repeated
# here; tests/hostile/test_hostile_rig.py keeps the two in step).  Each maps to the sign its
# value must have: "+" positive, "0+" zero or positive (a spring stiffness of 0: a rig without
# springs), "" any finite number.  The parameter
# registry (rigid/parameters.py) is meant to become the single source of these names.
_KNOWN_NAMES: dict[int, dict[str, str]] = {
    2: {"mass_kg": "+", "inertia_kgm2": "+", "stiffness_heave_N_per_m": "0+", "stiffness_pitch_Nm_per_rad": "0+",
        "stiffness_coupling_N_per_rad": "", "damping_heave_Ns_per_m": "0+", "damping_pitch_Nms_per_rad": "0+",
        "damping_coupling_Ns_per_rad": "", "friction_coulomb_left_N": "0+", "friction_coulomb_right_N": "0+"},
    1: {"mass_kg": "+", "stiffness_heave_N_per_m": "0+", "damping_heave_Ns_per_m": "0+", "friction_coulomb_N": "0+",
        "stiffness_N_per_m": "0+", "damping_Ns_per_m": "0+"},  # the last two: older 1-DoF names
}


def valid_known_names(dof: int | None = None) -> tuple[str, ...]:
    """The parameter names a rig file may give under ``[known]`` (all when ``dof`` is None).

    Only these are held at their given value by the identification; any other name would be
    silently ignored, so :func:`rig_from_dict` refuses it.
    """
    if dof in _KNOWN_NAMES:
        return tuple(_KNOWN_NAMES[dof])
    return tuple(dict.fromkeys(k for d in _KNOWN_NAMES.values() for k in d))


def _check_known(known: Mapping[str, float], dof: int) -> None:
    """Refuse a [known] name the identification of a ``dof``-DoF rig does not use, or a value of
    the wrong sign."""
    names = _KNOWN_NAMES.get(dof, {})
    for k, v in known.items():
        if k not in names:
            raise RigFileError(_HERE, f"[known] unknown parameter {_short(k)} for a {dof}-DoF rig; "
                               f"valid names: {', '.join(names)}")
        sign = names[k]
        if (sign == "+" and not v > 0) or (sign == "0+" and not v >= 0):
            raise RigFileError(_HERE, f"[known] {k} = {v!r} must be {'positive' if sign == '+' else '>= 0'}")
        why = _implausible(k, v)
        if why:
            raise RigFileError(_HERE, f"[known] {why}; check the value and its unit")


def _finite(value: int | float) -> bool:
    """True for a finite float or an int that converts to one (a huge TOML integer does not)."""
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


#: the plausible magnitude of a non-zero rig value, by the unit its name ends in: far wider than any
#: mold oscillator, but it keeps values at the edge of the float range (1e308, a denormal 5e-324)
#: out of the arithmetic, where they would overflow or vanish into NaN
_MAGNITUDE: tuple[tuple[str, float, float], ...] = (
    ("_per_m", 1e-6, 1e15), ("_per_rad", 1e-6, 1e15),  # stiffness, damping (before "_m")
    # (the paper's didactic 1-DoF example: a 3 m^2 piston on 1.5e5 m^3 of oil)
    ("_kgm2", 1e-6, 1e12), ("_m2", 1e-12, 1e6), ("_m3", 1e-15, 1e9), ("_m", 1e-9, 1e6), ("_kg", 1e-3, 1e9),
    ("_N", 1e-6, 1e9),
)


def _implausible(key: str, value: float) -> str:
    """Why a rig value's magnitude is implausible for its quantity ("" when it is not)."""
    if value == 0:
        return ""
    for suffix, lo, hi in _MAGNITUDE:
        if key.endswith(suffix):
            if not lo <= abs(value) <= hi:
                return f"{key} = {_short(value)} is an implausible magnitude (allowed: {lo:g} to {hi:g})"
            return ""
    return ""


def _short(value: object) -> str:
    """``repr`` of a value, cut for messages (a rig file may hold a 4000-digit integer)."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _positive(key: str, value: object, *, allow_none: bool = True, allow_zero: bool = False) -> None:
    if value is None and allow_none:
        return
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool) and _finite(value)
          and (value >= 0 if allow_zero else value > 0))
    if not ok:
        what = "a finite number >= 0" if allow_zero else "a positive finite number"
        raise RigFileError(_HERE, f"{key} = {_short(value)} must be {what}")
    why = _implausible(key, float(value)) if value is not None else ""  # type: ignore[arg-type]
    if why:
        raise RigFileError(_HERE, f"{why}; check the value and its unit")


@dataclass(frozen=True, slots=True, kw_only=True)
class CylinderSpec:
    """Geometry of one hydraulic cylinder, per chamber.

    Chamber B pushes the mass up (docs/design.md section 2): the cylinder's force is
    ``p_b A_b - p_a A_a``.  A double-rod (symmetric) cylinder has ``A_a == A_b``; a single-rod
    (differential) one has the rod in one chamber, whose annulus is the smaller area.

    Attributes
    ----------
    piston_area_m2 : float or None
        The piston area of both chambers when they are alike [m^2]; None if unknown or when the
        chambers differ (then see ``piston_area_a_m2`` / ``piston_area_b_m2``).
    chamber_volume_m3 : float or None
        V0, each chamber's volume at mid-stroke including lines, when both are alike [m^3].
    piston_area_a_m2, piston_area_b_m2 : float or None
        The piston area of chamber A / B [m^2] (both set from ``piston_area_m2`` when that is given).
    chamber_volume_a_m3, chamber_volume_b_m3 : float or None
        Chamber A's / B's volume at mid-stroke, lines included [m^3].
    """

    piston_area_m2: float | None = None
    chamber_volume_m3: float | None = None
    piston_area_a_m2: float | None = None
    piston_area_b_m2: float | None = None
    chamber_volume_a_m3: float | None = None
    chamber_volume_b_m3: float | None = None

    def __post_init__(self) -> None:
        for both, one, other in (("piston_area_m2", "piston_area_a_m2", "piston_area_b_m2"),
                                 ("chamber_volume_m3", "chamber_volume_a_m3", "chamber_volume_b_m3")):
            for k in (both, one, other):
                _positive(k, getattr(self, k))
            v, a, b = getattr(self, both), getattr(self, one), getattr(self, other)
            if v is not None:
                for k, x in ((one, a), (other, b)):
                    if x is not None and x != v:
                        raise RigFileError(_HERE, f"{both} = {_short(v)} and {k} = {_short(x)} contradict; "
                                           f"give {both} (both chambers alike) or {one} and {other}")
                a = b = v
            elif (a is None) != (b is None):
                given, missing = (one, other) if a is not None else (other, one)
                raise RigFileError(_HERE, f"{given} given without {missing}; give both chambers' values "
                                   f"(or {both} when they are alike)")
            object.__setattr__(self, one, a)
            object.__setattr__(self, other, b)
            object.__setattr__(self, both, a if a is not None and a == b else None)

    @property
    def areas_known(self) -> bool:
        """Whether both chambers' piston areas are given."""
        return self.piston_area_a_m2 is not None and self.piston_area_b_m2 is not None

    @property
    def single_rod(self) -> bool:
        """Whether the chambers' piston areas differ (a single-rod, differential cylinder)."""
        return self.areas_known and self.piston_area_a_m2 != self.piston_area_b_m2

    @classmethod
    def from_bore(cls, bore_m: float, rod_m: float = 0.0, *, chamber_volume_m3: float | None = None,
                  rod_a_m: float | None = None, rod_b_m: float | None = None) -> "CylinderSpec":
        """Cylinder from bore and rod diameters: ``A = pi/4 (bore^2 - rod^2)`` per chamber.

        ``rod_m``: a rod through both chambers; ``rod_a_m`` / ``rod_b_m``: the rod of one chamber
        (a single-rod cylinder: the other chamber's area is the full bore unless given)."""
        a, b = _bore_areas(bore_m, rod_m if rod_a_m is None else rod_a_m, rod_m if rod_b_m is None else rod_b_m)
        return cls(piston_area_a_m2=a, piston_area_b_m2=b, chamber_volume_m3=chamber_volume_m3)


def _bore_areas(bore_m: float, rod_a_m: float, rod_b_m: float) -> tuple[float, float]:
    """The piston areas of chambers A and B of a bore with rods ``rod_a_m`` / ``rod_b_m``."""
    _positive("bore_m", bore_m, allow_none=False)
    for key, rod in (("rod_a_m", rod_a_m), ("rod_b_m", rod_b_m)):
        _positive(key, rod, allow_none=False, allow_zero=True)
        if rod >= bore_m:
            name = "rod_m" if rod_a_m == rod_b_m else key
            raise RigFileError(_HERE, f"{name} = {rod!r} must be smaller than bore_m = {bore_m!r}")
    return math.pi / 4.0 * (bore_m**2 - rod_a_m**2), math.pi / 4.0 * (bore_m**2 - rod_b_m**2)


def _frozen(d: Mapping | None) -> MappingProxyType:
    return MappingProxyType(dict(d or {}))


@dataclass(frozen=True, slots=True, kw_only=True)
class RigDescription:
    """A test rig (docs/contract.md section 2).

    Attributes
    ----------
    name : str
        Free text.
    dof : int
        1 (single cylinder) or 2 (left/right cylinders: heave and pitch).
    cylinder_left, cylinder_right : CylinderSpec
        The two cylinders; for ``dof == 1`` the single cylinder is ``cylinder_left`` (see
        :attr:`cylinder`) and ``cylinder_right`` equals it.
    l_h_left_m, l_h_right_m : float or None
        Distances of the cylinders from the centre of gravity [m] (2-DoF).
    l_s_left_m, l_s_right_m : float or None
        Lever arms of the springs [m] (extension; None if not given).
    known : Mapping[str, float]
        Values not to identify, by parameter name (docs/contract.md section 4), SI.
    channels : Mapping[str, str]
        File column -> canonical channel name.
    extra : Mapping
        Other tables of the rig file, kept verbatim.
    """

    name: str = ""
    dof: int = 2
    cylinder_left: CylinderSpec = field(default_factory=CylinderSpec)
    cylinder_right: CylinderSpec = field(default_factory=CylinderSpec)
    l_h_left_m: float | None = None
    l_h_right_m: float | None = None
    l_s_left_m: float | None = None
    l_s_right_m: float | None = None
    known: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    channels: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    extra: Mapping = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise RigFileError(_HERE, f"[rig] name = {self.name!r} must be a string")
        if self.dof not in (1, 2) or isinstance(self.dof, bool):
            raise RigFileError(_HERE, f"[rig] dof = {self.dof!r} must be 1 or 2")
        for side in ("cylinder_left", "cylinder_right"):
            if not isinstance(getattr(self, side), CylinderSpec):
                raise RigFileError(_HERE, f"{side} must be a CylinderSpec")
        for key in _GEOM_KEYS:
            try:
                _positive(key, getattr(self, key))
            except RigFileError as e:
                raise RigFileError(_HERE, f"[geometry] {e.problem}") from None
        known = {}
        for k, v in dict(self.known).items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
                raise RigFileError(_HERE, f"[known] {k} = {_short(v)} must be a finite number")
            known[str(k)] = float(v)
        _check_known(known, self.dof)
        channels: dict[str, str] = {}
        for k, name in dict(self.channels).items():
            if not isinstance(name, str) or not name:
                raise RigFileError(_HERE, f"[channels] {k!r} = {name!r} must be a channel name (string)")
            channels[str(k)] = name
        targets = list(channels.values())
        dup = sorted({v for v in targets if targets.count(v) > 1})
        if dup:
            raise RigFileError(_HERE, f"[channels] several columns map to {', '.join(dup)}")
        object.__setattr__(self, "known", _frozen(known))
        object.__setattr__(self, "channels", _frozen(channels))
        object.__setattr__(self, "extra", _frozen(self.extra))

    @property
    def cylinder(self) -> CylinderSpec:
        """The single cylinder of a 1-DoF rig (``cylinder_left``)."""
        return self.cylinder_left


# -- dict <-> dataclass --------------------------------------------------------------------
def _table(d: Mapping, key: str, path: str) -> dict:
    v = d.get(key, {})
    if not isinstance(v, Mapping):
        raise RigFileError(path, f"[{key}] must be a table, found {type(v).__name__}")
    return dict(v)


def _cylinder(tab: Mapping, where: str, path: str) -> dict:
    """One [cylinder] table as per-chamber values (``piston_area_a_m2``, ..., only those it gives)."""
    try:
        tab = with_current_names(tab)  # an earlier version's rig file: area_m2, volume_m3 (older names)
    except ValueError as e:
        raise RigFileError(path, f"{where} {e}") from None
    for k in tab:
        if k not in _CYL_KEYS:
            raise RigFileError(path, f"{where} unknown key {k!r}", f"expected one of: {', '.join(_CYL_KEYS)}")
    try:
        return {**_chambers(tab, "piston_area", "m2", _areas_from_bore(tab)),
                **_chambers(tab, "chamber_volume", "m3", {})}
    except RigFileError as e:
        raise RigFileError(path, f"{where} {e.problem}") from None


def _chambers(tab: Mapping, stem: str, unit: str, derived: Mapping[str, float]) -> dict:
    """The per-chamber values ``{stem}_a_{unit}`` / ``_b_`` a table gives (the both-chambers key
    expanded), checked against ``derived`` (areas from bore and rod); a contradiction is refused."""
    both, keys = f"{stem}_{unit}", (f"{stem}_a_{unit}", f"{stem}_b_{unit}")
    out: dict[str, Any] = {}
    for k in (both, *keys):
        if k in tab:
            _positive(k, tab[k])
    for k in keys:
        if k in tab and both in tab:
            raise RigFileError(_HERE, f"give either {both} (both chambers alike) or {keys[0]} and {keys[1]}, not both")
        if k in tab or both in tab:
            out[k] = tab[k] if k in tab else tab[both]
    for k, v in derived.items():
        if k in out:
            if not math.isclose(out[k], v, rel_tol=_AREA_AGREE_RTOL):
                given = both if both in tab else k
                raise RigFileError(_HERE, f"{given} = {_short(out[k])} contradicts bore_m and rod: "
                                   f"pi/4 (bore^2 - rod^2) = {v:.6g} m^2; give one of the two")
        else:
            out[k] = v
    return out


def _areas_from_bore(tab: Mapping) -> dict[str, float]:
    """The chambers' piston areas that ``bore_m`` and the rod diameters give (none without a bore)."""
    rods = [k for k in ("rod_m", "rod_a_m", "rod_b_m") if k in tab]
    if "bore_m" not in tab:
        if rods:
            raise RigFileError(_HERE, f"{rods[0]} given without bore_m")
        return {}
    if "rod_m" in tab and len(rods) > 1:
        raise RigFileError(_HERE, "give either rod_m (a rod through both chambers) or rod_a_m / rod_b_m, not both")
    ra = tab.get("rod_a_m", tab.get("rod_m", 0.0))
    rb = tab.get("rod_b_m", tab.get("rod_m", 0.0))
    a, b = _bore_areas(tab["bore_m"], ra, rb)
    return {"piston_area_a_m2": a, "piston_area_b_m2": b}


def rig_from_dict(d: Mapping[str, Any], path: str | os.PathLike = "<dict>") -> RigDescription:
    """Build a :class:`RigDescription` from the parsed TOML tables.

    Parameters
    ----------
    d : Mapping
        Top-level tables as :func:`tomllib.loads` returns them.
    path : str, optional
        The file, for error messages.

    Raises
    ------
    RigFileError
        A key is unknown (in ``[cylinder]``, ``[geometry]``) or a value is invalid; the message
        names the file, the table and the key.
    """
    path = str(path)
    if not isinstance(d, Mapping):
        raise RigFileError(path, "rig description must be a table")
    rig = _table(d, "rig", path)
    cyl = _table(d, "cylinder", path)
    geom = _table(d, "geometry", path)
    shared = {k: v for k, v in cyl.items() if k not in ("left", "right")}
    base = _cylinder(shared, "[cylinder]", path)
    sides = {}
    for side in ("left", "right"):
        sub = cyl.get(side, {})
        if not isinstance(sub, Mapping):
            raise RigFileError(path, f"[cylinder.{side}] must be a table")
        spec = dict(base)
        spec.update(_cylinder(sub, f"[cylinder.{side}]", path))
        try:
            sides[side] = CylinderSpec(**spec)
        except RigFileError as e:
            where = f"[cylinder.{side}]" if sub else "[cylinder]"
            raise RigFileError(path, f"{where} {e.problem}") from None
    for k in geom:
        if k not in _GEOM_KEYS:
            raise RigFileError(path, f"[geometry] unknown key {k!r}", f"expected one of: {', '.join(_GEOM_KEYS)}")
    extra = {k: v for k, v in d.items() if k not in _KNOWN_TABLES}
    rig_extra = {k: v for k, v in rig.items() if k not in ("name", "dof")}
    if rig_extra:
        extra["rig"] = rig_extra
    try:
        return RigDescription(
            name=rig.get("name", ""),
            dof=rig.get("dof", 2),
            cylinder_left=sides["left"],
            cylinder_right=sides["right"],
            known=_table(d, "known", path),
            channels=_table(d, "channels", path),
            extra=extra,
            **{k: geom.get(k) for k in _GEOM_KEYS},
        )
    except RigFileError as e:
        raise RigFileError(path, e.problem) from None


def rig_to_dict(rig: RigDescription) -> dict[str, Any]:
    """The tables of ``rig`` as plain dicts; ``rig_from_dict(rig_to_dict(r)) == r``."""
    extra = {k: dict(v) if isinstance(v, Mapping) else v for k, v in rig.extra.items()}
    out: dict[str, Any] = {"rig": {"name": rig.name, "dof": rig.dof, **extra.pop("rig", {})}}

    def cyl(c: CylinderSpec) -> dict:
        out = {}
        for both, a, b in (("piston_area_m2", "piston_area_a_m2", "piston_area_b_m2"),
                           ("chamber_volume_m3", "chamber_volume_a_m3", "chamber_volume_b_m3")):
            if getattr(c, both) is not None:
                out[both] = getattr(c, both)
            elif getattr(c, a) is not None:
                out[a], out[b] = getattr(c, a), getattr(c, b)
        return out

    left, right = cyl(rig.cylinder_left), cyl(rig.cylinder_right)
    if left == right:
        out["cylinder"] = left
    else:
        out["cylinder"] = {"left": left, "right": right}
    geom = {k: getattr(rig, k) for k in _GEOM_KEYS if getattr(rig, k) is not None}
    if geom:
        out["geometry"] = geom
    if rig.known:
        out["known"] = dict(rig.known)
    if rig.channels:
        out["channels"] = dict(rig.channels)
    out.update(extra)
    return out


# -- TOML ------------------------------------------------------------------------------------
def rig_to_toml(rig: RigDescription) -> str:
    """The rig as TOML text (every TOML value: dates, arrays of tables; floats exact)."""
    from rigid._toml import dumps_toml

    try:
        return dumps_toml(rig_to_dict(rig))
    except TypeError as e:
        raise RigFileError(_HERE, str(e), "give RigDescription.extra only values TOML holds") from None


def rig_from_toml(text: str, path: str | os.PathLike = "<string>") -> RigDescription:
    """Parse TOML text into a :class:`RigDescription` (RigFileError on bad TOML)."""
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise RigFileError(str(path), f"not valid TOML ({e})", "fix the rig file syntax") from None
    except RecursionError:
        raise RigFileError(str(path), "not a rig file (tables or arrays nested too deeply)",
                           "fix the rig file syntax") from None
    except ValueError as e:  # an integer of more digits than Python converts (int_max_str_digits)
        raise RigFileError(str(path), f"not a rig file ({str(e).split(':')[0]})", "fix the rig file") from None
    return rig_from_dict(d, path)


def read_rig(path: str | os.PathLike) -> RigDescription:
    """Read a rig file.

    Parameters
    ----------
    path : str or PathLike
        The ``.rig.toml`` file.

    Returns
    -------
    RigDescription

    Raises
    ------
    RigFileError
        The file is missing, not UTF-8, not TOML, or holds an invalid value.

    Examples
    --------
    >>> rig = read_rig("sweep.rig.toml")  # doctest: +SKIP
    >>> rig.cylinder_left.piston_area_m2  # doctest: +SKIP
    0.016
    """
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise RigFileError(str(path), f"cannot be read ({e.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise RigFileError(str(path), f"is not UTF-8 text (byte {e.start})") from None
    return rig_from_toml(text, path)


def write_rig(rig: RigDescription, path: str | os.PathLike) -> None:
    """Write ``rig`` as TOML to ``path``; ``read_rig(path) == rig`` exactly."""
    from pathlib import Path

    from rigid._atomic import write_text_atomic

    write_text_atomic(Path(path), rig_to_toml(rig))
