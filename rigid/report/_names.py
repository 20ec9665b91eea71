"""Parameter names of docs/contract.md section 4: order, units, words, relevance thresholds.

Every registry name (:mod:`rigid.parameters`) is read from the registry, none parsed from its
suffix; handled here are only mode-frequency names (``mechanical_1_hz``) and a caller's own
extension names outside the registry.
"""

from __future__ import annotations

from rigid.parameters import PARAMETERS, report_names, spec_of

__all__ = ["PARAMETER_ORDER", "unit_of", "label_of", "relevance_of", "RELEVANCE", "ordinal", "mode_names",
           "mode_label"]

#: contract order (2-DoF names; a 1-DoF report drops the ``_left``/``_right`` suffix)
PARAMETER_ORDER: tuple[str, ...] = report_names(2, contract_only=True)

#: relative change |ratio - 1| above which a natural frequency's change is relevant: a frequency
#: moves with sqrt(k/m), so 2 % is a 4 % change of stiffness or mass
MODE_RELEVANCE = 0.02
#: relevance of a name the registry does not know
OTHER_RELEVANCE = 0.10

#: relevance thresholds by kind of quantity (docs/report.md section 5), read from the registry
RELEVANCE: dict[str, float] = {
    "leakage": PARAMETERS["leakage_internal_left_m5_per_Ns"].relevance,
    "friction": PARAMETERS["friction_coulomb_left_N"].relevance,
    "mode": MODE_RELEVANCE,
    "mass": PARAMETERS["mass_kg"].relevance, "inertia": PARAMETERS["inertia_kgm2"].relevance,
    "stiffness": PARAMETERS["stiffness_heave_N_per_m"].relevance,
    "hydraulic_stiffness": PARAMETERS["hydraulic_stiffness_left_N_per_m"].relevance,
    "bulk_modulus": PARAMETERS["bulk_modulus_Pa"].relevance,
    "damping": PARAMETERS["damping_heave_Ns_per_m"].relevance,
    "other": OTHER_RELEVANCE,
}

# a caller's own extension parameter (not in the registry) may still carry its unit in its name
# (``zz_custom_N``); name suffix -> unit, longest first.  Registry names never use this.
_SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_m5_per_Ns", "m^5/(N s)"), ("_Nm_per_rad", "N m/rad"), ("_Nms_per_rad", "N m s/rad"),
    ("_N_per_m", "N/m"), ("_N_per_rad", "N/rad"), ("_Ns_per_rad", "N s/rad"), ("_Ns_per_m", "N s/m"), ("_kgm2", "kg m^2"), ("_kg", "kg"), ("_Pa", "Pa"),
    ("_hz", "Hz"), ("_N", "N"), ("_m", "m"), ("_s", "s"),
)

_ORD = ("1st", "2nd", "3rd", "4th", "5th", "6th")


def ordinal(i: int) -> str:
    """1 -> "1st", 2 -> "2nd", ..."""
    return _ORD[i - 1] if 1 <= i <= len(_ORD) else f"{i}th"


def _mode_index(name: str) -> int | None:
    """``mechanical_1_hz`` -> 1; None for anything that is not a mode-frequency name."""
    parts = name.split("_")
    if len(parts) == 3 and parts[0] in ("mechanical", "integrated") and parts[1].isdigit() and parts[2] == "hz":
        return int(parts[1])
    return None


def _suffix(name: str) -> str:
    """The unit suffix a name ends in (``_m5_per_Ns``, ``_hz``...), "" when none."""
    return next((sfx for sfx, _ in _SUFFIX_UNITS if name.endswith(sfx)), "")


def _is_mode(name: str) -> bool:
    """A mode-frequency name: by order (``mechanical_1_hz``) or by degree of freedom
    (``mechanical_heave_hz``, ``integrated_pitch_2_hz``)."""
    parts = name.split("_")
    return len(parts) in (3, 4) and parts[0] in ("mechanical", "integrated") and parts[-1] == "hz"


def mode_names(family: str, modes: list) -> list[str]:
    """Report names of a family's modes by degree of freedom, never by order:
    ``mechanical_heave_hz``, ``mechanical_pitch_hz`` (a second heave mode: ``mechanical_heave_2_hz``)."""
    seen: dict[str, int] = {}
    out = []
    for m in modes:
        dof = str((m or {}).get("dof") or "heave")
        seen[dof] = seen.get(dof, 0) + 1
        out.append(f"{family}_{dof}_hz" if seen[dof] == 1 else f"{family}_{dof}_{seen[dof]}_hz")
    return out


def mode_label(family: str, mode: dict) -> str:
    """Words for one mode: "mechanical heave mode", "integrated pitch mode"."""
    return f"{family} {(mode or {}).get('dof') or 'heave'} mode"


def unit_of(name: str) -> str:
    """The SI unit of a parameter (registry) or mode-frequency name; for a name outside the
    registry the unit its suffix says, "" when it says none."""
    if _is_mode(name):
        return "Hz"
    spec = spec_of(name)
    if spec is not None:
        return spec.unit
    return next((unit for suffix, unit in _SUFFIX_UNITS if name.endswith(suffix)), "")


def relevance_of(name: str) -> float:
    """Relative change ``|ratio - 1|`` above which a change of ``name`` is relevant."""
    if _is_mode(name):
        return MODE_RELEVANCE
    spec = spec_of(name)
    return spec.relevance if spec is not None else OTHER_RELEVANCE


def label_of(name: str) -> str:
    """Words for a parameter or mode-frequency name: ``leakage_internal_left_m5_per_Ns`` ->
    "internal leakage left", ``mechanical_1_hz`` -> "1st mechanical mode"."""
    i = _mode_index(name)
    if i is not None:
        return f"{ordinal(i)} {name.split('_')[0]} mode"
    parts = name.split("_")
    if parts[0] in ("mechanical", "integrated") and parts[-1] == "hz" and len(parts) in (3, 4) \
            and parts[1] in ("heave", "pitch"):
        return f"{parts[0]} {parts[1]} mode" + (f" {parts[2]}" if len(parts) == 4 else "")
    spec = spec_of(name)
    if spec is None:
        suffix = _suffix(name)
        return (name[: -len(suffix)] if suffix else name).replace("_", " ")
    if spec.side and f"_{spec.side}" not in name:  # the 1-DoF form: no side
        return spec.label.replace(f" {spec.side}", "")
    return spec.label
