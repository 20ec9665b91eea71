"""Sweep logs: reading, writing, units, rig description, validation.

``load_sweep`` reads CSV (``.csv``, ``.csv.gz``), Parquet, MCAP (JSON or binary messages), MDF4
and TDMS logs into a :class:`SweepLog` (canonical channels, SI, validated by ``check_sweep``);
``save_sweep`` writes them.  See ``docs/formats.md``.
"""

from rigid import _exports
from rigid.io.sweeplog import Source, SweepLog  # noqa: F401 - an export
from rigid.io.load import load_sweep, save_sweep  # noqa: F401 - an export
from rigid.io.check import check_sweep  # noqa: F401 - an export
from rigid.io.load import FORMATS, format_of, log_stem, sidecar_rig_path  # noqa: F401 - an export
from rigid.io.rig import (  # noqa: F401 - an export
    CylinderSpec, RigDescription, read_rig, write_rig, rig_from_dict, rig_to_dict, rig_from_toml, rig_to_toml,
)

__all__ = _exports.public(globals())
