"""rigid.identify: modes and parameters from sweep logs (least squares, spectra, output error)."""

from rigid.identify.containers import Modes
from rigid.identify.identify import Identification, IntegratedPeak, identify
from rigid.identify.modal import IdentifiedMode
from rigid.identify.params import ParameterEstimate
from rigid.identify.spectra import (
    FRF, FRFPoint, InstantaneousFrequency, Peak, PeakDrift, SweepAmplitudes, frf, instantaneous_frequency,
    peak_drift, spectral_peaks, sweep_amplitudes,
)

__all__ = [
    "identify", "Identification", "IdentifiedMode", "Modes", "ParameterEstimate", "IntegratedPeak",
    "frf", "FRF", "FRFPoint", "instantaneous_frequency", "InstantaneousFrequency", "sweep_amplitudes",
    "SweepAmplitudes", "spectral_peaks", "Peak", "peak_drift", "PeakDrift",
]

from rigid._verbs import callable_stage  # noqa: E402 - after the package's names

callable_stage(__name__, verb="identify_log", func="identify")
