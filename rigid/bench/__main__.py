"""``python -m rigid.bench [--quick] [--duration S]``."""

from __future__ import annotations

import argparse
import sys

from rigid.bench.suite import run_suite


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rigid.bench", description="rigid stage benchmarks beside baselines")
    ap.add_argument("--quick", action="store_true", help="a 60-s log instead of 10 minutes (about a minute in all)")
    ap.add_argument("--duration", type=float, default=None, help="log length [s] (default 600, --quick 60)")
    args = ap.parse_args(argv)
    duration = args.duration or (60.0 if args.quick else 600.0)
    run_suite(duration_s=duration, quick=args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
