"""Helpers of ``test_robust.py`` that worker processes import (a uniquely named module)."""

from __future__ import annotations

import os
import signal

from rigid.history.store import LogOutcome


def fake_analyse(path: str, sha256: str = "", **kw: object) -> LogOutcome:
    """An analysis that kills its own worker process for a path containing ``kill``."""
    if "kill" in os.path.basename(path):
        os.kill(os.getpid(), signal.SIGKILL)
    return LogOutcome(path=path, sha256=sha256, format="csv", rig="rig K", status="ok", report={})
