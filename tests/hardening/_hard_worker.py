"""Runs one load in a worker process for the fuzz tests (a hang or a crash cannot take pytest down).

Returns plain strings only, so that nothing rigid-specific has to be pickled back.
"""

from __future__ import annotations

import time
import traceback
import warnings

__all__ = ["load_outcome"]


def _where(tb: str) -> str:
    """The last frame inside rigid (file:line function) of a traceback text."""
    frames = [ln.strip() for ln in tb.splitlines() if ln.strip().startswith("File ") and "/rigid/" in ln]
    return frames[-1] if frames else "(outside rigid)"


def load_outcome(path: str) -> dict:
    """``rigid.io.load_sweep(path)``: what happened, as a dict of strings and numbers."""
    from rigid.exceptions import RigidError, RigidWarning
    from rigid.io import load_sweep

    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            log = load_sweep(path)
            out = {"kind": "ok", "samples": int(log.n_samples)}
        except RigidError as e:
            out = {"kind": "rigid", "type": type(e).__name__, "message": str(e)}
        except Exception as e:  # noqa: BLE001 - this is what the fuzzer looks for
            tb = traceback.format_exc()
            out = {"kind": "other", "type": f"{type(e).__module__}.{type(e).__name__}", "message": str(e)[:300],
                   "where": _where(tb), "traceback": tb[-3000:]}
    out["elapsed_s"] = time.perf_counter() - t0
    out["runtime_warnings"] = sorted({f"{w.filename}:{w.lineno}: {w.message}" for w in caught
                                      if issubclass(w.category, RuntimeWarning)
                                      and not issubclass(w.category, RigidWarning)})
    return out
