"""TDMS logs via npTDMS (optional extra ``rigid[tdms]``).

Layout written: one group ``sweep``; one channel per log channel (``t`` included) with its unit
in the ``unit_string`` property; the rig description (TOML text) in the root property ``rig``.
Reading takes the first group (or ``sweep``); without a ``t`` channel the waveform time track
(``wf_increment``) is used.  Only the selected channels are read.
"""

from __future__ import annotations

import os
import struct
from types import ModuleType

import numpy as np

from rigid.exceptions import OptionalDependencyError, SweepFormatError
from rigid.io._table import RawTable, Selector
from rigid.units import split_unit

__all__ = ["read_tdms", "write_tdms"]

GROUP = "sweep"
_ERRORS = (OSError, ValueError, KeyError, IndexError, struct.error, EOFError)


def _nptdms() -> ModuleType:
    try:
        import nptdms
    except ImportError:
        raise OptionalDependencyError("reading and writing TDMS logs", "tdms", "npTDMS") from None
    return nptdms


def read_tdms(path: str, select: Selector | None = None) -> RawTable:
    """Read a TDMS log; see the module docstring."""
    nptdms = _nptdms()
    if os.path.getsize(path) == 0:
        raise SweepFormatError(path, "file is empty")
    out = RawTable()
    try:
        with nptdms.TdmsFile.open(path) as f:
            groups = f.groups()
            if not groups:
                raise SweepFormatError(path, "no channel group found")
            group = next((g for g in groups if g.name == GROUP), groups[0])
            rig = f.properties.get("rig")
            out.rig_text = str(rig) if rig is not None else None
            for ch in group.channels():
                name, unit = split_unit(ch.name)
                if select is not None and not select(name) and name != "t":
                    continue
                out.columns[name] = np.asarray(ch[:], dtype=np.float64)
                out.units[name] = unit or (str(ch.properties.get("unit_string") or "") or None)
                out.headers[name] = ch.name
            if "t" not in out.columns and out.columns:
                first = group.channels()[0]
                if "wf_increment" not in first.properties:
                    raise SweepFormatError(path, "no t channel and no waveform timing (wf_increment)",
                                           "add a t channel")
                out.columns = {"t": np.asarray(first.time_track(), dtype=np.float64), **out.columns}
                out.units["t"], out.headers["t"] = "s", "t"
    except SweepFormatError:
        raise
    except _ERRORS as e:
        raise SweepFormatError(path, f"corrupt or truncated TDMS file ({type(e).__name__}: {e})",
                               "re-export the log") from None
    lengths = {k: v.size for k, v in out.columns.items()}
    if len(set(lengths.values())) > 1:
        raise SweepFormatError(path, f"channels have different lengths ({lengths})", "export one raster per file")
    return out


def write_tdms(path: str, columns: dict[str, np.ndarray], units: dict[str, str | None], rig_text: str | None) -> None:
    """Write columns (file units) to one TDMS group."""
    nptdms = _nptdms()
    root = nptdms.RootObject(properties={"rig": rig_text} if rig_text is not None else {})
    group = nptdms.GroupObject(GROUP)
    chans = [nptdms.ChannelObject(GROUP, k, np.asarray(v, dtype=np.float64),
                                  properties={"unit_string": units.get(k) or ""})
             for k, v in columns.items()]
    with nptdms.TdmsWriter(path) as w:
        w.write_segment([root, group, *chans])
