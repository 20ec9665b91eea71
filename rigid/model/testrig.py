"""The test rig of a model, as the tables of a rig file (docs/contract.md section 2).

A simulated log needs a rig file beside it that describes what the plant's instruments and
drawings would say: piston areas, chamber volumes and lever arms.  :func:`rig_tables` writes
them from the model; :func:`rigid.io.rig_from_dict` reads them into a ``RigDescription``.  The
model knows nothing about files: the result is a plain dict.
"""

from __future__ import annotations

from typing import Any

from rigid.model.params import Cylinder, Oscillator1DoF, Oscillator2DoF

__all__ = ["rig_tables"]


def _cylinder(c: Cylinder) -> dict[str, float]:
    """One ``[cylinder]`` table: the area and volume both chambers share, or per chamber (single-rod)."""
    if not c.single_rod:
        return {"piston_area_m2": c.piston_area_m2, "chamber_volume_m3": c.chamber_volume_m3}
    ab, vb = c.chamber_b
    return {"piston_area_a_m2": c.piston_area_m2, "piston_area_b_m2": ab,
            "chamber_volume_a_m3": c.chamber_volume_m3, "chamber_volume_b_m3": vb}


def rig_tables(osc: Oscillator1DoF | Oscillator2DoF) -> dict[str, Any]:
    """The rig-file tables (``[rig]``, ``[cylinder]``, ``[geometry]``) describing ``osc``'s test rig.

    Examples
    --------
    >>> from rigid.model import get_preset
    >>> rig_tables(get_preset("paper-1dof"))["rig"]
    {'name': 'paper-1dof', 'dof': 1}
    """
    if isinstance(osc, Oscillator1DoF):
        return {"rig": {"name": osc.name, "dof": 1}, "cylinder": _cylinder(osc.cylinder)}
    return {
        "rig": {"name": osc.name, "dof": 2},
        "cylinder": {"left": _cylinder(osc.cylinder_left), "right": _cylinder(osc.cylinder_right)},
        "geometry": {"l_h_left_m": osc.arm_left_m, "l_h_right_m": osc.arm_right_m,
                     **({"l_s_left_m": osc.spring_left.arm_m} if osc.spring_left.arm_m > 0 else {}),
                     **({"l_s_right_m": osc.spring_right.arm_m} if osc.spring_right.arm_m > 0 else {})},
    }
