"""rigid.diagnose: sweep segmentation into bands, band metrics, flags, operating window."""

from rigid import _exports
from rigid.diagnose.diagnosis import diagnose, Diagnosis  # noqa: F401 - an export
from rigid.diagnose.flags import Thresholds, BandFlag  # noqa: F401 - an export
from rigid.diagnose.segment import segment_sweep, Segmentation  # noqa: F401 - an export
from rigid.diagnose.metrics import band_metrics, BandMetrics  # noqa: F401 - an export

__all__ = _exports.public(globals())
