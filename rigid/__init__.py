"""rigid: hydraulic test-rig sweep logs to engineering answers.

Pipeline: ``rigid.io -> rigid.estimate -> rigid.identify -> rigid.diagnose -> rigid.report``,
with ``rigid.model`` (the physics of Park, Lee & Kim 2019) beside them; :func:`analyze` runs
them all; ``rigid.calibrate.calibrate`` and :func:`whatif` serve a redesign.  The stage
functions whose names are their packages' are exported under names that do not collide:
:func:`identify_log` (``rigid.identify.identify``), :func:`diagnose_log`
(``rigid.diagnose.diagnose``) and :func:`calibrate_model` (``rigid.calibrate.calibrate``);
``rigid.identify`` itself names the package.

Examples
--------
>>> import rigid
>>> osc = rigid.get_preset("plant")
>>> [round(m.freq_hz, 3) for m in rigid.modes(osc).mechanical]
[2.499, 5.446]
"""

import os as _os


def _numba_cache_dir() -> None:
    """Point numba's cache (``cache=True`` kernels) to a writable folder when the package's own
    ``__pycache__`` is not writable (a read-only install, a service account without a home).

    Runs on ``import rigid``, before numba is imported; an explicit ``NUMBA_CACHE_DIR`` wins.
    The fallback is ``<temp>/rigid-numba-cache-<uid>`` (created 0700); where no folder is
    writable numba is told to use a fresh temporary one, so compiled kernels are then not kept.
    """
    if _os.environ.get("NUMBA_CACHE_DIR"):
        return

    def writable(folder: str) -> bool:  # a real write (access() is fooled by read-only mounts and ACLs)
        probe = _os.path.join(folder, f".rigid-probe-{_os.getpid()}")
        try:
            _os.makedirs(folder, exist_ok=True)
            _os.close(_os.open(probe, _os.O_CREAT | _os.O_EXCL | _os.O_WRONLY, 0o600))
            _os.unlink(probe)
            return True
        except OSError:
            return False

    here = _os.path.dirname(_os.path.abspath(__file__))
    if writable(_os.path.join(here, "__pycache__")):
        return
    import tempfile  # only on the fallback path: `import rigid` stays light
    uid = _os.getuid() if hasattr(_os, "getuid") else 0
    fallback = _os.path.join(tempfile.gettempdir(), f"rigid-numba-cache-{uid}")
    try:
        _os.makedirs(fallback, mode=0o700, exist_ok=True)
        ok = writable(fallback) and _os.stat(fallback).st_uid == uid
    except OSError:
        ok = False
    if not ok:
        try:
            fallback = tempfile.mkdtemp(prefix="rigid-numba-cache-")
        except OSError:
            return  # nothing writable at all: numba reports it
    _os.environ["NUMBA_CACHE_DIR"] = fallback


def _matplotlib_config_dir() -> None:
    """Give matplotlib (the report's figures) a temporary config folder when the user's own
    (``$XDG_CONFIG_HOME`` or ``~/.config``) cannot be created: without it matplotlib prints a
    two-line complaint on every run of a service account without a home.  Nothing is created
    here; an explicit ``MPLCONFIGDIR`` wins."""
    if _os.environ.get("MPLCONFIGDIR"):
        return
    base = _os.environ.get("XDG_CONFIG_HOME") or _os.path.join(_os.path.expanduser("~"), ".config")
    probe = _os.path.join(base, "matplotlib")
    while not _os.path.exists(probe) and _os.path.dirname(probe) != probe:
        probe = _os.path.dirname(probe)
    if _os.path.isdir(probe) and _os.access(probe, _os.W_OK | _os.X_OK):
        return
    import tempfile

    uid = _os.getuid() if hasattr(_os, "getuid") else 0
    _os.environ["MPLCONFIGDIR"] = _os.path.join(tempfile.gettempdir(), f"rigid-matplotlib-{uid}")


_numba_cache_dir()
_matplotlib_config_dir()

from rigid.exceptions import (  # noqa: E402, F401 - after the cache folder is chosen; exports
    RigidError, ParameterError, SweepFormatError, MissingChannelError, UnitError, RigFileError, DataQualityError,
    OptionalDependencyError, IdentificationError, RigidWarning, DataQualityWarning, IdentifiabilityWarning,
    ConvergenceWarning,
)

__version__ = "0.1.0"

# the stages are imported on first use (PEP 562, rigid._exports), so `import rigid` and the command
# line stay quick; the verbs whose names are their packages' are exported under names that do not
# collide
from typing import TYPE_CHECKING  # noqa: E402 - after the cache folder is chosen

if TYPE_CHECKING:
    from rigid.pipeline import analyze, Analysis  # noqa: F401 - an export
    from rigid.calibrate import whatif  # noqa: F401 - an export
    from rigid.io import load_sweep, save_sweep, check_sweep, SweepLog  # noqa: F401 - an export
    from rigid.estimate import estimate_states  # noqa: F401 - an export
    from rigid.identify.identify import identify as identify_log  # noqa: F401 - an export
    from rigid.diagnose import diagnose as diagnose_log  # noqa: F401 - an export
    from rigid.calibrate import calibrate as calibrate_model  # noqa: F401 - an export
    from rigid.report import build_report, write_json, render_html, summary_text  # noqa: F401 - an export
    from rigid.model import get_preset, list_presets  # noqa: F401 - an export
    from rigid.model.modes import modes  # noqa: F401 - an export
    from rigid.model.simulate import simulate  # noqa: F401 - an export

from rigid import _exports  # noqa: E402 - after the cache folder is chosen

__all__, __getattr__, __dir__ = _exports.lazy_package(__name__)
__all__.insert(0, "__version__")
