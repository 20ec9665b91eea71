"""The benchmark suite, from a checkout: ``python benchmarks/suite.py [--quick] [--duration S]``.

The suite itself is the installed module :mod:`rigid.bench` (``python -m rigid.bench``); this
script only calls it, so that there is one implementation (benchmarks/README.md).
"""

from __future__ import annotations

import sys

from rigid.bench import main, run_suite

__all__ = ["main", "run_suite"]

if __name__ == "__main__":
    sys.exit(main(prog="python benchmarks/suite.py"))
