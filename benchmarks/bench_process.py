"""``rigid analyze`` as a whole process beside a floor script, measured in the same run.

Usage::

    python benchmarks/bench_process.py [--duration S] [--rounds N] [--dir DIR] [--json-only]

Simulates a plant heave sweep (1-7 Hz, 6 mm, with flows and sensor noise; 10 min at 1 kHz by
default) and writes it as Parquet with its rig embedded.  Then, alternating ``--rounds`` times
(the fastest of each is kept, so both see the same load drift), it runs in fresh processes:

- ``rigid analyze LOG -v`` (JSON and HTML report, as a user would; ``--json-only``: JSON only),
  wall time of the whole process, and its ``stage times:`` line;
- the floor: a script that reads the log with ``pyarrow.parquet.read_table``, computes one
  spectrum (``numpy.fft.rfft``) per channel and one least squares of the heave force balance
  (finite differences), printing its own phases;
- ``rigid --version`` (the start-up: interpreter, ``rigid.cli``, the parser);
- for the breakdown, the same analysis in one process that first imports, stage after stage,
  what each stage needs (timed), then runs ``rigid.cli.main``: interpreter start and exit,
  imports, the ``stage times:`` line and the outputs (JSON/HTML/summary: the rest of ``main``).

Prints the ratio whole process / floor (the goal is <= 2x) and the gap stage by stage.  A script,
not a test; compare only the figures of one run (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time

__all__ = ["main"]

_FLOOR = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import pyarrow.parquet as pq
t1 = time.perf_counter()
tb = pq.read_table(sys.argv[1])
cols = {k: tb.column(k).to_numpy() for k in tb.column_names}
t2 = time.perf_counter()
spectra = {k: np.abs(np.fft.rfft(v - v.mean())) for k, v in cols.items() if k != "t"}
t3 = time.perf_counter()
dt = float(cols["t"][1] - cols["t"][0])
rows, rhs = [], []
for s in ("left", "right"):
    z = cols[f"z_{s}"]
    v = np.gradient(z, dt)
    a = np.gradient(v, dt)
    rows.append(np.stack([a, v, z, np.ones_like(z)], axis=1))
    rhs.append(0.016 * (cols[f"p_{s}_b"] - cols[f"p_{s}_a"]))
coef, *_ = np.linalg.lstsq(np.concatenate(rows), np.concatenate(rhs), rcond=None)
t4 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "read": t2 - t1, "spectra": t3 - t2, "lstsq": t4 - t3}))
"""

#: what each stage imports, in pipeline order (timed one after the other in one process)
_STAGE_IMPORTS = {
    "load": "import rigid.pipeline, rigid.io.load, rigid.io.check, rigid.io._parquet, pyarrow.parquet",
    # the first call of any compiled kernel sets up numba's typing and target tables (~0.3-0.8 s,
    # numba.np.arraymath, scipy.linalg for its BLAS): the fault scan's kernels are the first called
    "faults": "import numpy, rigid.io.faults, rigid.io._faults_kernels as k; k.longest_equal_run(numpy.zeros(2))",
    "estimate": "import rigid.estimate.states",
    "identify": "import rigid.identify.identify, rigid.identify.refine",
    "diagnose": "import rigid.diagnose.diagnosis",
    "report": "import rigid.report.build, rigid.report.html, rigid.report.output",
}

_WRAP = r"""
import json, sys, time
t0 = time.perf_counter()
import rigid.cli
out = {"cli import": time.perf_counter() - t0}
for stage, stmt in json.loads(sys.argv[1]).items():
    t1 = time.perf_counter()
    exec(stmt)
    out[stage] = time.perf_counter() - t1
probe = sys.argv[3]
sys.argv = ["rigid", *json.loads(sys.argv[2])]  # main() reads the process's own command line, as the script does
t1 = time.perf_counter()
rc = rigid.cli.main()
out["main"] = time.perf_counter() - t1
out["inside"] = time.perf_counter() - t0
with open(probe, "w") as fh:
    json.dump(out, fh)
sys.exit(rc)
"""


def _make_log(path: str, duration_s: float, rate_hz: float) -> None:
    from rigid.io import SweepLog, rig_from_dict, save_sweep
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate
    from rigid.model.testrig import rig_tables

    osc = get_preset("plant")
    exc = LinearChirp(f0_hz=1, f1_hz=7, duration_s=duration_s, stroke_m=0.006)
    res = simulate(osc, exc, rate_hz=rate_hz, noise=SensorNoise(), seed=1)
    save_sweep(SweepLog(data=res.table, rig=rig_from_dict(rig_tables(osc))), path)


#: CPU seconds (all threads) of the last child process run by _wall
_LAST_CPU = [0.0]


def _wall(cmd: list[str], cwd: str) -> tuple[float, str]:
    import resource

    env = dict(os.environ)
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    _LAST_CPU[0] = ru1.ru_utime - ru0.ru_utime + ru1.ru_stime - ru0.ru_stime
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])} ... failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return wall, r.stdout + r.stderr


def _stage_times(text: str) -> dict[str, float]:
    m = re.search(r"stage times: (.*)", text)
    if not m:
        return {}
    return {k: float(v) for k, v in re.findall(r"(\w+) ([0-9.]+) s", m.group(1))}


def _measure(log: str, d: str, json_only: bool) -> dict:
    py = sys.executable
    out: dict = {}
    args = ["analyze", log, "-v"] + (["--json", os.path.join(d, "r.json")] if json_only else [])
    out["analyze"], _ = _wall([py, "-m", "rigid.cli", *args], d)
    out["analyze_cpu"] = _LAST_CPU[0]
    out["floor"], text = _wall([py, "-c", _FLOOR, log], d)
    out["floor_cpu"] = _LAST_CPU[0]
    out["floor_phases"] = json.loads(text.strip().splitlines()[-1])
    out["version"], _ = _wall([py, "-m", "rigid.cli", "--version"], d)
    out["version_cpu"] = _LAST_CPU[0]
    out["python"], _ = _wall([py, "-c", "pass"], d)
    probe = os.path.join(d, "inside.json")
    out["wrapped"], text = _wall([py, "-c", _WRAP, json.dumps(_STAGE_IMPORTS), json.dumps(args), probe], d)
    out["stages"] = _stage_times(text)
    with open(probe) as fh:
        out["inside"] = json.load(fh)
    return out


def _best(runs: list[dict]) -> dict:
    """The fastest of each figure; the breakdown of the fastest wrapped run."""
    best = dict(min(runs, key=lambda r: r["wrapped"]))
    for k in ("analyze", "floor", "version", "python", "analyze_cpu", "floor_cpu", "version_cpu"):
        best[k] = min(r[k] for r in runs)
    best["floor_phases"] = min(runs, key=lambda r: r["floor"])["floor_phases"]
    return best


def _print(b: dict, duration_s: float, rate_hz: float, json_only: bool) -> None:
    st, fl, ins = b["stages"], b["floor_phases"], b["inside"]
    ratio = b["analyze"] / b["floor"]
    print(f"rigid analyze LOG ({'JSON' if json_only else 'JSON + HTML'}): {b['analyze']:.2f} s; floor {b['floor']:.2f} s "
          f"-> {ratio:.2f}x the floor (goal <= 2x)")
    print(f"CPU time (all threads; steadier on a loaded machine): analyze {b['analyze_cpu']:.2f} s, floor "
          f"{b['floor_cpu']:.2f} s -> {b['analyze_cpu'] / b['floor_cpu']:.2f}x")
    print(f"rigid --version {b['version']:.2f} s, {b['version_cpu']:.2f} s CPU (python -c pass {b['python']:.2f} s)")
    print(f"breakdown (one process importing the stages up front, then rigid.cli.main: {b['wrapped']:.2f} s):")
    print(f"  {'stage':24s} {'rigid [s]':>9s} {'floor [s]':>9s}  floor phase")
    rows = [("interpreter start + exit", b["wrapped"] - ins["inside"], b["python"], "python -c pass"),
            ("import rigid.cli", ins["cli import"], fl["imports"], "import numpy, pyarrow")]
    rows += [(f"import ({s})", ins[s], None, "") for s in _STAGE_IMPORTS]
    floor_of = {"load": ("read_table", fl["read"]), "estimate": ("one rfft per channel", fl["spectra"]),
                "identify": ("one lstsq", fl["lstsq"])}
    for stage, t in st.items():
        name, ft = floor_of.get(stage, ("", None))
        rows.append((stage, t, ft, name))
    rows.append(("outputs (JSON, HTML, text)", ins["main"] - sum(st.values()), None, ""))
    for name, t, ft, what in rows:
        fts = f"{ft:9.2f}" if ft is not None else f"{'-':>9s}"
        print(f"  {name:24s} {t:9.2f} {fts}  {what}")
    print(f"log: {duration_s:g} s at {rate_hz:g} Hz (Parquet, rig embedded); the import rows are the first use of "
          "each stage's modules (numba loads its cached kernels there)")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="log duration [s] (default 600)")
    ap.add_argument("--rate", type=float, default=1000.0, help="sample rate [Hz] (default 1000)")
    ap.add_argument("--rounds", type=int, default=2, help="alternate the processes this often, keep the best")
    ap.add_argument("--dir", default=None, help="keep the log here (reused when it exists)")
    ap.add_argument("--json-only", action="store_true", help="rigid analyze --json only (no HTML report)")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="rigid-process-") as tmp:
        d = a.dir or tmp
        log = os.path.join(d, f"plant-{a.duration:g}s-{a.rate:g}hz.parquet")
        if not os.path.exists(log):
            t0 = time.perf_counter()
            _make_log(log, a.duration, a.rate)
            print(f"log simulated and written in {time.perf_counter() - t0:.0f} s: {log}")
        runs = [_measure(log, tmp, a.json_only) for _ in range(max(a.rounds, 1))]
        try:
            load = os.getloadavg()
            print(f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} on {os.cpu_count()} cores")
        except OSError:
            pass
        _print(_best(runs), a.duration, a.rate, a.json_only)


if __name__ == "__main__":
    main()
