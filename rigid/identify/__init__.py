"""rigid.identify: modes and parameters from sweep logs (least squares, spectra, output error).

``rigid.identify.identify`` is the function (imported after its module, so it wins); the module
is ``sys.modules["rigid.identify.identify"]``.
"""

from rigid import _exports
from rigid.identify.identify import identify, Identification  # noqa: F401 - an export
from rigid.identify.modal import IdentifiedMode  # noqa: F401 - an export
from rigid.identify.containers import Modes  # noqa: F401 - an export
from rigid.identify.params import ParameterEstimate  # noqa: F401 - an export
from rigid.identify.identify import IntegratedPeak  # noqa: F401 - an export
from rigid.identify.spectra import (  # noqa: F401 - an export
    frf, FRF, FRFPoint, instantaneous_frequency, InstantaneousFrequency, sweep_amplitudes, SweepAmplitudes,
    spectral_peaks, Peak, peak_drift, PeakDrift,
)

__all__ = _exports.public(globals())
