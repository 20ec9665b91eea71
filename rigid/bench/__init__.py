"""The benchmark suite: ``python -m rigid.bench [--quick]`` (benchmarks/README.md).

Times each stage of the pipeline beside a plain baseline in the same run and prints ratios,
peak memory and the machine.  Not imported by the library.
"""

from rigid.bench.suite import run_suite

__all__ = ["run_suite"]
