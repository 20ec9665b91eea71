"""rigid.diagnose: sweep segmentation into bands, band metrics, flags, operating window."""

from rigid import _exports
from rigid.diagnose.diagnosis import Diagnosis, diagnose  # noqa: F401 - an export
from rigid.diagnose.flags import BandFlag, Thresholds  # noqa: F401 - an export
from rigid.diagnose.metrics import BandMetrics, band_metrics  # noqa: F401 - an export
from rigid.diagnose.segment import Segmentation, segment_sweep  # noqa: F401 - an export

__all__ = _exports.public(globals())
