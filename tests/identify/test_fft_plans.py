"""Long one-shot transforms leave no FFT plan behind.

scipy.fft's pocketfft keeps a plan for every length it has transformed, about 16 bytes per sample
for the rest of the process: on a 1-h 2 kHz log the command's Hilbert transform held 110-220 MiB
through the rest of the analysis, which took the peak over 3x the log's channel data (here:
30 MiB kept for a 4M-sample signal before, none after).  The periodicity test is checked too, as
it must stay on a transform that keeps nothing.  Measured in a child process (its resident
memory before and after, the results freed).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

_CHILD = """
import gc, json, re, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from rigid.identify._forced import excitation_period
from rigid.identify.lockin import analytic_phase
def rss():
    return int(re.search(r"VmRSS:\\s+(\\d+)", open("/proc/self/status").read()).group(1)) / 1024
n = 4_000_000
x = np.sin(2 * np.pi * np.cumsum(np.linspace(1.0, 7.0, n)) / 2000.0)
out = {}
for name, f in (("hilbert", lambda: analytic_phase(x)), ("period", lambda: excitation_period(x, 2000.0))):
    f(); gc.collect()  # the first call loads code and libraries
    r0 = rss()
    y = np.sin(x[:-7] * 1.1)  # another length: a plan cache would keep one more plan
    res = (analytic_phase(y) if name == "hilbert" else excitation_period(y, 2000.0))
    del res, y; gc.collect()
    out[name] = rss() - r0
print(json.dumps(out))
"""


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc for the resident memory")
def test_hilbert_and_periodicity_of_a_long_log_keep_no_plan() -> None:
    r = subprocess.run([sys.executable, "-c", _CHILD, str(ROOT)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    kept = json.loads(r.stdout.strip().splitlines()[-1])
    # a kept plan of 4M samples is ~60 MiB (real) to ~120 MiB (complex); allocator slack a few MiB
    assert kept["hilbert"] < 20, kept
    assert kept["period"] < 20, kept


def test_hilbert_through_numpy_agrees_with_scipy() -> None:
    from scipy.fft import next_fast_len
    from scipy.signal import hilbert

    from rigid.identify.lockin import analytic_phase

    rng = np.random.default_rng(3)
    x = np.sin(np.linspace(0, 200, 30_001)) + 0.1 * rng.standard_normal(30_001)
    phase, amp = analytic_phase(x)
    z = hilbert(x - x.mean(), N=next_fast_len(x.size))[:x.size]  # scipy's own backend
    np.testing.assert_allclose(amp, np.abs(z), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(phase, np.unwrap(np.angle(z)), rtol=0, atol=1e-9)
