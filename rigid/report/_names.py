"""Parameter names of CONTRACT.md section 4: order, units, words, relevance thresholds."""

from __future__ import annotations

__all__ = ["PARAMETER_ORDER", "unit_of", "label_of", "relevance_of", "RELEVANCE", "ordinal", "mode_names", "mode_label"]

#: contract order (2-DoF names; a 1-DoF report drops the ``_left``/``_right`` suffix)
PARAMETER_ORDER: tuple[str, ...] = (
    "mass_kg", "inertia_kgm2", "stiffness_heave_N_per_m", "stiffness_pitch_Nm_per_rad",
    "damping_heave_Ns_per_m", "friction_coulomb_left_N", "friction_coulomb_right_N",
    "friction_viscous_left_Ns_per_m", "friction_viscous_right_Ns_per_m", "bulk_modulus_Pa",
    "hydraulic_stiffness_left_N_per_m", "hydraulic_stiffness_right_N_per_m",
    "leakage_internal_left_m5_per_Ns", "leakage_internal_right_m5_per_Ns",
    "leakage_external_left_m5_per_Ns", "leakage_external_right_m5_per_Ns",
)

# name suffix -> unit, longest first
_SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_m5_per_Ns", "m^5/(N s)"), ("_Nm_per_rad", "N m/rad"), ("_Nms_per_rad", "N m s/rad"),
    ("_N_per_m", "N/m"), ("_Ns_per_m", "N s/m"), ("_kgm2", "kg m^2"), ("_kg", "kg"), ("_Pa", "Pa"),
    ("_hz", "Hz"), ("_N", "N"), ("_m", "m"), ("_s", "s"),
)

#: relevance thresholds |ratio - 1| for a health change to count (docs/report.md section 5)
RELEVANCE: dict[str, float] = {
    "leakage": 0.25,     # leakage grows over months; +25 % is the first step worth a look
    "friction": 0.20,    # seal wear / guide binding
    "mode": 0.02,        # a natural frequency moves little: 2 % is a real change of k/m
    "mass": 0.05, "inertia": 0.05, "stiffness": 0.05, "hydraulic_stiffness": 0.05,
    "bulk_modulus": 0.10,  # entrained air lowers it; 10 % is beyond temperature effects
    "damping": 0.25,
    "other": 0.10,
}

_ORD = ("1st", "2nd", "3rd", "4th", "5th", "6th")


def ordinal(i: int) -> str:
    """1 -> "1st", 2 -> "2nd", ..."""
    return _ORD[i - 1] if 1 <= i <= len(_ORD) else f"{i}th"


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
    """The SI unit a parameter name carries, "" when the name does not say."""
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return ""


def _category(name: str) -> str:
    if name.startswith(("mechanical_", "integrated_")) and name.endswith("_hz"):
        return "mode"
    for cat in ("leakage", "friction", "hydraulic_stiffness", "bulk_modulus", "stiffness", "damping",
                "inertia", "mass"):
        if name.startswith(cat):
            return cat
    return "other"


def relevance_of(name: str) -> float:
    """Relative change ``|ratio - 1|`` above which a change of ``name`` is relevant."""
    return RELEVANCE[_category(name)]


def label_of(name: str) -> str:
    """Words for a parameter or mode-frequency name: ``leakage_internal_left_m5_per_Ns`` ->
    "internal leakage left", ``mechanical_1_hz`` -> "1st mechanical mode"."""
    parts = name.split("_")
    if _category(name) == "mode" and len(parts) == 3 and parts[1].isdigit():
        return f"{ordinal(int(parts[1]))} {parts[0]} mode"
    if _category(name) == "mode" and len(parts) in (3, 4) and parts[1] in ("heave", "pitch"):
        return f"{parts[0]} {parts[1]} mode" + (f" {parts[2]}" if len(parts) == 4 else "")
    side = next((s for s in ("left", "right") if s in parts), "")
    sfx = f" {side}" if side else ""
    table = {
        "mass": "mass", "inertia": "pitch inertia", "bulk_modulus": "bulk modulus",
        "stiffness_heave": "spring stiffness (heave)", "stiffness_pitch": "spring stiffness (pitch)",
        "damping_heave": "spring damping (heave)", "friction_coulomb": "Coulomb friction",
        "friction_viscous": "viscous friction", "hydraulic_stiffness": "hydraulic stiffness",
        "leakage_internal": "internal leakage", "leakage_external": "external leakage",
    }
    for key, words in sorted(table.items(), key=lambda kv: -len(kv[0])):
        if name.startswith(key):
            return words + sfx
    suffix = _suffix(name)
    return (name[: -len(suffix)] if suffix else name).replace("_", " ")


def _suffix(name: str) -> str:
    for suffix, _ in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return suffix
    return ""
