"""rigid.identify: modes and parameters from sweep logs (least squares, spectra, output error).

``rigid.identify.identify`` is the function (imported after its module, so it wins); the module
is ``sys.modules["rigid.identify.identify"]``.
"""

from rigid import _exports
from rigid.identify.containers import Modes  # noqa: F401 - an export
from rigid.identify.identify import Identification, IntegratedPeak, identify  # noqa: F401 - an export
from rigid.identify.modal import IdentifiedMode  # noqa: F401 - an export
from rigid.identify.params import ParameterEstimate  # noqa: F401 - an export
from rigid.identify.spectra import (  # noqa: F401 - an export
    FRF, FRFPoint, InstantaneousFrequency, Peak, PeakDrift, SweepAmplitudes, frf, instantaneous_frequency,
    peak_drift, spectral_peaks, sweep_amplitudes,
)

__all__ = _exports.public(globals())
