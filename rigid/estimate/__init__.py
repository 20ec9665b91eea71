"""rigid.estimate: Kalman filtering and RTS smoothing of sweep-log channels into states.

Identification needs velocities, accelerations and pressure rates that no sensor measures.
:func:`estimate_states` gives them, with covariances, from a kinematic-chain model per
channel whose noise levels are learned from the data (:func:`estimate_noise`).
:func:`track_leakage` follows internal leakage and bulk modulus of a cylinder along a log
with logged entrance flows, and :func:`detect_leakage_change` finds a step in the leakage.
"""

from rigid import _exports
from rigid.estimate.states import estimate_states, smooth_channel, default_channels, analysis_channels  # noqa: F401 - an export
from rigid.estimate.noise import estimate_noise  # noqa: F401 - an export
from rigid.estimate.whiteness import check_whiteness  # noqa: F401 - an export
from rigid.estimate.leakage import track_leakage, detect_leakage_change, LeakageTrack, LeakageChange  # noqa: F401 - an export
from rigid.estimate.result import StateEstimate, ChannelEstimate, DerivedEstimate  # noqa: F401 - an export
from rigid.estimate.noise import NoiseParameters  # noqa: F401 - an export
from rigid.estimate.whiteness import Whiteness  # noqa: F401 - an export
from rigid.estimate.errors import WhitenessWarning, FlowsMissingError  # noqa: F401 - an export

__all__ = _exports.public(globals())
