"""rigid.estimate: Kalman filtering and RTS smoothing of sweep-log channels into states.

Identification needs velocities, accelerations and pressure rates that no sensor measures.
:func:`estimate_states` gives them, with covariances, from a kinematic-chain model per
channel whose noise levels are learned from the data (:func:`estimate_noise`).
:func:`track_leakage` follows internal leakage and bulk modulus of a cylinder along a log
with logged entrance flows, and :func:`detect_leakage_change` finds a step in the leakage.
"""

from rigid._lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("FlowsMissingError", "WhitenessWarning"), "rigid.estimate.errors"),
    **dict.fromkeys(("LeakageChange", "LeakageTrack", "detect_leakage_change", "track_leakage"),
                    "rigid.estimate.leakage"),
    **dict.fromkeys(("NoiseParameters", "estimate_noise"), "rigid.estimate.noise"),
    **dict.fromkeys(("ChannelEstimate", "DerivedEstimate", "StateEstimate"), "rigid.estimate.result"),
    **dict.fromkeys(("analysis_channels", "default_channels", "estimate_states", "smooth_channel"),
                    "rigid.estimate.states"),
    **dict.fromkeys(("Whiteness", "check_whiteness"), "rigid.estimate.whiteness"),
}

__all__ = [
    "estimate_states",
    "smooth_channel",
    "default_channels",
    "analysis_channels",
    "estimate_noise",
    "check_whiteness",
    "track_leakage",
    "detect_leakage_change",
    "LeakageTrack",
    "LeakageChange",
    "StateEstimate",
    "ChannelEstimate",
    "DerivedEstimate",
    "NoiseParameters",
    "Whiteness",
    "WhitenessWarning",
    "FlowsMissingError",
]
lazy_exports(__name__, _EXPORTS)  # names imported on first use (rigid._lazy)

from typing import TYPE_CHECKING  # noqa: E402 - beside the lazy exports it types

if TYPE_CHECKING:  # what a type checker sees; at run time the names are imported on first use
    from rigid.estimate.errors import FlowsMissingError, WhitenessWarning
    from rigid.estimate.leakage import LeakageChange, LeakageTrack, detect_leakage_change, track_leakage
    from rigid.estimate.noise import NoiseParameters, estimate_noise
    from rigid.estimate.result import ChannelEstimate, DerivedEstimate, StateEstimate
    from rigid.estimate.states import analysis_channels, default_channels, estimate_states, smooth_channel
    from rigid.estimate.whiteness import Whiteness, check_whiteness
