"""The physics: parameters, presets, natural modes, entrance-flow predictor, simulation.

The names are imported on first use (``rigid._exports``): ``rigid.model.PRESETS`` does not
import scipy or numba."""

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the exports, imported on first use
    from rigid.model.params import (  # noqa: F401 - an export
        Cylinder, Friction, SpringPack, Servo, Oscillator1DoF, Oscillator2DoF, hydraulic_stiffness,
    )
    from rigid.model.excitation import Excitation, FixedSine, LinearChirp, LogChirp, SteppedSine  # noqa: F401 - an export
    from rigid.model.modes import (  # noqa: F401 - an export
        Mode, ModeSet, modes, mechanical_modes, integrated_modes, hydraulic_stiffness_matrix,
        natural_frequencies_1dof, linearize,
    )
    from rigid.model.linear import LinearModel, linear_model  # noqa: F401 - an export
    from rigid.model.presets import PRESETS, get_preset, list_presets  # noqa: F401 - an export
    from rigid.model.predictor import predict_flows  # noqa: F401 - an export
    from rigid.model.simulate import (  # noqa: F401 - an export
        SensorNoise, LeakageStep, SimResult, SimulationDiverged, simulate, simulate_reference,
    )

from rigid import _exports

__all__, __getattr__, __dir__ = _exports.lazy_package(__name__)
