"""``python _slow_pair_writer.py MID GO ARGV...``: ``rigid ARGV`` whose JSON write, once done,
touches MID and waits (at most 300 s) for the file GO before the HTML is written: the widest
window for another run to interleave its own pair."""

import sys
import time
from pathlib import Path

import rigid.report as report

_write_json = report.write_json


def _paused_write_json(rep, path, **kw):
    out = _write_json(rep, path, **kw)
    Path(sys.argv[1]).touch()
    t0 = time.monotonic()
    while not Path(sys.argv[2]).exists() and time.monotonic() - t0 < 300:
        time.sleep(0.05)
    return out


report.write_json = _paused_write_json

from rigid.cli import main  # noqa: E402 - after report.write_json is patched

sys.exit(main(sys.argv[3:]))
