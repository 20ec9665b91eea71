"""Read-only result containers of :func:`rigid.identify.identify`.

:class:`Modes` holds the mechanical and the integrated modes; :class:`ReadOnlyMap` the
parameters (name -> :class:`~rigid.identify.params.ParameterEstimate`) and the other
name-keyed results.  Both are :class:`collections.abc.Mapping`, so code that reads
``idn.modes["mechanical"]`` or ``idn.parameters["mass_kg"]`` and iterates ``.items()`` keeps
working, while nothing can change a result after the fact.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from rigid.identify.modal import IdentifiedMode

__all__ = ["Modes", "ReadOnlyMap", "CrossCheck", "MODE_KINDS"]

#: the keys of :class:`Modes`, in report order
MODE_KINDS = ("mechanical", "integrated")

V = TypeVar("V")


@dataclass(frozen=True, slots=True)
class Modes(Mapping[str, tuple[IdentifiedMode, ...]]):
    """Identified modes: ``mechanical`` and ``integrated``, each ascending in frequency.

    Modes that the logs cannot determine come last, with ``freq_hz`` None and the reason.
    Also a read-only mapping ``{"mechanical": (...), "integrated": (...)}``.
    """

    mechanical: tuple[IdentifiedMode, ...] = ()
    integrated: tuple[IdentifiedMode, ...] = ()

    def __getitem__(self, kind: str) -> tuple[IdentifiedMode, ...]:
        if kind not in MODE_KINDS:
            raise KeyError(kind)
        return self.mechanical if kind == "mechanical" else self.integrated

    def __iter__(self) -> Iterator[str]:
        return iter(MODE_KINDS)

    def __len__(self) -> int:
        return len(MODE_KINDS)

    def to_json(self) -> dict[str, list[dict[str, Any]]]:
        """``{"mechanical": [mode JSON, ...], "integrated": [...]}`` (the report's ``modes``)."""
        return {k: [m.to_json() for m in self[k]] for k in MODE_KINDS}


class ReadOnlyMap(Mapping[str, V], Generic[V]):
    """An immutable, picklable view of a dict (insertion order kept)."""

    __slots__ = ("_data",)
    _data: dict[str, V]

    def __init__(self, data: Mapping[str, V] | None = None) -> None:
        object.__setattr__(self, "_data", dict(data or {}))

    def __getitem__(self, key: str) -> V:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._data!r})"

    def __reduce__(self) -> tuple[type[ReadOnlyMap[V]], tuple[dict[str, V]]]:
        return (type(self), (self._data,))


@dataclass(frozen=True, slots=True, kw_only=True)
class CrossCheck:
    """The 1st integrated (heave) mode from the continuity fit against the pressure peak.

    ``peak_*``: the peak (a free ringing as its undamped column frequency), None without one;
    ``continuity_*`` and ``z`` (the difference over the combined standard error): where the
    flows are logged too; ``note``: the words when they disagree (``|z| >= 3``).
    """

    peak_hz: float | None = None
    peak_std_hz: float | None = None
    peak_log: str | None = None
    continuity_hz: float | None = None
    continuity_std_hz: float | None = None
    z: float | None = None
    note: str | None = None

    @property
    def difference_hz(self) -> float | None:
        """Peak minus continuity [Hz]."""
        if self.peak_hz is None or self.continuity_hz is None:
            return None
        return self.peak_hz - self.continuity_hz

    @property
    def agree(self) -> bool | None:
        """Within 3 combined standard errors (None without both routes)."""
        return None if self.z is None else abs(self.z) < 3

    def to_json(self) -> dict[str, Any]:
        """The determined entries by name (empty without a peak)."""
        if self.peak_hz is None:
            return {}
        d: dict[str, Any] = {}
        if self.continuity_hz is not None:
            d.update(integrated_from_continuity_hz=self.continuity_hz,
                     integrated_from_continuity_std_hz=self.continuity_std_hz)
        d.update(integrated_peak_hz=self.peak_hz, integrated_peak_std_hz=self.peak_std_hz, peak_log=self.peak_log)
        if self.continuity_hz is not None:
            d.update(difference_hz=self.difference_hz, z=self.z, agree=self.agree)
        return d
