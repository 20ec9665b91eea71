"""Sweep logs: reading, writing, units, rig description, validation."""

from rigid.io.sweeplog import Source, SweepLog

__all__ = ["Source", "SweepLog"]
