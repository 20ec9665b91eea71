"""One line on the terminal when numba compiles a kernel instead of loading it from its cache.

rigid's compiled kernels are cached on disk by numba after their first use; the first run
in a new environment (or after an upgrade) compiles them, which takes seconds of CPU, and
would otherwise look like a hang.  :func:`announce_compilation` says so once, on stderr,
when the first compilation starts (numba's ``numba:compile`` event fires only on a cache
miss, so a warm cache prints nothing).  :func:`notice_for` gives every command that computes
(:data:`COMPUTE_COMMANDS`) that notice; the others (``presets``, ``modes``, ``export``, ...)
do not import numba for it.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from typing import TextIO

__all__ = ["MESSAGE", "COMPUTE_COMMANDS", "announce_compilation", "notice_for"]

MESSAGE = "compiling numerical kernels (first run only, cached afterwards)..."


@contextmanager
def announce_compilation(stream: TextIO | None = None) -> Iterator[None]:
    """Within the block, print :data:`MESSAGE` once to ``stream`` (stderr) at the first compile.

    Examples
    --------
    >>> with announce_compilation():
    ...     pass
    """
    from numba.core import event

    out = stream if stream is not None else sys.stderr

    class _Once(event.Listener):
        said = False

        def on_start(self, ev: event.Event) -> None:
            if not self.said:
                self.said = True
                print(MESSAGE, file=out, flush=True)

        def on_end(self, ev: event.Event) -> None:
            pass

    with event.install_listener("numba:compile", _Once()):
        yield


#: the ``rigid`` commands that run compiled kernels (in this process): each says when it compiles
COMPUTE_COMMANDS = frozenset({"analyze", "analyse", "demo", "calibrate", "simulate", "batch"})


def notice_for(command: str | None) -> AbstractContextManager[None]:
    """:func:`announce_compilation` for a command of :data:`COMPUTE_COMMANDS`, else nothing."""
    return announce_compilation() if command in COMPUTE_COMMANDS else nullcontext()
