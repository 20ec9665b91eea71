"""The :class:`SweepLog`: one loaded sweep log, canonical channels in SI.

This is the object every later stage (estimate, identify, diagnose, report) receives.  It
knows nothing about physics; it holds the data, the rig description and where it came from.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pandas as pd

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.rig import RigDescription

__all__ = [
    "Source",
    "SweepLog",
    "CHANNELS_2DOF",
    "CHANNELS_1DOF",
    "REQUIRED_2DOF",
    "REQUIRED_1DOF",
    "CHANNEL_QUANTITY",
    "PRESSURES_2DOF",
    "PRESSURES_1DOF",
    "pressure_channels",
]

#: canonical channel names and the physical quantity each carries (docs/contract.md section 1)
CHANNEL_QUANTITY: dict[str, str] = {
    "t": "time",
    "z_ref": "length",
    "z_ref_left": "length",
    "z_ref_right": "length",
    "z_left": "length",
    "z_right": "length",
    "p_left_a": "pressure",
    "p_left_b": "pressure",
    "p_right_a": "pressure",
    "p_right_b": "pressure",
    "q_left_a": "flow",
    "q_left_b": "flow",
    "q_right_a": "flow",
    "q_right_b": "flow",
    "z": "length",
    "p_a": "pressure",
    "p_b": "pressure",
    "q_a": "flow",
    "q_b": "flow",
    "force": "force",
}

CHANNELS_2DOF = (
    "t", "z_ref", "z_ref_left", "z_ref_right", "z_left", "z_right",
    "p_left_a", "p_left_b", "p_right_a", "p_right_b",
    "q_left_a", "q_left_b", "q_right_a", "q_right_b",
)
CHANNELS_1DOF = ("t", "z_ref", "z", "p_a", "p_b", "q_a", "q_b", "force")

#: the chamber pressures, left A, left B, right A, right B (2-DoF) and A, B (1-DoF)
PRESSURES_2DOF: tuple[str, ...] = ("p_left_a", "p_left_b", "p_right_a", "p_right_b")
PRESSURES_1DOF: tuple[str, ...] = ("p_a", "p_b")

#: channels without which a log cannot be analysed (a command: z_ref, or z_ref_left + z_ref_right)
REQUIRED_2DOF = ("t", "z_left", "z_right", *PRESSURES_2DOF)
REQUIRED_1DOF = ("t", "z", *PRESSURES_1DOF)


def pressure_channels(dof: int) -> tuple[str, ...]:
    """The chamber-pressure channels of a ``dof`` rig, in canonical order."""
    return PRESSURES_2DOF if dof == 2 else PRESSURES_1DOF


@dataclass(frozen=True, slots=True, kw_only=True)
class Source:
    """Where a log came from.

    Attributes
    ----------
    path : str
        The file as given by the user.
    sha256 : str
        Hex SHA-256 of the file's bytes ("" for an in-memory log), computed by
        :func:`~rigid.io.load_sweep` from the bytes it read.
    format : str
        ``"csv"``, ``"csv.gz"``, ``"parquet"``, ``"mcap"``, ``"mdf"``, ``"tdms"`` or ``"memory"``.
    start_time : str
        ISO 8601 time of the log's first sample, with its UTC offset ("" when unknown).
    start_time_from : str
        Where ``start_time`` came from: ``"metadata"`` (a field of the file), ``"column"`` (a
        datetime time column or index), ``"mtime"`` (the file's modification time) or ``""``.
    """

    path: str = "<memory>"
    sha256: str = ""
    format: str = "memory"
    start_time: str = ""
    start_time_from: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepLog:
    """A loaded sweep log.

    Attributes
    ----------
    data : pandas.DataFrame
        One column per channel, canonical names (docs/contract.md section 1), SI units, a strictly
        increasing, uniformly sampled ``t`` column in seconds.  Extra channels pass through.
        Treat as read-only.
    rig : RigDescription or None
        The rig description (docs/contract.md section 2), if one was found or given.
    source : Source
        Path, hash and format of the file.
    warnings : tuple of str
        What validation found and repaired (gaps interpolated, resampling, clipping, ...).
    units : mapping of str to str
        The unit each channel was declared in (the file's header or metadata, or the rig file's
        ``[units]`` table), for the channels that declared one.  A declared unit is trusted: the
        unit-error heuristics of the data-problem checks look only at the other channels.
    """

    data: pd.DataFrame
    rig: "RigDescription | None" = None
    source: Source = field(default_factory=Source)
    warnings: tuple[str, ...] = ()
    units: Mapping[str, str] = field(default_factory=dict)

    # -- accessors -------------------------------------------------------------------------
    @property
    def channels(self) -> tuple[str, ...]:
        """Channel names in file order (``t`` first)."""
        return tuple(str(c) for c in self.data.columns)

    def has(self, name: str) -> bool:
        """Whether channel ``name`` is present."""
        return name in self.data.columns

    def channel(self, name: str) -> npt.NDArray[np.float64]:
        """Channel ``name`` as a float64 array in SI units (read-only view)."""
        if name not in self.data.columns:
            from rigid.exceptions import MissingChannelError

            raise MissingChannelError(self.source.path, [name], list(self.channels))
        arr = self.data[name].to_numpy(dtype=np.float64)
        arr = arr.view()
        arr.flags.writeable = False
        return arr

    @property
    def t(self) -> npt.NDArray[np.float64]:
        """Time [s]."""
        return self.channel("t")

    @property
    def n_samples(self) -> int:
        return int(len(self.data))

    @property
    def dt_s(self) -> float:
        """Sample interval [s] (median of the time steps)."""
        t = self.t
        return float(np.median(np.diff(t))) if t.size > 1 else float("nan")

    @property
    def rate_hz(self) -> float:
        """Sample rate [Hz] (1 / dt_s to 12 significant digits: 1000.0, not 1000.000000001)."""
        return float(f"{1.0 / self.dt_s:.12g}")

    @property
    def duration_s(self) -> float:
        t = self.t
        return float(t[-1] - t[0]) if t.size > 1 else 0.0

    @property
    def dof(self) -> int:
        """1 for a single-cylinder log, 2 for a left/right (heave + pitch) log.

        The rig file's ``[rig] dof`` wins; otherwise the channels decide.
        """
        if self.rig is not None and getattr(self.rig, "dof", None) in (1, 2):
            return int(self.rig.dof)
        return 2 if self.has("z_left") or self.has("z_right") else 1

    @property
    def has_flows(self) -> bool:
        """Whether all entrance-flow channels of this log's kind are present."""
        names = ("q_left_a", "q_left_b", "q_right_a", "q_right_b") if self.dof == 2 else ("q_a", "q_b")
        return all(self.has(n) for n in names)

    def command(self, side: str | None = None) -> npt.NDArray[np.float64] | None:
        """The commanded displacement [m] for ``side`` ("left"/"right"/None), or None.

        Falls back from ``z_ref_<side>`` to ``z_ref``.
        """
        if side is not None and self.has(f"z_ref_{side}"):
            return self.channel(f"z_ref_{side}")
        if self.has("z_ref"):
            return self.channel("z_ref")
        return None

    @property
    def name(self) -> str:
        """File name of the source (for reports: which log excited a mode)."""
        import os

        return os.path.basename(self.source.path)
