"""Sensor faults injected into a clean simulated log (one function per probe).

Each probe takes the clean table (canonical channels, SI) and returns a faulty copy plus what a
correct analysis must find: the fault kind, the channel(s) and the time span.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = ["Probe", "PROBES", "REFUSED", "NAMED", "DRIFT", "GAIN", "SPIKE_M", "STUCK_LONG", "STUCK_SHORT", "SPIKE_T", "STEP_T"]

STUCK_LONG = (8.0, 11.0)  #: z_left stuck for 3 s [s]
STUCK_SHORT = (12.0, 12.5)  #: z_left stuck for 0.5 s [s]
SPIKE_T = 9.5  #: the one sample of z_left at 999 mm [s]
STEP_T = 13.0  #: p_left_a steps +20 bar from here on [s]


@dataclass(frozen=True)
class Probe:
    name: str
    kind: str  #: the data_faults kind the analysis must report
    channels: tuple[str, ...]  #: at least one of these must be named
    span: tuple[float, float] | None  #: expected (t_start_s, t_end_s), None: the whole log


def _stuck(df: pd.DataFrame, span: tuple[float, float]) -> pd.DataFrame:
    out = df.copy()
    t = out["t"].to_numpy()
    sel = (t >= span[0]) & (t < span[1])
    i0 = int(np.flatnonzero(sel)[0])
    out.loc[sel, "z_left"] = out["z_left"].iloc[i0]
    return out


def _swap(df: pd.DataFrame, a: str, b: str) -> pd.DataFrame:
    out = df.copy()
    out[a], out[b] = df[b].to_numpy(), df[a].to_numpy()
    return out


def _neg(df: pd.DataFrame, *names: str) -> pd.DataFrame:
    out = df.copy()
    for n in names:
        out[n] = -df[n].to_numpy()
    return out


def _spike(df: pd.DataFrame) -> pd.DataFrame:
    out = df.copy()
    i = int(np.searchsorted(out["t"].to_numpy(), SPIKE_T))
    out.loc[i, "z_left"] = 0.999
    return out


def _step(df: pd.DataFrame) -> pd.DataFrame:
    out = df.copy()
    sel = out["t"].to_numpy() >= STEP_T
    out.loc[sel, "p_left_a"] = out.loc[sel, "p_left_a"] + 20e5
    return out


def _decimate(df: pd.DataFrame) -> pd.DataFrame:
    return df.iloc[::10].reset_index(drop=True)


PROBES = {
    "stuck_3s": (lambda df: _stuck(df, STUCK_LONG), Probe("stuck_3s", "stuck", ("z_left",), STUCK_LONG)),
    "swap_z": (lambda df: _swap(df, "z_left", "z_right"), Probe("swap_z", "swapped", ("z_left", "z_right"), None)),
    "flip_z": (lambda df: _neg(df, "z_left"), Probe("flip_z", "sign_flip", ("z_left",), None)),
    "swap_p": (lambda df: _swap(df, "p_left_a", "p_left_b"),
               Probe("swap_p", "swapped", ("p_left_a", "p_left_b"), None)),
    "spike": (_spike, Probe("spike", "outlier", ("z_left",), (SPIKE_T, SPIKE_T))),
    "stuck_05s": (lambda df: _stuck(df, STUCK_SHORT), Probe("stuck_05s", "stuck", ("z_left",), STUCK_SHORT)),
    "step_p": (_step, Probe("step_p", "offset_step", ("p_left_a",), (STEP_T, STEP_T))),
    "flip_q": (lambda df: _neg(df, "q_left_a", "q_left_b"),
               Probe("flip_q", "sign_flip", ("q_left_a", "q_left_b"), None)),
    "rate_100hz": (_decimate, Probe("rate_100hz", "low_rate", ("t",), None)),
}


def _no_flows(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=[c for c in df.columns if c.startswith("q_")])


#: probes that cannot be analysed: refused with one line naming the channels (exit status 1)
REFUSED = {
    "swap_p_noflows": (lambda df: _swap(_no_flows(df), "p_left_a", "p_left_b"),
                       Probe("swap_p_noflows", "swapped", ("p_left_a", "p_left_b"), None)),
}


# ---- faults that are named and left in the data (or refused), each at a realistic size and 10x
DRIFT = 0.05  #: z_left drifts by 5 % of its command's amplitude over the log (0.1 mm on a 2 mm stroke)
GAIN = 0.85  #: z_left reads 15 % short (its sensor's gain)
SPIKE_M = 1e-4  #: a 0.1 mm spike on z_left (50 noise std)


def _drift(df: pd.DataFrame, rel: float, name: str = "z_left") -> pd.DataFrame:
    out = df.copy()
    t = out["t"].to_numpy()
    ref = out["z_ref_left" if "z_ref_left" in out else "z_ref"].to_numpy()
    size = rel * 0.5 * float(ref.max() - ref.min())
    out[name] = out[name].to_numpy() + size * (t - t[0]) / (t[-1] - t[0])
    return out


def _gain(df: pd.DataFrame, gain: float, name: str = "z_left") -> pd.DataFrame:
    out = df.copy()
    mean = float(out[name].mean())
    out[name] = mean + gain * (out[name].to_numpy() - mean)
    return out


def _dead(df: pd.DataFrame) -> pd.DataFrame:
    out = df.copy()
    for c in [c for c in out.columns if c.startswith("z_ref")]:
        out[c] = 0.0
    return out


def _dead_p(df: pd.DataFrame, name: str = "p_right_b") -> pd.DataFrame:
    """``name`` reads its noise about 0 (a broken cable): 0.2 bar, logged to 0.01 bar."""
    out = df.copy()
    rng = np.random.default_rng(3)
    out[name] = np.round(2e4 * rng.standard_normal(len(out)) / 1e3) * 1e3
    return out


def _spike_of(df: pd.DataFrame, size: float, name: str = "z_left", t_s: float = SPIKE_T) -> pd.DataFrame:
    out = df.copy()
    i = int(np.searchsorted(out["t"].to_numpy(), t_s))
    out.loc[i, name] = out.loc[i, name] + size
    return out


#: name -> (injector, probe); the findings the scan must make, named right
NAMED = {
    "drift": (lambda df: _drift(df, DRIFT), Probe("drift", "drift", ("z_left",), None)),
    "drift_10x": (lambda df: _drift(df, 10 * DRIFT), Probe("drift_10x", "drift", ("z_left",), None)),
    "gain": (lambda df: _gain(df, GAIN), Probe("gain", "gain", ("z_left",), None)),
    "gain_half": (lambda df: _gain(df, 0.5), Probe("gain_half", "gain", ("z_left",), None)),
    "gain_10x": (lambda df: _gain(df, 1 + 10 * (1 - GAIN)), Probe("gain_10x", "gain", ("z_left",), None)),
    "flip_p": (lambda df: _neg(df, "p_left_a"), Probe("flip_p", "sign_flip", ("p_left_a",), None)),
    "dead_ref": (_dead, Probe("dead_ref", "dead", ("z_ref", "z_ref_left", "z_ref_right"), None)),
    "dead_p": (_dead_p, Probe("dead_p", "dead", ("p_right_b",), None)),
    "spike_small": (lambda df: _spike_of(df, SPIKE_M), Probe("spike_small", "outlier", ("z_left",), (SPIKE_T, SPIKE_T))),
    "spike_10x": (lambda df: _spike_of(df, 10 * SPIKE_M), Probe("spike_10x", "outlier", ("z_left",), (SPIKE_T, SPIKE_T))),
    "spike_p": (lambda df: _spike_of(df, 20e5, "p_right_b"), Probe("spike_p", "outlier", ("p_right_b",), (SPIKE_T, SPIKE_T))),
}

