"""The first run after an install: ``pip install .`` into a fresh venv, then ``rigid demo`` twice
(cold numba cache, then warm), and what compiles on the cold run, kernel by kernel.

Usage::

    python benchmarks/bench_first_run.py [--venv DIR] [--keep]   # fresh venv, pip install ., demo x2
    python benchmarks/bench_first_run.py --profile                # compile CPU per kernel, this interpreter

The first form prints the wall and CPU seconds (user + system of the child processes) of the
install and of each demo; the compile cost is the first demo's CPU less the second's.
``--venv DIR`` reuses (or creates) that venv instead of a temporary one.  ``--profile`` runs
``rigid demo`` in this process with an empty ``NUMBA_CACHE_DIR`` and sums numba's
``numba:compile`` events per kernel (outermost compilations, nested ones inside them) and per
module, then lists every compilation (nested ones too: numba's own overloads, the helpers) with
its own CPU and its signatures.  CPU seconds are the figure to compare on a shared machine: wall
times there depend on the load.  A script, not a test.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["main"]

ROOT = Path(__file__).resolve().parents[1]
NOTICE = "compiling numerical kernels"


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _timed(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """``(wall s, CPU s, stderr)`` of a command (its CPU: user + system of it and its children)."""
    c0, t0 = _children_cpu(), time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr[-2000:]}")
    return wall, cpu, r.stderr


def fresh_install(venv: Path | None, keep: bool) -> int:
    work = Path(tempfile.mkdtemp(prefix="rigid-first-run-"))
    venv = venv or work / "venv"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR", "VIRTUAL_ENV")}
    print(f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}; {os.cpu_count()} cores")
    if not (venv / "bin" / "python").exists():
        wall, cpu, _ = _timed([sys.executable, "-m", "venv", str(venv)], work, env)
        print(f"venv created              wall {wall:6.1f} s  CPU {cpu:6.1f} s")
    wall, cpu, _ = _timed([str(venv / "bin" / "pip"), "install", "-q", str(ROOT)], work, env)
    print(f"pip install .             wall {wall:6.1f} s  CPU {cpu:6.1f} s")
    rows = []
    for label in ("first rigid demo", "second rigid demo"):
        out = work / label.split()[0]
        out.mkdir()
        wall, cpu, err = _timed([str(venv / "bin" / "rigid"), "demo"], out, env)
        rows.append(cpu)
        print(f"{label:<25} wall {wall:6.1f} s  CPU {cpu:6.1f} s  notice printed: {NOTICE in err}")
    print(f"compilation (first - second demo, CPU): {rows[0] - rows[1]:.1f} s")
    print(f"load average after {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    if not keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


def profile() -> int:
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="rigid-numba-cold-")
    from numba.core import event

    # [name, CPU at start, CPU of the compilations nested in it]
    open_: list[list] = []
    per_kernel: collections.Counter[str] = collections.Counter()
    own: collections.Counter[str] = collections.Counter()
    count: collections.Counter[str] = collections.Counter()
    sigs: dict[str, list[str]] = collections.defaultdict(list)

    class Timer(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            d = ev.data["dispatcher"]
            name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
            sigs[name].append(", ".join(str(a) for a in ev.data["args"]))
            open_.append([name, time.process_time(), 0.0])

        def on_end(self, ev: event.Event) -> None:
            name, t0, nested = open_.pop()
            took = time.process_time() - t0
            own[name] += took - nested
            if open_:
                open_[-1][2] += took
            else:  # outermost: the kernel a caller asked for, with what it compiles inside
                per_kernel[name] += took
                count[name] += 1

    from rigid.cli import main as rigid_main

    out = tempfile.mkdtemp(prefix="rigid-demo-")
    c0, t0 = time.process_time(), time.perf_counter()
    with event.install_listener("numba:compile", Timer()):
        rc = rigid_main(["demo", "-o", out])
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    total = sum(per_kernel.values())
    print(f"rigid demo, cold cache: CPU {cpu:.1f} s (wall {wall:.1f} s), of it compiling {total:.1f} s CPU "
          f"({sum(count.values())} kernels, {sum(len(v) for v in sigs.values())} compilations); exit {rc}")
    modules: collections.Counter[str] = collections.Counter()
    for k, v in per_kernel.items():
        modules[k.rsplit(".", 1)[0]] += v
    for m, v in modules.most_common():
        print(f"  {v:6.2f} s  {m}")
    for k, v in per_kernel.most_common():
        print(f"      {v:6.2f} s  {k}" + (f" (x{count[k]})" if count[k] > 1 else ""))
    print("every compilation, its own CPU (without the compilations nested in it) and its signatures:")
    for k, v in own.most_common():
        print(f"  {v:6.2f} s  {k}")
        for sig in sigs[k]:
            print(f"              ({sig})")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", action="store_true", help="compile CPU per kernel of a cold rigid demo, here")
    ap.add_argument("--venv", type=Path, default=None, help="the venv to install into (default: a new one)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args(argv)
    return profile() if args.profile else fresh_install(args.venv, args.keep)


if __name__ == "__main__":
    sys.exit(main())
