"""rigid.diagnose: sweep segmentation into bands, band metrics, flags, operating window."""

from rigid.diagnose.diagnosis import Diagnosis, diagnose
from rigid.diagnose.flags import BandFlag, Thresholds
from rigid.diagnose.metrics import BandMetrics, band_metrics
from rigid.diagnose.segment import Segmentation, segment_sweep

__all__ = [
    "diagnose",
    "Diagnosis",
    "Thresholds",
    "BandFlag",
    "segment_sweep",
    "Segmentation",
    "band_metrics",
    "BandMetrics",
]

from rigid._verbs import callable_stage  # noqa: E402 - after the package's names

callable_stage(__name__, verb="diagnose_log", func="diagnose")
