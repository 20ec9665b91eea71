"""The physical parameters rigid identifies: one :class:`ParameterSpec` each, in report order.

Every stage that names a parameter reads this registry: the report's units, words and health
thresholds (:mod:`rigid.report._names`), the identified parameter table
(:func:`rigid.identify.params.parameter_table`), the names accepted under ``[known]``, the
replay's names (:class:`rigid.model.replay.ReplayParams`) and the parameter file's keys.
Adding a parameter is one entry here plus its regression column (docs/design.md section 7).

Names are the report's (docs/contract.md section 4), in their 2-DoF form; a 1-DoF report drops
the ``_left`` side suffix (and has no ``_right`` parameter): :func:`report_name`.

Examples
--------
>>> from rigid.parameters import PARAMETERS, spec_of
>>> PARAMETERS["leakage_internal_left_m5_per_Ns"].label
'internal leakage left'
>>> spec_of("friction_coulomb_N").name      # the 1-DoF form
'friction_coulomb_left_N'
>>> round(PARAMETERS["bulk_modulus_Pa"].to_eng(1.1e9))
1100
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TypeVar

__all__ = ["ParameterSpec", "PARAMETERS", "ALIASES", "OLDER_NAMES", "current_name", "with_current_names", "spec_of",
           "report_name", "report_names", "known_columns",
           "BULK_MODULUS_PLAUSIBLE_PA", "BULK_MODULUS_POSSIBLE_PA", "DRIFT_SPRINGS", "DRIFT_OIL", "DRIFT_OTHER"]


_V = TypeVar("_V")


@dataclass(frozen=True, slots=True, kw_only=True)
class ParameterSpec:
    """One physical parameter.

    Attributes
    ----------
    name : str
        Report name, 2-DoF form (``stiffness_heave_N_per_m``, ``leakage_internal_left_m5_per_Ns``).
    unit : str
        SI unit as the report prints it (``"N/m"``, ``"m^5/(N s)"``).
    label : str
        Words for people (``"internal leakage left"``).
    eng_unit, eng_factor : str, float
        Engineering unit at the edges and the factor from SI: ``value_eng = value_si * eng_factor``
        (leakage in l/min/bar: 6e9).
    relevance : float
        Relative change ``|ratio - 1|`` above which a health change of the parameter matters.
    quantity : str
        The physical quantity without side and unit (``"leakage_internal"``).
    side : str
        ``"left"``, ``"right"`` or ``""`` (a property of the whole rig).
    dof : tuple of int
        The rigs the parameter exists for (1, 2).
    regression_column : Mapping[int, str]
        By degrees of freedom, the column of the equation-of-motion regression that estimates
        it (``{2: "kzz", 1: "k"}``); empty when another fit computes it.  These names are also
        the ones accepted under ``[known]``.
    replay_slot : str or None
        The name :class:`rigid.model.replay.ReplayParams` knows it by (``"k_zz"``), None when the
        replay has no such parameter.
    paramfile_key : Mapping[int, str]
        By degrees of freedom, its key in the parameter file (``"cylinder.left.bulk_modulus_Pa"``),
        where the model has exactly this parameter.
    contract : bool
        Part of the contract's parameter list (the others are extensions).
    reported : bool
        Reported by :func:`rigid.identify.identify` (False: accepted under ``[known]`` only).
    non_negative : bool
        Negative only through an error (a sign, a channel map): below zero beyond its standard
        error it is a finding (:mod:`rigid.diagnose.faults`, :mod:`rigid.report.problems`).
    plausible_range : (float, float) or None
        SI range of a working rig's value; identification does not take a result outside it
        (a pressure peak that would need a bulk modulus outside it is not the integrated mode).
    possible_range : (float, float) or None
        SI range outside which the value is a data problem (units, volumes), not a rig's.
    hydraulic : bool
        Rests on the oil columns (pressures, flows) rather than on the mechanics: left out
        (null) where the sample rate does not resolve the integrated modes.
    grows_with_wear : bool
        Its growth is wear (leakage, friction, damping): the health words say "grew 2.1x".
    drift_action : str
        What to check when it drifted against a baseline (``{side}``: " of the left cylinder").
    channel : str
        The channel (2-DoF, left side) a finding on it points to.
    """

    name: str
    unit: str
    label: str
    eng_unit: str
    eng_factor: float
    relevance: float
    quantity: str
    side: str = ""
    dof: tuple[int, ...] = (1, 2)
    regression_column: Mapping[int, str] = field(default_factory=lambda: MappingProxyType({}))
    replay_slot: str | None = None
    paramfile_key: Mapping[int, str] = field(default_factory=lambda: MappingProxyType({}))
    contract: bool = True
    reported: bool = True
    non_negative: bool = False
    plausible_range: tuple[float, float] | None = None
    possible_range: tuple[float, float] | None = None
    hydraulic: bool = False
    grows_with_wear: bool = False
    drift_action: str = ""
    channel: str = ""

    def to_eng(self, value_si: float) -> float:
        """``value_si`` in :attr:`eng_unit`."""
        return value_si * self.eng_factor

    def from_eng(self, value_eng: float) -> float:
        """A value in :attr:`eng_unit` in SI."""
        return value_eng / self.eng_factor


def _p(name: str, unit: str, label: str, eng: tuple[str, float], relevance: float, quantity: str, *,
       side: str = "", dof: tuple[int, ...] = (1, 2), column: Mapping[int, str] | None = None,
       replay: str | None = None, paramfile: Mapping[int, str] | None = None, contract: bool = True,
       reported: bool = True) -> ParameterSpec:
    family = _FAMILIES[quantity]
    return ParameterSpec(name=name, unit=unit, label=label, eng_unit=eng[0], eng_factor=eng[1], relevance=relevance,
                         quantity=quantity, side=side, dof=dof, regression_column=MappingProxyType(dict(column or {})),
                         replay_slot=replay, paramfile_key=MappingProxyType(dict(paramfile or {})),
                         contract=contract, reported=reported, non_negative=family.non_negative,
                         plausible_range=family.plausible_range, possible_range=family.possible_range,
                         hydraulic=family.hydraulic, grows_with_wear=family.grows_with_wear,
                         drift_action=family.drift_action, channel=family.channel)


@dataclass(frozen=True, slots=True)
class _Family:
    """The properties every parameter of one quantity shares (both sides)."""

    non_negative: bool = False
    hydraulic: bool = False
    grows_with_wear: bool = False
    drift_action: str = ""
    channel: str = ""
    plausible_range: tuple[float, float] | None = None
    possible_range: tuple[float, float] | None = None


#: the effective bulk modulus of a working oil column [Pa]: mineral oils 1.4-1.8 GPa; hoses,
#: entrained air and soft seals bring it down, rarely below a tenth of that
BULK_MODULUS_PLAUSIBLE_PA = (1.0e8, 3.0e9)
#: ... and of any hydraulic oil, aerated to stiff [Pa]: outside it the units or volumes are wrong
BULK_MODULUS_POSSIBLE_PA = (1.0e7, 1.0e10)

#: drift actions (what to check when a parameter or a mode frequency drifted against a baseline)
DRIFT_SPRINGS = "check the spring pack (broken leaf, loose bolt) and the mold table for build-up (added mass)"
DRIFT_OIL = "look for air in the oil (bleed the cylinders), the oil temperature and any changed hose"
DRIFT_OTHER = "compare with the rig's maintenance log"
_DRIFT_FRICTION = "check the guides, seals and lubrication{side}"
_DRIFT_DAMPING = "check the spring-pack damping and the guides"

_MECH = _Family(drift_action=DRIFT_SPRINGS, channel="z_left")
_MECH_POSITIVE = _Family(non_negative=True, drift_action=DRIFT_SPRINGS, channel="z_left")
_DAMPING = _Family(grows_with_wear=True, drift_action=_DRIFT_DAMPING)
_BULK = _Family(non_negative=True, hydraulic=True, drift_action=DRIFT_OIL, channel="p_left_a",
                plausible_range=BULK_MODULUS_PLAUSIBLE_PA, possible_range=BULK_MODULUS_POSSIBLE_PA)
_FAMILIES: Mapping[str, _Family] = MappingProxyType({
    "mass": _MECH_POSITIVE, "inertia": _MECH_POSITIVE,
    "stiffness_heave": _MECH_POSITIVE, "stiffness_pitch": _MECH_POSITIVE,
    "stiffness_coupling": _Family(drift_action=DRIFT_SPRINGS), "stiffness_spring": _Family(drift_action=DRIFT_SPRINGS),
    "damping_heave": _DAMPING, "damping_pitch": _DAMPING, "damping_coupling": _DAMPING,
    "friction_coulomb": _Family(non_negative=True, grows_with_wear=True, drift_action=_DRIFT_FRICTION,
                                channel="p_left_a"),
    "friction_viscous": _Family(grows_with_wear=True, drift_action=_DRIFT_FRICTION),
    "bulk_modulus": _BULK, "bulk_modulus_side": _BULK,
    "hydraulic_stiffness": _Family(non_negative=True, hydraulic=True, drift_action=DRIFT_OIL, channel="p_left_a"),
    "leakage_internal": _Family(non_negative=True, hydraulic=True, grows_with_wear=True, channel="q_left_a",
                                drift_action="check the piston seal{side}; internal leakage softens the oil column "
                                "and lowers the integrated mode"),
    "leakage_external": _Family(non_negative=True, hydraulic=True, grows_with_wear=True, channel="q_left_a",
                                drift_action="look for oil escaping at the rod seal and the lines{side}"),
})


# relevance thresholds (docs/report.md section 5): leakage grows over months, +25 % is the first
# step worth a look; friction: seal wear, guide binding; mass and stiffness 5 %; bulk modulus 10 %
# (entrained air, beyond temperature effects); damping 25 %
_LEAK, _FRIC, _STIFF, _BETA, _DAMP = 0.25, 0.20, 0.05, 0.10, 0.25
_L_MIN_BAR = ("l/min/bar", 6.0e4 * 1.0e5)  # m^3/s per Pa -> l/min per bar

_SPECS: tuple[ParameterSpec, ...] = (
    _p("mass_kg", "kg", "mass", ("t", 1e-3), _STIFF, "mass", column={2: "m", 1: "m"}, replay="mass_kg",
       paramfile={2: "model.mass_kg", 1: "model.mass_kg"}),
    _p("inertia_kgm2", "kg m^2", "pitch inertia", ("t m^2", 1e-3), _STIFF, "inertia", dof=(2,), column={2: "J"},
       replay="inertia_kgm2", paramfile={2: "model.inertia_kgm2"}),
    _p("stiffness_heave_N_per_m", "N/m", "spring stiffness (heave)", ("kN/mm", 1e-6), _STIFF, "stiffness_heave",
       column={2: "kzz", 1: "k"}, replay="k_zz", paramfile={1: "spring.stiffness_N_per_m"}),
    _p("stiffness_pitch_Nm_per_rad", "N m/rad", "spring stiffness (pitch)", ("kN m/mrad", 1e-6), _STIFF,
       "stiffness_pitch", dof=(2,), column={2: "ktt"}, replay="k_tt"),
    _p("damping_heave_Ns_per_m", "N s/m", "spring damping (heave)", ("kN s/m", 1e-3), _DAMP, "damping_heave",
       column={2: "czz", 1: "c"}, replay="c_zz", paramfile={1: "spring.damping_Ns_per_m"}),
    _p("friction_coulomb_left_N", "N", "Coulomb friction left", ("kN", 1e-3), _FRIC, "friction_coulomb", side="left",
       column={2: "FcL", 1: "Fc"}, replay="coulomb_left_N",
       paramfile={2: "friction.left.coulomb_N", 1: "friction.coulomb_N"}),
    _p("friction_coulomb_right_N", "N", "Coulomb friction right", ("kN", 1e-3), _FRIC, "friction_coulomb",
       side="right", dof=(2,), column={2: "FcR"}, replay="coulomb_right_N",
       paramfile={2: "friction.right.coulomb_N"}),
    _p("friction_viscous_left_Ns_per_m", "N s/m", "viscous friction left", ("kN s/m", 1e-3), _FRIC,
       "friction_viscous", side="left", paramfile={2: "friction.left.viscous_Ns_per_m", 1: "friction.viscous_Ns_per_m"}),
    _p("friction_viscous_right_Ns_per_m", "N s/m", "viscous friction right", ("kN s/m", 1e-3), _FRIC,
       "friction_viscous", side="right", dof=(2,), paramfile={2: "friction.right.viscous_Ns_per_m"}),
    _p("bulk_modulus_Pa", "Pa", "bulk modulus", ("MPa", 1e-6), _BETA, "bulk_modulus", replay="bulk_modulus_Pa",
       paramfile={2: "cylinder.bulk_modulus_Pa", 1: "cylinder.bulk_modulus_Pa"}),
    _p("hydraulic_stiffness_left_N_per_m", "N/m", "hydraulic stiffness left", ("kN/mm", 1e-6), _STIFF,
       "hydraulic_stiffness", side="left"),
    _p("hydraulic_stiffness_right_N_per_m", "N/m", "hydraulic stiffness right", ("kN/mm", 1e-6), _STIFF,
       "hydraulic_stiffness", side="right", dof=(2,)),
    _p("leakage_internal_left_m5_per_Ns", "m^5/(N s)", "internal leakage left", _L_MIN_BAR, _LEAK, "leakage_internal",
       side="left", replay="leakage_internal_left_m5_per_Ns",
       paramfile={2: "cylinder.left.leakage_internal_m5_per_Ns", 1: "cylinder.leakage_internal_m5_per_Ns"}),
    _p("leakage_internal_right_m5_per_Ns", "m^5/(N s)", "internal leakage right", _L_MIN_BAR, _LEAK,
       "leakage_internal", side="right", dof=(2,), replay="leakage_internal_right_m5_per_Ns",
       paramfile={2: "cylinder.right.leakage_internal_m5_per_Ns"}),
    _p("leakage_external_left_m5_per_Ns", "m^5/(N s)", "external leakage left", _L_MIN_BAR, _LEAK, "leakage_external",
       side="left", replay="leakage_external_left_m5_per_Ns",
       paramfile={2: "cylinder.left.leakage_external_m5_per_Ns", 1: "cylinder.leakage_external_m5_per_Ns"}),
    _p("leakage_external_right_m5_per_Ns", "m^5/(N s)", "external leakage right", _L_MIN_BAR, _LEAK,
       "leakage_external", side="right", dof=(2,), replay="leakage_external_right_m5_per_Ns",
       paramfile={2: "cylinder.right.leakage_external_m5_per_Ns"}),
    # extensions (after the contract's parameters in the report)
    _p("stiffness_coupling_N_per_rad", "N/rad", "stiffness coupling", ("kN/mrad", 1e-6), _STIFF, "stiffness_coupling",
       dof=(2,), column={2: "kzt"}, replay="k_zt", contract=False),
    _p("damping_pitch_Nms_per_rad", "N m s/rad", "damping pitch", ("kN m s/rad", 1e-3), _DAMP, "damping_pitch",
       dof=(2,), column={2: "ctt"}, replay="c_tt", contract=False),
    _p("damping_coupling_Ns_per_rad", "N s/rad", "damping coupling", ("kN s/rad", 1e-3), _DAMP, "damping_coupling",
       dof=(2,), column={2: "czt"}, replay="c_zt", contract=False, reported=False),
    _p("bulk_modulus_left_Pa", "Pa", "bulk modulus left", ("MPa", 1e-6), _BETA, "bulk_modulus_side", side="left",
       dof=(2,), paramfile={2: "cylinder.left.bulk_modulus_Pa"}, contract=False),
    _p("bulk_modulus_right_Pa", "Pa", "bulk modulus right", ("MPa", 1e-6), _BETA, "bulk_modulus_side", side="right",
       dof=(2,), paramfile={2: "cylinder.right.bulk_modulus_Pa"}, contract=False),
    # per-side spring packs: not from the parameter table but from the stiffness matrix and the
    # spring arms of the rig file (rigid.identify.params.with_spring_sides)
    _p("stiffness_spring_left_N_per_m", "N/m", "spring pack stiffness left", ("kN/mm", 1e-6), _STIFF,
       "stiffness_spring", side="left", dof=(2,), paramfile={2: "spring.left.stiffness_N_per_m"}, contract=False,
       reported=False),
    _p("stiffness_spring_right_N_per_m", "N/m", "spring pack stiffness right", ("kN/mm", 1e-6), _STIFF,
       "stiffness_spring", side="right", dof=(2,), paramfile={2: "spring.right.stiffness_N_per_m"}, contract=False,
       reported=False),
)

#: report name (2-DoF form) -> spec, in report order
PARAMETERS: Mapping[str, ParameterSpec] = MappingProxyType({s.name: s for s in _SPECS})

#: older names still accepted (under ``[known]``) -> the current name (2-DoF form)
ALIASES: Mapping[str, str] = MappingProxyType({
    "stiffness_N_per_m": "stiffness_heave_N_per_m",
    "damping_Ns_per_m": "damping_heave_Ns_per_m",
})


#: older names of the cylinder geometry -> the current name.  The piston area is
#: ``piston_area_m2`` (``piston_area_left_m2`` / ``piston_area_right_m2`` per side) and the
#: chamber volume ``chamber_volume_m3`` (``chamber_volume_left_m3`` / ``..._right_m3``) in the
#: rig file, the parameter file (keys, ``[stderr]`` and ``[provenance]`` paths), ``whatif --set``,
#: the report and the code; a file or a call written with an older name is read as the current name.
OLDER_NAMES: Mapping[str, str] = MappingProxyType({
    "area_m2": "piston_area_m2",
    "area_left_m2": "piston_area_left_m2",
    "area_right_m2": "piston_area_right_m2",
    "volume_m3": "chamber_volume_m3",
    "volume_left_m3": "chamber_volume_left_m3",
    "volume_right_m3": "chamber_volume_right_m3",
})


def current_name(name: str) -> str:
    """``name`` with an older last part replaced by its current name (:data:`OLDER_NAMES`):
    ``cylinder.left.area_m2`` -> ``cylinder.left.piston_area_m2``; any other name unchanged."""
    head, dot, last = name.rpartition(".")
    return head + dot + OLDER_NAMES.get(last, last)


def with_current_names(table: Mapping[str, _V]) -> dict[str, _V]:
    """A copy of ``table`` whose keys that are older names (:data:`OLDER_NAMES`, also as the last
    part of a dotted path) carry the current name.

    Raises
    ------
    ValueError
        A key is given under both its older and its current name.
    """
    out: dict[str, _V] = {}
    for k, v in table.items():
        new = current_name(k)
        if new in out or (new != k and new in table):
            raise ValueError(f"{new} given twice ({k} is its older name): keep {new} only")
        out[new] = v
    return out


def report_name(spec: ParameterSpec, dof: int) -> str:
    """The name ``spec`` has in a report of a ``dof`` rig (1-DoF drops the ``_left`` suffix)."""
    return spec.name.replace(f"_{spec.side}_", "_", 1) if dof == 1 and spec.side else spec.name


def report_names(dof: int, *, contract_only: bool = False) -> tuple[str, ...]:
    """Report names of the parameters of a ``dof`` rig, in report order."""
    return tuple(report_name(s, dof) for s in _SPECS
                 if dof in s.dof and s.reported and (s.contract or not contract_only))


_BY_1DOF_NAME = {report_name(s, 1): s for s in _SPECS if 1 in s.dof}


def spec_of(name: str) -> ParameterSpec | None:
    """The spec of a parameter name: 2-DoF or 1-DoF report form, or an alias; None if unknown."""
    name = ALIASES.get(name, name)
    return PARAMETERS.get(name) or _BY_1DOF_NAME.get(name)


def known_columns(dof: int) -> dict[str, str]:
    """``[known]`` name -> regression column for a ``dof`` rig (report names and aliases)."""
    out = {report_name(s, dof): s.regression_column[dof] for s in _SPECS if dof in s.regression_column}
    for old, new in ALIASES.items():
        s = PARAMETERS[new]
        if dof == 1 and dof in s.regression_column:
            out[old] = s.regression_column[dof]
    return out
