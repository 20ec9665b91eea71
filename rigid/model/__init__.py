"""The physics: parameters, presets, natural modes, entrance-flow predictor, simulation.

The names are imported on first use (``rigid._lazy``): ``rigid.model.PRESETS`` does not
import scipy or numba."""

from typing import TYPE_CHECKING

from rigid._lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("Excitation", "FixedSine", "LinearChirp", "LogChirp", "SteppedSine"), "rigid.model.excitation"),
    **dict.fromkeys(("Mode", "ModeSet", "hydraulic_stiffness_matrix", "integrated_modes", "linearize",
                     "mechanical_modes", "modes", "natural_frequencies_1dof"), "rigid.model.modes"),
    **dict.fromkeys(("Cylinder", "Friction", "Oscillator1DoF", "Oscillator2DoF", "Servo", "SpringPack",
                     "hydraulic_stiffness"), "rigid.model.params"),
    "predict_flows": "rigid.model.predictor",
    **dict.fromkeys(("PRESETS", "get_preset", "list_presets"), "rigid.model.presets"),
    **dict.fromkeys(("LeakageStep", "SensorNoise", "SimResult", "SimulationDiverged", "simulate",
                     "simulate_reference"), "rigid.model.simulate"),
}

__all__ = [
    "Cylinder", "Friction", "SpringPack", "Servo", "Oscillator1DoF", "Oscillator2DoF", "hydraulic_stiffness",
    "Excitation", "FixedSine", "LinearChirp", "LogChirp", "SteppedSine",
    "Mode", "ModeSet", "modes", "mechanical_modes", "integrated_modes", "hydraulic_stiffness_matrix",
    "natural_frequencies_1dof", "linearize",
    "PRESETS", "get_preset", "list_presets", "predict_flows",
    "SensorNoise", "LeakageStep", "SimResult", "SimulationDiverged", "simulate", "simulate_reference",
]

lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:  # what a type checker sees; at run time the names are imported on first use
    from rigid.model.excitation import Excitation, FixedSine, LinearChirp, LogChirp, SteppedSine
    from rigid.model.modes import Mode, ModeSet, hydraulic_stiffness_matrix, integrated_modes, linearize, mechanical_modes, modes, natural_frequencies_1dof
    from rigid.model.params import Cylinder, Friction, Oscillator1DoF, Oscillator2DoF, Servo, SpringPack, hydraulic_stiffness
    from rigid.model.predictor import predict_flows
    from rigid.model.presets import PRESETS, get_preset, list_presets
    from rigid.model.simulate import LeakageStep, SensorNoise, SimResult, SimulationDiverged, simulate, simulate_reference

