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
    cut = _cut_lead_in(path)
    if cut:
        out.notes.append(cut)
    lengths = {k: v.size for k, v in out.columns.items()}
    if len(set(lengths.values())) > 1:
        raise SweepFormatError(path, f"channels have different lengths ({lengths})", "export one raster per file")
    return out


#: a TDMS segment's lead-in: tag, table-of-contents mask, version, next-segment and raw-data offsets
_LEAD_IN = struct.Struct("<4sIIQQ")


def _cut_lead_in(path: str) -> str:
    """A note when the file ends inside a segment's lead-in (which npTDMS skips without a word:
    the log would be silently shorter), else "".  The lead-ins are walked by their offsets;
    a segment cut after its lead-in is npTDMS's to report."""
    size = os.path.getsize(path)
    pos = segments = 0
    with open(path, "rb") as f:
        while pos < size:
            f.seek(pos)
            head = f.read(_LEAD_IN.size)
            if len(head) < _LEAD_IN.size:
                return (f"{path}: the file ends {len(head)} bytes into the lead-in of segment {segments + 1} (cut "
                        f"short by another program, or a copy interrupted?); the {segments} complete segment"
                        f"{'s' if segments != 1 else ''} before it are read")
            tag, _, _, following, _ = _LEAD_IN.unpack(head)
            if tag != b"TDSm" or following == 0xFFFFFFFFFFFFFFFF:
                return ""  # not a plain segment chain (or an unfinished last segment): npTDMS judges it
            segments += 1
            pos += _LEAD_IN.size + following
    return ""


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
