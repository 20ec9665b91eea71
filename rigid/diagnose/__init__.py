"""rigid.diagnose: sweep segmentation into bands, band metrics, flags, operating window."""

from rigid._lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("Diagnosis", "diagnose"), "rigid.diagnose.diagnosis"),
    **dict.fromkeys(("BandFlag", "Thresholds"), "rigid.diagnose.flags"),
    **dict.fromkeys(("BandMetrics", "band_metrics"), "rigid.diagnose.metrics"),
    **dict.fromkeys(("Segmentation", "segment_sweep"), "rigid.diagnose.segment"),
}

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
lazy_exports(__name__, _EXPORTS)  # names imported on first use (rigid._lazy)

from typing import TYPE_CHECKING  # noqa: E402 - beside the lazy exports it types

if TYPE_CHECKING:  # what a type checker sees; at run time the names are imported on first use
    from rigid.diagnose.diagnosis import Diagnosis, diagnose
    from rigid.diagnose.flags import BandFlag, Thresholds
    from rigid.diagnose.metrics import BandMetrics, band_metrics
    from rigid.diagnose.segment import Segmentation, segment_sweep
