"""The parameter file (TOML): a model's parameters, as ``rigid simulate`` writes and
``rigid modes --params`` / ``rigid simulate --params`` read.

Layout (SI units, names as the dataclass fields of :mod:`rigid.model.params`)::

    [model]                  # name, dof, mass_kg, (2-DoF) inertia_kgm2, arm_left_m, arm_right_m, gravity_m_s2
    [cylinder]               # 1-DoF; 2-DoF uses [cylinder.left] and [cylinder.right]
    piston_area_m2 = 0.0159
    chamber_volume_m3 = 1.2e-3
    bulk_modulus_Pa = 1.1e9
    [friction] / [friction.left] / [friction.right]
    [spring] / [spring.left] / [spring.right]
    [servo]

Other top-level tables (``[modes]``, ``[simulation]`` in a truth file) are ignored on reading.
A file of an earlier version may use an older name (``area_m2`` for ``piston_area_m2``,
:data:`rigid.parameters.OLDER_NAMES`): it is read as the current name, keys and provenance paths alike.
A calibrated file (``rigid calibrate``) adds ``[stderr]`` (standard errors by path) and
``[provenance]`` with ``[provenance.source]`` (path -> ``identified`` | ``known`` | ``stand-in``)
and ``[provenance.reason]`` (path -> how the value was obtained, or why it is a stand-in);
:func:`read_provenance` reads those two.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

from rigid._toml import dumps_toml
from rigid.exceptions import ParameterError, RigFileError
from rigid.model.params import Cylinder, Friction, Oscillator1DoF, Oscillator2DoF, Servo, SpringPack
from rigid.parameters import current_name, with_current_names

__all__ = ["params_to_dict", "params_from_dict", "params_text", "read_params", "write_params", "read_provenance"]

Oscillator = Oscillator1DoF | Oscillator2DoF
_MODEL_KEYS_1 = ("name", "mass_kg", "gravity_m_s2")
_MODEL_KEYS_2 = ("name", "mass_kg", "inertia_kgm2", "arm_left_m", "arm_right_m", "gravity_m_s2")


def _fields(obj: object) -> dict[str, Any]:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init}  # type: ignore[arg-type]


def params_to_dict(osc: Oscillator) -> dict[str, Any]:
    """Nested dict of a model's parameters (the parameter file's tables)."""
    if isinstance(osc, Oscillator1DoF):
        model = {k: getattr(osc, k) for k in _MODEL_KEYS_1}
        model["dof"] = 1
        return {"model": model, "cylinder": _fields(osc.cylinder), "friction": _fields(osc.friction),
                "spring": _fields(osc.spring), "servo": _fields(osc.servo)}
    model = {k: getattr(osc, k) for k in _MODEL_KEYS_2}
    model["dof"] = 2
    return {
        "model": model,
        "cylinder": {"left": _fields(osc.cylinder_left), "right": _fields(osc.cylinder_right)},
        "friction": {"left": _fields(osc.friction_left), "right": _fields(osc.friction_right)},
        "spring": {"left": _fields(osc.spring_left), "right": _fields(osc.spring_right)},
        "servo": _fields(osc.servo),
    }


def _current(table: dict[str, Any], where: str, path: str) -> dict[str, Any]:
    """``table`` with older names (rigid.parameters.OLDER_NAMES) read as the current ones."""
    try:
        return with_current_names(table)
    except ValueError as e:
        raise RigFileError(path, f"[{where}] {e}") from None


def _build(cls: type, table: Any, where: str, path: str) -> Any:
    if table is None:
        return cls() if cls is not Cylinder else None
    if not isinstance(table, dict):
        raise RigFileError(path, f"[{where}] must be a table")
    table = _current(table, where, path)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(table) - names)
    if unknown:
        raise RigFileError(path, f"unknown key(s) in [{where}]: {', '.join(unknown)}",
                           f"allowed: {', '.join(sorted(names))}")
    try:
        return cls(**table)
    except ParameterError as e:
        raise RigFileError(path, f"[{where}] {e}") from None
    except TypeError as e:
        raise RigFileError(path, f"[{where}] {e}") from None


def params_from_dict(d: dict[str, Any], *, path: str = "<dict>") -> Oscillator:
    """Build a model from the parameter file's tables; errors name the file and table."""
    model = d.get("model")
    if not isinstance(model, dict):
        raise RigFileError(path, "no [model] table", "a parameter file starts with [model] (name, dof, mass_kg, ...)")
    model = dict(model)
    dof = model.pop("dof", 2 if "inertia_kgm2" in model else 1)
    if dof not in (1, 2):
        raise RigFileError(path, f"[model] dof = {dof!r}", "dof must be 1 or 2")
    keys = _MODEL_KEYS_1 if dof == 1 else _MODEL_KEYS_2
    unknown = sorted(set(model) - set(keys))
    if unknown:
        raise RigFileError(path, f"unknown key(s) in [model]: {', '.join(unknown)}", f"allowed: {', '.join(keys)}")
    servo = _build(Servo, d.get("servo"), "servo", path)
    try:
        if dof == 1:
            cyl = _build(Cylinder, d.get("cylinder"), "cylinder", path)
            if cyl is None:
                raise RigFileError(path, "no [cylinder] table")
            return Oscillator1DoF(cylinder=cyl, friction=_build(Friction, d.get("friction"), "friction", path),
                                  spring=_build(SpringPack, d.get("spring"), "spring", path), servo=servo, **model)
        parts: dict[str, Any] = {}
        for table, cls in (("cylinder", Cylinder), ("friction", Friction), ("spring", SpringPack)):
            t = d.get(table, {})
            if not isinstance(t, dict):
                raise RigFileError(path, f"[{table}] must be a table")
            shared = _current({k: v for k, v in t.items() if not isinstance(v, dict)}, table, path)
            for side in ("left", "right"):
                sub = t.get(side, {})
                merged = {**shared, **(_current(sub, f"{table}.{side}", path) if isinstance(sub, dict) else sub)}
                parts[f"{table}_{side}"] = _build(cls, merged or None, f"{table}.{side}", path)
        if parts["cylinder_left"] is None or parts["cylinder_right"] is None:
            raise RigFileError(path, "no [cylinder] (or [cylinder.left] / [cylinder.right]) table")
        return Oscillator2DoF(servo=servo, **parts, **model)
    except ParameterError as e:
        raise RigFileError(path, str(e)) from None
    except TypeError as e:
        raise RigFileError(path, f"[model] {e}") from None


def read_params(path: str | Path) -> Oscillator:
    """Read a parameter file (or a truth file written by ``rigid simulate``)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise RigFileError(str(p), f"cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise RigFileError(str(p), "not a text (UTF-8) file") from None
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise RigFileError(str(p), f"bad TOML: {e}") from None
    except RecursionError:
        raise RigFileError(str(p), "not a parameter file (tables or arrays nested too deeply)") from None
    except ValueError as e:  # an integer of more digits than Python converts
        raise RigFileError(str(p), f"not a parameter file ({str(e).split(':')[0]})") from None
    return params_from_dict(d, path=str(p))


def read_provenance(path: str | Path) -> tuple[dict[str, str], dict[str, str]]:
    """``(source, reason)`` of a calibrated parameter file: parameter-file path ->
    ``identified`` / ``known`` / ``stand-in`` and -> how it was obtained (``[provenance.source]``
    and ``[provenance.reason]``); two empty dicts for a file without them (a truth file)."""
    p = Path(path)
    try:
        d = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return {}, {}
    prov = d.get("provenance")
    if not isinstance(prov, dict):
        prov = {}
    src, why = prov.get("source", {}), prov.get("reason", {})
    if not isinstance(src, dict) or not isinstance(why, dict):
        raise RigFileError(str(p), "[provenance.source] and [provenance.reason] must be tables")
    return ({current_name(str(k)): str(v) for k, v in src.items()},
            {current_name(str(k)): str(v) for k, v in why.items()})


def params_text(osc: Oscillator, *, extra: dict[str, Any] | None = None, header: str = "") -> str:
    """Parameter-file text of a model (``extra`` tables appended, e.g. modes)."""
    doc = params_to_dict(osc)
    if extra:
        doc.update(extra)
    return dumps_toml(doc, header=header or f"rigid parameter file: model {osc.name} (SI units)")


def write_params(osc: Oscillator, path: str | Path, *, extra: dict[str, Any] | None = None,
                 header: str = "") -> None:
    """Write a parameter file atomically (temp file + rename)."""
    from rigid._atomic import write_text_atomic

    write_text_atomic(Path(path), params_text(osc, extra=extra, header=header))
