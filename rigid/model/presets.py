"""Named models: the paper's case studies and a plausible slab-caster mold oscillator.

``paper-1dof``, ``paper-1dof-spring``, ``paper-2dof`` reproduce Park, Lee & Kim (2019)
sections 4.1-4.2 (Table 2); ``plant`` is the real-operation case of section 4.4.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from rigid.exceptions import ParameterError
from rigid.model.params import Cylinder, Friction, Oscillator1DoF, Oscillator2DoF, Servo, SpringPack

__all__ = ["PRESETS", "PRESET_NOTES", "get_preset", "list_presets", "preset_note"]

#: paper Table 2
PAPER_MASS_KG = 10.0
PAPER_BETA_PA = 1.7237e9
PAPER_R_OUTER_M, PAPER_R_INNER_M = 1.0, 0.2
#: the paper "exaggerates the hydraulic cylinder length to 5e4 m" (section 3.1): V0 = A L
PAPER_LENGTH_M = 5e4


def _paper_cylinder() -> Cylinder:
    area = math.pi * (PAPER_R_OUTER_M**2 - PAPER_R_INNER_M**2)
    return Cylinder(piston_area_m2=area, chamber_volume_m3=area * PAPER_LENGTH_M, bulk_modulus_Pa=PAPER_BETA_PA)


def paper_1dof() -> Oscillator1DoF:
    """Paper section 4.1 without spring: m = 10 kg, r_i/r_o = 0.2/1 m, beta = 1.7237e9 Pa, L = 5e4 m.

    omega_h = sqrt(2 beta A^2 / (V0 m)) / 2 pi = 22.9505 Hz (paper: 22.9504 Hz).  The predictor
    knows everything (no spring, friction or leakage to know); open loop, as in the paper.
    P_A,fix = 1 MPa (the paper gives no value; it only offsets both chambers).
    """
    return Oscillator1DoF(name="paper-1dof", mass_kg=PAPER_MASS_KG, cylinder=_paper_cylinder(),
                          servo=Servo(knows_spring=True, knows_friction=True, knows_leakage=True,
                                      p_a_fix_Pa=1e6))


def paper_1dof_spring() -> Oscillator1DoF:
    """``paper-1dof`` plus a spring for a 10 Hz mechanical mode: k = m (2 pi 10 Hz)^2.

    Integrated mode sqrt((k_h + k)/m) / 2 pi = 25.03 Hz (paper eq. 7: 25 Hz).  A light
    damper (c = 20 N s/m, zeta_mech = 1.6 %) keeps resonant responses finite.  The predictor
    knows the spring; ``servo=replace(osc.servo, knows_spring=False)`` is the paper's
    "spring unknown" case.
    """
    k = PAPER_MASS_KG * (2 * math.pi * 10.0) ** 2
    return Oscillator1DoF(name="paper-1dof-spring", mass_kg=PAPER_MASS_KG, cylinder=_paper_cylinder(),
                          spring=SpringPack(stiffness_N_per_m=k, damping_Ns_per_m=20.0),
                          servo=Servo(knows_spring=True, knows_friction=True, knows_leakage=True,
                                      p_a_fix_Pa=1e6))


def paper_2dof() -> Oscillator2DoF:
    """Paper section 4.2: two ``paper-1dof`` cylinders at l_h1 = 1.1 l_h and l_h2 = 0.9 l_h, no springs.

    l_h = 1 m.  The paper prints no inertia; J = 0.272 m l_h^2 = 2.72 kg m^2 gives integrated
    modes 32.24 Hz (heave) and 62.66 Hz (pitch) against the paper's FFT values 32.27 and
    62.6 Hz.

    Each side's predictor is a 1-DoF predictor that "cannot detect a geometrical
    correlation" (paper section 2.3): it assumes an equal half of the mass
    (``knows_geometry=False``).  This is what reproduces Table 5 (right pressure above left
    below the 2nd integrated mode, left above right beyond it): with lever-rule shares
    (``knows_geometry=True``, the default choice of docs/design.md section 2.3) a heave command is predicted
    exactly, pitch is never excited and the right side stays higher at every frequency.
    """
    cyl = _paper_cylinder()
    return Oscillator2DoF(name="paper-2dof", mass_kg=PAPER_MASS_KG, inertia_kgm2=0.272 * PAPER_MASS_KG * 1.0**2,
                          cylinder_left=cyl, cylinder_right=cyl, arm_left_m=1.1, arm_right_m=0.9,
                          servo=Servo(knows_spring=True, knows_friction=True, knows_leakage=True,
                                      knows_geometry=False, p_a_fix_Pa=1e6))


#: plant spring stiffnesses solved (scipy.optimize.fsolve) for mechanical modes 2.499 / 5.446 Hz
PLANT_K_LEFT_N_PER_M = 1528981.3236878314
PLANT_K_RIGHT_N_PER_M = 1444908.2367848202


def plant() -> Oscillator2DoF:
    """A slab-caster mold oscillator like the paper's section 4.4 plant.

    Values and why:

    - mass 12 000 kg: copper mold, water boxes and the oscillation table of a slab caster
      (10-20 t is usual for 1.6-2.2 m wide slabs).
    - inertia 5 000 kg m^2 about the transverse axis: radius of gyration 0.65 m, the mass
      being concentrated in the mold body between the cylinders.
    - cylinders at l_h1 = 1.25 m (left) and l_h2 = 1.15 m (right) from the centre of gravity
      (the drive side carries the motor/valve stand, so the CG sits off-centre).
    - bore 180 mm, rod 110 mm (double rod): A = 0.01594 m^2, about 160 kN at 10 MPa - the
      cylinders move the unsprung share of the weight and the inertia at 7 Hz, 10 mm.
    - V0 (chamber plus the line to the servo valve) 1.20 L left, 1.15 L right: the left valve
      sits further away on a longer line.
    - effective bulk modulus 1.1 GPa: mineral oil (1.6 GPa) softened by hose compliance and
      a little entrained air.  With these the 1st integrated (heave) mode is 44.9 Hz and the
      2nd (pitch) 83.5 Hz, inside the paper's measured 43-49 Hz peaks.
    - leaf-spring packs at l_s1 = 1.45 m and l_s2 = 1.35 m, stiffness solved for the paper's
      FE modes 2.499 Hz (heave) and 5.446 Hz (pitch): 1.529 and 1.445 MN/m; each carries a
      47 kN preload so the springs hold 80 % of the weight; damping 2 kN s/m each (steel leaf
      springs with their clamps).
    - friction of worn but running seals and guides: Coulomb 1.6 kN left, 1.3 kN right
      (about 1 % of the cylinder force), viscous 3 kN s/m.
    - internal leakage 3e-12 (left) and 2e-12 (right) m^5/(N s): about 0.9 and 0.6 l/min at
      5 MPa across the piston; external 1e-13.
    - left servo valve delivers 2 % short (valve_gain 0.98): the paper's left cylinder
      strokes less than the right at every frequency.
    - servo: each side's predictor knows its share of mass and springs but not friction or
      leakage; a slow position trim (crossover 0.5 Hz, K_q = 2 pi 0.5 A) holds the mean
      position; chambers at 7 MPa mid pressure with a symmetric valve (split 0.5), the
      mean pressure held by the valve with a 1 s time constant.
    """
    area = math.pi / 4 * (0.18**2 - 0.11**2)
    servo = Servo(knows_spring=True, knows_friction=False, knows_leakage=False, p_a_fix_Pa=7e6,
                  pressure_split=0.5, feedback_gain_m2_s=2 * math.pi * 0.5 * area,
                  mean_pressure_time_s=1.0)
    left = Cylinder(piston_area_m2=area, chamber_volume_m3=1.20e-3, bulk_modulus_Pa=1.1e9,
                    leakage_internal_m5_per_Ns=3e-12, leakage_external_m5_per_Ns=1e-13,
                    valve_gain=0.98, max_stroke_m=0.03)
    right = Cylinder(piston_area_m2=area, chamber_volume_m3=1.15e-3, bulk_modulus_Pa=1.1e9,
                     leakage_internal_m5_per_Ns=2e-12, leakage_external_m5_per_Ns=1e-13,
                     valve_gain=1.0, max_stroke_m=0.03)
    return Oscillator2DoF(
        name="plant", mass_kg=12000.0, inertia_kgm2=5000.0,
        cylinder_left=left, cylinder_right=right, arm_left_m=1.25, arm_right_m=1.15,
        friction_left=Friction(coulomb_N=1600.0, viscous_Ns_per_m=3000.0, smoothing_m_s=1e-3),
        friction_right=Friction(coulomb_N=1300.0, viscous_Ns_per_m=3000.0, smoothing_m_s=1e-3),
        spring_left=SpringPack(stiffness_N_per_m=PLANT_K_LEFT_N_PER_M, damping_Ns_per_m=2000.0,
                               arm_m=1.45, preload_N=47000.0),
        spring_right=SpringPack(stiffness_N_per_m=PLANT_K_RIGHT_N_PER_M, damping_Ns_per_m=2000.0,
                                arm_m=1.35, preload_N=47000.0),
        servo=servo,
    )


PRESETS: dict[str, Callable[[], Oscillator1DoF | Oscillator2DoF]] = {
    "paper-1dof": paper_1dof,
    "paper-1dof-spring": paper_1dof_spring,
    "paper-2dof": paper_2dof,
    "plant": plant,
}


_DIDACTIC = ("the paper's didactic {what}: {mass:g} kg on a piston of 1 m radius whose cylinder length is exaggerated to "
             "5e4 m to bring the oil-column modes down to tens of Hz; no rig is built like this, and "
             "`rigid analyze` of its log is not meant to give physical numbers (its thresholds, plausibility "
             "limits and verdict are for mold oscillators); use --preset plant for a log to analyse")

#: what a preset is for, where it is not a physical rig (``rigid simulate`` prints it); ``plant``
#: is the one physical preset: a slab-caster mold oscillator whose logs ``rigid analyze`` is for
PRESET_NOTES: dict[str, str] = {
    "paper-1dof": _DIDACTIC.format(what="1-DoF example (section 4.1)", mass=PAPER_MASS_KG),
    "paper-1dof-spring": _DIDACTIC.format(what="1-DoF example with a spring (section 4.1)", mass=PAPER_MASS_KG),
    "paper-2dof": _DIDACTIC.format(what="2-DoF example (section 4.2)", mass=PAPER_MASS_KG),
}


def preset_note(name: str) -> str | None:
    """What the preset ``name`` is for when it is not a physical rig (:data:`PRESET_NOTES`), else None."""
    return PRESET_NOTES.get(name)


def list_presets() -> list[tuple[str, str]]:
    """(name, first docstring line) of every preset."""
    return [(k, (f.__doc__ or "").strip().splitlines()[0]) for k, f in PRESETS.items()]


def get_preset(name: str) -> Oscillator1DoF | Oscillator2DoF:
    """The model called ``name``; see :data:`PRESETS`."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise ParameterError("preset", name, "one of " + ", ".join(repr(k) for k in PRESETS)) from None
