"""Excitation signals: the pre-defined displacement z_pre(t) = S sin(phi(t)).

Each excitation knows its phase phi(t) and hands the simulator a kind code and a parameter
vector, from which the compiled kernel builds the phase's Taylor coefficients (all
derivatives of z_pre are then exact, as the paper's pre-defined flow scheme needs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rigid.exceptions import ParameterError

__all__ = ["Excitation", "FixedSine", "LinearChirp", "LogChirp", "SteppedSine"]

KIND_FIXED, KIND_LINEAR, KIND_LOG, KIND_STEPPED = 0, 1, 2, 3


def _check(obj: object, name: str, value: float, *, positive: bool = True) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or (positive and value <= 0):
        raise ParameterError(name, value, "a finite positive number" if positive else "a finite number",
                             type(obj).__name__)


class Excitation:
    """Base class: ``z(t)``, ``phase(t)``, ``frequency_hz(t)`` and the kernel encoding."""

    stroke_m: float
    duration_s: float
    kind: int

    def params(self) -> npt.NDArray[np.float64]:  # pragma: no cover - abstract
        raise NotImplementedError

    def phase(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    def frequency_hz(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    def z(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Pre-defined displacement S sin(phi(t)) [m]."""
        return self.stroke_m * np.sin(self.phase(t))

    def describe(self) -> str:  # pragma: no cover
        raise NotImplementedError


@dataclass(frozen=True, slots=True, kw_only=True)
class FixedSine(Excitation):
    """z_pre = S sin(2 pi f t + phase0)."""

    freq_hz: float
    stroke_m: float
    duration_s: float
    phase0_rad: float = 0.0
    kind: int = KIND_FIXED

    def __post_init__(self) -> None:
        for n in ("freq_hz", "stroke_m", "duration_s"):
            _check(self, n, getattr(self, n))
        _check(self, "phase0_rad", self.phase0_rad, positive=False)
        object.__setattr__(self, "kind", KIND_FIXED)

    def params(self) -> npt.NDArray[np.float64]:
        return np.array([self.freq_hz, self.phase0_rad])

    def phase(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return 2 * np.pi * self.freq_hz * np.asarray(t, float) + self.phase0_rad

    def frequency_hz(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return np.full_like(np.asarray(t, float), self.freq_hz)

    def describe(self) -> str:
        return f"sine {self.freq_hz:g} Hz, S = {self.stroke_m * 1e3:g} mm, {self.duration_s:g} s"


@dataclass(frozen=True, slots=True, kw_only=True)
class LinearChirp(Excitation):
    """Linear sine sweep, f(t) = f0 + (f1 - f0) t / T (held at f1 after T)."""

    f0_hz: float
    f1_hz: float
    duration_s: float
    stroke_m: float
    kind: int = KIND_LINEAR

    def __post_init__(self) -> None:
        for n in ("f0_hz", "f1_hz", "duration_s", "stroke_m"):
            _check(self, n, getattr(self, n))
        object.__setattr__(self, "kind", KIND_LINEAR)

    def params(self) -> npt.NDArray[np.float64]:
        return np.array([self.f0_hz, self.f1_hz, self.duration_s])

    def phase(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        t = np.asarray(t, float)
        rate = (self.f1_hz - self.f0_hz) / self.duration_s
        tc = np.minimum(t, self.duration_s)
        ph = 2 * np.pi * (self.f0_hz * tc + 0.5 * rate * tc**2)
        return ph + 2 * np.pi * self.f1_hz * np.maximum(t - self.duration_s, 0.0)

    def frequency_hz(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        t = np.minimum(np.asarray(t, float), self.duration_s)
        return self.f0_hz + (self.f1_hz - self.f0_hz) * t / self.duration_s

    def describe(self) -> str:
        return (f"linear sweep {self.f0_hz:g}-{self.f1_hz:g} Hz, S = {self.stroke_m * 1e3:g} mm, "
                f"{self.duration_s:g} s")


@dataclass(frozen=True, slots=True, kw_only=True)
class LogChirp(Excitation):
    """Logarithmic sine sweep, f(t) = f0 (f1/f0)^(t/T)."""

    f0_hz: float
    f1_hz: float
    duration_s: float
    stroke_m: float
    kind: int = KIND_LOG

    def __post_init__(self) -> None:
        for n in ("f0_hz", "f1_hz", "duration_s", "stroke_m"):
            _check(self, n, getattr(self, n))
        if self.f0_hz == self.f1_hz:
            raise ParameterError("f1_hz", self.f1_hz, "different from f0_hz (use FixedSine)", "LogChirp")
        object.__setattr__(self, "kind", KIND_LOG)

    def params(self) -> npt.NDArray[np.float64]:
        return np.array([self.f0_hz, self.f1_hz, self.duration_s])

    @property
    def _b(self) -> float:
        return math.log(self.f1_hz / self.f0_hz) / self.duration_s

    def phase(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        t = np.asarray(t, float)
        b = self._b
        tc = np.minimum(t, self.duration_s)
        ph = 2 * np.pi * self.f0_hz / b * np.expm1(b * tc)
        return ph + 2 * np.pi * self.f1_hz * np.maximum(t - self.duration_s, 0.0)

    def frequency_hz(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        t = np.minimum(np.asarray(t, float), self.duration_s)
        return self.f0_hz * np.exp(self._b * t)

    def describe(self) -> str:
        return (f"log sweep {self.f0_hz:g}-{self.f1_hz:g} Hz, S = {self.stroke_m * 1e3:g} mm, "
                f"{self.duration_s:g} s")


@dataclass(frozen=True, slots=True, kw_only=True)
class SteppedSine(Excitation):
    """Stepped sine: each frequency held for ``dwell_s`` with continuous phase."""

    freqs_hz: tuple[float, ...]
    dwell_s: float
    stroke_m: float
    kind: int = KIND_STEPPED

    def __post_init__(self) -> None:
        object.__setattr__(self, "freqs_hz", tuple(float(f) for f in self.freqs_hz))
        if not self.freqs_hz:
            raise ParameterError("freqs_hz", self.freqs_hz, "at least one frequency", "SteppedSine")
        for f in self.freqs_hz:
            _check(self, "freqs_hz", f)
        _check(self, "dwell_s", self.dwell_s)
        _check(self, "stroke_m", self.stroke_m)
        object.__setattr__(self, "kind", KIND_STEPPED)

    @property
    def duration_s(self) -> float:  # type: ignore[override]
        return self.dwell_s * len(self.freqs_hz)

    def _starts(self) -> npt.NDArray[np.float64]:
        f = np.asarray(self.freqs_hz)
        return np.concatenate([[0.0], np.cumsum(2 * np.pi * f * self.dwell_s)[:-1]])

    def params(self) -> npt.NDArray[np.float64]:
        f = np.asarray(self.freqs_hz)
        return np.concatenate([[self.dwell_s, float(f.size)], f, self._starts()])

    def _index(self, t: npt.NDArray[np.float64]) -> npt.NDArray[np.intp]:
        return np.clip((t // self.dwell_s).astype(np.intp), 0, len(self.freqs_hz) - 1)

    def phase(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        t = np.asarray(t, float)
        i = self._index(t)
        f = np.asarray(self.freqs_hz)
        return self._starts()[i] + 2 * np.pi * f[i] * (t - i * self.dwell_s)

    def frequency_hz(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        t = np.asarray(t, float)
        return np.asarray(self.freqs_hz)[self._index(t)]

    def describe(self) -> str:
        return (f"stepped sine {self.freqs_hz[0]:g}-{self.freqs_hz[-1]:g} Hz in {len(self.freqs_hz)} steps "
                f"of {self.dwell_s:g} s, S = {self.stroke_m * 1e3:g} mm")
