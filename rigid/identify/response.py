"""The evidence the report shows beside the identified numbers, computed in the analysis.

* :class:`Piece`: a clean span of a log (what estimation and identification use), with the
  index and name of the log it was cut from, so that no later stage has to find its log again.
* :func:`swept_frf`: the H1 frequency response of the swept coordinate (heave, or pitch for an
  anti-phase sweep) against its command (:class:`SweptFRF`).
* :func:`compare_log` / :func:`compare_pieces`: "measured against model", as MATLAB's
  ``compare``: the refined plant replayed on short segments of a log (from the smoothed state at
  each segment's start, driven by the logged flows or forces) beside the measurement, with the
  fit percentage per channel ``fit = 100 (1 - ||y - y_model|| / ||y - mean(y)||)``
  (:class:`Comparison`).
* :func:`command_frequency`: the command's instantaneous frequency, computed once per piece and
  handed to the stages that need it (:func:`rigid.identify.identify`, :func:`rigid.diagnose.diagnose`).

:mod:`rigid.pipeline` runs them; :func:`rigid.report.render_html` and
:func:`rigid.report.build_report` only format their results.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from rigid.exceptions import RigidError, RigidWarning

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify.spectra import FRF, InstantaneousFrequency
    from rigid.estimate.result import StateEstimate
    from rigid.identify.output_error import OutputErrorResult
    from rigid.io.sweeplog import SweepLog

__all__ = ["Piece", "SweptFRF", "swept_frf", "ModelFRF", "model_frf", "flow_frf", "net_flow", "Comparison", "compare_log", "compare_pieces", "command_frequency",
           "sides_of", "heave_and_command", "swept_coordinate", "pieces_of",
           "segmentation_frequency", "by_log"]

FloatArray = npt.NDArray[np.float64]
#: what drives the replay: the logged flows or the cylinder forces
_DRIVES: dict[str, Literal["flows", "forces"]] = {"flows": "flows", "forces": "forces"}


# --------------------------------------------------------------------------------- pieces
@dataclass(frozen=True, slots=True, kw_only=True)
class Piece:
    """A clean span of an analysed log.

    Attributes
    ----------
    sweep : SweepLog
        The span's samples (the log itself when nothing was cut).
    log_index : int
        Position of the log it was cut from among the analysed logs (``Analysis.logs``).
    log_name : str
        That log's name (its file name).
    whole : bool
        The piece is the whole log (no span was cut).
    """

    sweep: SweepLog
    log_index: int
    log_name: str
    whole: bool

    @property
    def label(self) -> str:
        """``""`` for the whole log, else the span: ``"piece 12.0–24.0 s"``."""
        return "" if self.whole else f"piece {self.sweep.t[0]:.1f}–{self.sweep.t[-1]:.1f} s"


def pieces_of(log: SweepLog, index: int, spans: Sequence[SweepLog]) -> list[Piece]:
    """``spans`` (clean stretches cut from ``log``, the ``index``-th analysed log) as pieces."""
    return [Piece(sweep=s, log_index=index, log_name=log.name, whole=s is log or s.n_samples == log.n_samples)
            for s in spans]


# ------------------------------------------------------------------------- command frequency
def command_frequency(log: SweepLog) -> InstantaneousFrequency | None:
    """The instantaneous frequency of the command the identification and the band segmentation
    take the excitation from (``z_ref_left``, else ``z_ref``); None without a moving command or
    when it has no measurable frequency (each stage then says so in its own words)."""
    from rigid.identify.spectra import instantaneous_frequency

    cmd = log.command("left") if log.dof == 2 else log.command()
    if cmd is None or not np.ptp(cmd) > 0:
        return None
    try:
        return instantaneous_frequency(cmd, log.rate_hz)
    except RigidError:
        return None


def segmentation_frequency(piece: Piece, inst: InstantaneousFrequency | None) -> InstantaneousFrequency | None:
    """``inst`` (the :func:`command_frequency` of ``piece``) when it is also what the band
    segmentation of the piece's log starts from (the whole log, and the same command channel as
    :func:`rigid.diagnose.segment.excitation_reference`), else None (the segmentation computes its own)."""
    if not piece.whole or (piece.sweep.dof != 2 and piece.sweep.has("z_ref_left")):
        return None
    return inst


# -------------------------------------------------------------------------------------- FRF
def sides_of(log: SweepLog) -> list[tuple[str, str, str, str]]:
    """``[(side, z, p_a, p_b), ...]`` for the channels present: left/right, or the single cylinder."""
    cand = [("left", "z_left", "p_left_a", "p_left_b"), ("right", "z_right", "p_right_a", "p_right_b")]
    out = [c for c in cand if log.has(c[1])]
    if not out and log.has("z"):
        out = [("single", "z", "p_a", "p_b")]
    return out


def heave_and_command(log: SweepLog) -> tuple[FloatArray, FloatArray] | None:
    """Mean displacement (heave) [m] and mean command [m], or None without a command."""
    sides = sides_of(log)
    if not sides:
        return None
    z = np.mean([log.channel(s[1]) for s in sides], axis=0)
    cmds = [log.command(s[0] if s[0] != "single" else None) for s in sides]
    given = [c for c in cmds if c is not None]
    if len(given) < len(cmds):
        return None
    return z, np.mean(given, axis=0)


def swept_coordinate(log: SweepLog) -> tuple[FloatArray, FloatArray, str] | None:
    """The coordinate the sweep drives, its command and its name: heave (the mean of both
    cylinders) for a heave sweep, pitch (half the right-minus-left difference, in metres at the
    cylinders) when the cylinders were driven in anti-phase; None without a command."""
    sides = sides_of(log)
    zc = heave_and_command(log)
    if zc is None:
        return None
    if [s[0] for s in sides] == ["left", "right"]:
        cl, cr = log.command("left"), log.command("right")
        assert cl is not None and cr is not None  # heave_and_command found both
        anti = 0.5 * (cr - cl)
        if float(np.var(anti)) > float(np.var(zc[1])):
            z = 0.5 * (log.channel("z_right") - log.channel("z_left"))
            return z, anti, "pitch (z_right − z_left) / 2"
    return zc[0], zc[1], "heave (mean of the cylinders)" if len(sides) == 2 else "displacement"


@dataclass(frozen=True, slots=True, kw_only=True)
class SweptFRF:
    """The frequency response of one log's swept coordinate to its command.

    ``frf`` is None when the log cannot give one, ``reason`` then says why (in words).
    """

    log: str
    coordinate: str
    frf: FRF | None
    reason: str = ""


def swept_frf(log: SweepLog) -> SweptFRF:
    """H1 estimate (:func:`rigid.identify.spectra.frf`, 4-s Welch segments, at most a quarter of
    the log) of :func:`swept_coordinate` against its command."""
    from rigid.identify.spectra import frf

    zc = swept_coordinate(log)
    if zc is None:
        return SweptFRF(log=log.name, coordinate="", frf=None, reason="no command channel (z_ref): no FRF")
    z, c, coord = zc
    try:
        r = frf(c, z, log.rate_hz, nperseg=int(min(log.n_samples // 4, round(4 * log.rate_hz))))
    except RigidError as exc:
        return SweptFRF(log=log.name, coordinate=coord, frf=None, reason=str(exc))
    return SweptFRF(log=log.name, coordinate=coord, frf=r)


def net_flow(log: SweepLog, coordinate: str) -> FloatArray | None:
    """The net entrance flow ``u = (Q_B - Q_A) / 2`` that drives the swept coordinate [m^3/s]:
    the mean of the cylinders' for heave (or the single cylinder's), half the right-minus-left
    difference for pitch; None without the flow channels."""
    names = ([("q_left_a", "q_left_b"), ("q_right_a", "q_right_b")] if log.dof == 2 else [("q_a", "q_b")])
    if not all(log.has(a) and log.has(b) for a, b in names):
        return None
    u = [0.5 * (log.channel(b) - log.channel(a)) for a, b in names]
    if len(u) == 1:
        return u[0]
    return 0.5 * (u[1] - u[0]) if coordinate.startswith("pitch") else 0.5 * (u[0] + u[1])


@dataclass(frozen=True, slots=True, kw_only=True)
class ModelFRF:
    """MATLAB's ``bode(data, model)`` for one log: the measured response of the swept coordinate
    to the net entrance flow (H1, with coherence: ``measured``) and the identified model's,
    linearised about mid-stroke (:func:`rigid.model.modes.swept_flow_response`), at the same
    frequencies (``model``, complex, m per m^3/s).  ``measured`` is None when the log cannot give
    one, ``model`` None when the identification gives no model; ``reason`` then says why."""

    log: str
    coordinate: str
    measured: FRF | None
    model: npt.NDArray[np.complex128] | None = None
    reason: str = ""


def flow_frf(log: SweepLog) -> tuple[FRF | None, str, str]:
    """``(H1, coordinate, reason)``: the swept coordinate (:func:`swept_coordinate`) against the
    net entrance flow (:func:`net_flow`), 4-s Welch segments as :func:`swept_frf`."""
    from rigid.identify.spectra import frf

    zc = swept_coordinate(log)
    if zc is None:
        return None, "", "no command channel (z_ref): the swept coordinate is not known"
    z, _, coord = zc
    u = net_flow(log, coord)
    if u is None:
        return None, coord, "no entrance-flow channels (q_*_a, q_*_b): log the flows for the model's FRF"
    try:
        return frf(u, z, log.rate_hz, nperseg=int(min(log.n_samples // 4, round(4 * log.rate_hz)))), coord, ""
    except RigidError as exc:
        return None, coord, str(exc)


def model_frf(log: SweepLog, osc: object | None, why_no_model: str = "") -> ModelFRF:
    """:class:`ModelFRF` of ``log`` with the model ``osc`` (an oscillator of :mod:`rigid.model`
    built from the identified parameters; None: ``why_no_model``)."""
    from rigid.model.modes import swept_flow_response

    measured, coord, reason = flow_frf(log)
    if measured is None:
        return ModelFRF(log=log.name, coordinate=coord, measured=None, reason=reason)
    if osc is None:
        return ModelFRF(log=log.name, coordinate=coord, measured=measured, reason=why_no_model)
    model = swept_flow_response(osc, measured.freq_hz,  # type: ignore[arg-type]  # any oscillator of rigid.model
                                "pitch" if coord.startswith("pitch") else "heave")
    return ModelFRF(log=log.name, coordinate=coord, measured=measured, model=model)


# ---------------------------------------------------------------------- measured vs model
@dataclass(frozen=True, slots=True, kw_only=True)
class Comparison:
    """Replayed segments of one log: ``t`` (n_seg, length) [s], ``measured`` and ``model``
    (n_seg, length, n_channels) in SI, ``channels`` and ``fit_pct`` / ``nrmse`` per channel;
    ``fit_noise_pct`` the fit sensor noise alone would leave.  ``log`` / ``log_index``: the
    analysed log the replayed piece belongs to."""

    log: str
    channels: tuple[str, ...]
    t: FloatArray
    measured: FloatArray
    model: FloatArray
    fit_pct: dict[str, float]
    nrmse: dict[str, float]
    fit_noise_pct: dict[str, float]
    log_index: int = 0


def compare_log(log: SweepLog, states: StateEstimate, oe: OutputErrorResult, *, n_segments: int = 12,
                segment_s: float | None = None, log_index: int = 0) -> Comparison:
    """Replay the refined plant of ``oe`` on ``log``'s segments (``states``: its state estimate)."""
    from rigid.identify import output_error as O
    from rigid.model.replay import replay_outputs, replay_segments

    p, drive = oe.params, _DRIVES[oe.drive]
    length = oe.segment_samples if segment_s is None else max(2, int(round(segment_s * log.rate_hz)))
    starts = O._segment_starts(log.n_samples, log.rate_hz, length, n_segments, log.source.path)
    x0s = O._initial_states(states, p, drive, starts)
    inputs, seg_starts = O._compact(O._drive_inputs(log, states, p, drive), starts, length)
    t_seg = np.arange(starts.size * length) * log.dt_s
    sim = replay_segments(p, t_seg, inputs, x0s, seg_starts, length, drive=drive, dt_s=5e-4)
    channels = tuple(replay_outputs(p.dof, drive))
    idx = starts[:, None] + np.arange(length)[None, :]
    meas = np.stack([log.channel(c)[idx] for c in channels], axis=-1)
    fit, nrmse, limit = {}, {}, {}
    for i, ch in enumerate(channels):
        e = sim[:, :, i] - meas[:, :, i]
        ref = meas[:, :, i] - meas[:, :, i].mean(axis=1, keepdims=True)
        ne = float(np.sqrt(np.nansum(e * e)) / max(float(np.sqrt(np.sum(ref * ref))), 1e-300))
        nrmse[ch] = ne
        fit[ch] = 100.0 * (1.0 - ne)
        sigma = getattr(getattr(states[ch], "noise", None), "sigma", None) if ch in states else None
        rms = float(np.sqrt(np.mean(ref * ref)))
        limit[ch] = 100.0 * (1.0 - float(sigma) / rms) if sigma and rms > 0 else float("nan")
    return Comparison(log=log.name, channels=channels, t=log.t[idx], measured=meas, model=sim, fit_pct=fit,
                      nrmse=nrmse, fit_noise_pct=limit, log_index=log_index)


def compare_pieces(pieces: Sequence[Piece], states: Sequence[StateEstimate], oe: OutputErrorResult | None
                   ) -> tuple[Comparison, ...]:
    """:func:`compare_log` on every piece (none without a refinement); a piece the replay cannot
    drive has no comparison, and a :class:`~rigid.exceptions.RigidWarning` says why."""
    if oe is None:
        return ()
    out = []
    for pc, st in zip(pieces, states):
        try:
            out.append(compare_log(pc.sweep, st, oe, log_index=pc.log_index))
        except Exception as e:  # noqa: BLE001 - a log the replay cannot drive has no comparison, said why
            warnings.warn(f"{pc.sweep.name}: no measured-against-model comparison ({e})", RigidWarning, stacklevel=2)
    return tuple(out)


def by_log(comparisons: Sequence[Comparison], n_logs: int) -> list[Comparison | None]:
    """The comparison shown for each of ``n_logs`` logs: its longest piece's (the first one)."""
    out: list[Comparison | None] = [None] * n_logs
    for c in comparisons:
        if 0 <= c.log_index < n_logs and out[c.log_index] is None:
            out[c.log_index] = c
    return out
