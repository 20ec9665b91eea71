"""Sweep logs: reading, writing, units, rig description, validation.

``load_sweep`` reads CSV (``.csv``, ``.csv.gz``), Parquet, MCAP (JSON or binary messages), MDF4
and TDMS logs into a :class:`SweepLog` (canonical channels, SI, validated by ``check_sweep``);
``save_sweep`` writes them.  See ``docs/formats.md``.  The names are imported on first use
(``rigid._lazy``).
"""

from rigid._lazy import lazy_exports

_EXPORTS = {
    "check_sweep": "rigid.io.check",
    **dict.fromkeys(("FORMATS", "format_of", "load_sweep", "log_stem", "save_sweep", "sidecar_rig_path"),
                    "rigid.io.load"),
    **dict.fromkeys(("CylinderSpec", "RigDescription", "read_rig", "rig_from_dict", "rig_from_toml", "rig_to_dict",
                     "rig_to_toml", "write_rig"), "rigid.io.rig"),
    **dict.fromkeys(("Source", "SweepLog"), "rigid.io.sweeplog"),
}

__all__ = [
    "Source",
    "SweepLog",
    "load_sweep",
    "save_sweep",
    "check_sweep",
    "FORMATS",
    "format_of",
    "log_stem",
    "sidecar_rig_path",
    "CylinderSpec",
    "RigDescription",
    "read_rig",
    "write_rig",
    "rig_from_dict",
    "rig_to_dict",
    "rig_from_toml",
    "rig_to_toml",
]

lazy_exports(__name__, _EXPORTS)

from typing import TYPE_CHECKING  # noqa: E402 - beside the lazy exports it types

if TYPE_CHECKING:  # what a type checker sees; at run time the names are imported on first use
    from rigid.io.check import check_sweep
    from rigid.io.load import FORMATS, format_of, load_sweep, log_stem, save_sweep, sidecar_rig_path
    from rigid.io.rig import CylinderSpec, RigDescription, read_rig, rig_from_dict, rig_from_toml, rig_to_dict, rig_to_toml, write_rig
    from rigid.io.sweeplog import Source, SweepLog
