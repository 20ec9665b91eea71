"""rigid.identify: modes and parameters from sweep logs (least squares, spectra, output error)."""

from typing import TYPE_CHECKING

from rigid._lazy import lazy_exports

_EXPORTS = {
    "Modes": "rigid.identify.containers",
    **dict.fromkeys(("Identification", "IntegratedPeak", "identify"), "rigid.identify.identify"),
    "IdentifiedMode": "rigid.identify.modal",
    "ParameterEstimate": "rigid.identify.params",
    **dict.fromkeys(("FRF", "FRFPoint", "InstantaneousFrequency", "Peak", "PeakDrift", "SweepAmplitudes", "frf",
                     "instantaneous_frequency", "peak_drift", "spectral_peaks", "sweep_amplitudes"), "rigid.identify.spectra"),
}

__all__ = [
    "identify", "Identification", "IdentifiedMode", "Modes", "ParameterEstimate", "IntegratedPeak",
    "frf", "FRF", "FRFPoint", "instantaneous_frequency", "InstantaneousFrequency", "sweep_amplitudes",
    "SweepAmplitudes", "spectral_peaks", "Peak", "peak_drift", "PeakDrift",
]

from rigid._verbs import callable_stage  # noqa: E402 - after the package's names

callable_stage(__name__, verb="identify_log", func="identify")
lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:  # what a type checker sees; at run time the names are imported on first use
    from rigid.identify.containers import Modes
    from rigid.identify.identify import Identification, IntegratedPeak, identify
    from rigid.identify.modal import IdentifiedMode
    from rigid.identify.params import ParameterEstimate
    from rigid.identify.spectra import FRF, FRFPoint, InstantaneousFrequency, Peak, PeakDrift, SweepAmplitudes, frf, instantaneous_frequency, peak_drift, spectral_peaks, sweep_amplitudes
  # names imported on first use (rigid._lazy)
