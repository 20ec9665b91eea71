"""rigid: hydraulic test-rig sweep logs to engineering answers.

Pipeline: ``rigid.io -> rigid.estimate -> rigid.identify -> rigid.diagnose -> rigid.report``,
with ``rigid.model`` (the physics of Park, Lee & Kim 2019) beside them; :func:`analyze` runs
them all; ``rigid.calibrate.calibrate`` and :func:`whatif` serve a redesign.  The stage
functions whose names are their packages' are exported under names that do not collide:
:func:`identify_log` (``rigid.identify.identify``), :func:`diagnose_log`
(``rigid.diagnose.diagnose``) and :func:`calibrate_model` (``rigid.calibrate.calibrate``);
``rigid.identify(...)`` itself says so.

Examples
--------
>>> import rigid
>>> osc = rigid.get_preset("plant")
>>> [round(m.freq_hz, 3) for m in rigid.modes(osc).mechanical]
[2.499, 5.446]
"""

from rigid.exceptions import (
    ConvergenceWarning, DataQualityError, DataQualityWarning, IdentifiabilityWarning, IdentificationError,
    MissingChannelError, OptionalDependencyError, ParameterError, RigFileError, RigidError, RigidWarning,
    SweepFormatError, UnitError,
)

__version__ = "0.1.0"

# the stages are imported on first use (PEP 562), so `import rigid` and the command line stay quick
_LAZY = {
    "whatif": "rigid.calibrate", "estimate_states": "rigid.estimate",
    "SweepLog": "rigid.io", "check_sweep": "rigid.io", "load_sweep": "rigid.io", "save_sweep": "rigid.io",
    "get_preset": "rigid.model", "list_presets": "rigid.model", "modes": "rigid.model", "simulate": "rigid.model",
    "Analysis": "rigid.pipeline", "analyze": "rigid.pipeline",
    "build_report": "rigid.report", "render_html": "rigid.report", "summary_text": "rigid.report",
    "write_json": "rigid.report",
    # the verbs whose names are their packages': exported under names that do not collide
    "identify_log": "rigid.identify:identify", "diagnose_log": "rigid.diagnose:diagnose",
    "calibrate_model": "rigid.calibrate:calibrate",
}


def __getattr__(name: str):  # noqa: ANN202
    if name in _LAZY:
        import importlib

        module, _, attr = _LAZY[name].partition(":")
        value = getattr(importlib.import_module(module), attr or name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rigid' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "__version__",
    "analyze", "Analysis", "whatif",
    "load_sweep", "save_sweep", "check_sweep", "SweepLog",
    "estimate_states", "identify_log", "diagnose_log", "calibrate_model",
    "build_report", "write_json", "render_html", "summary_text",
    "get_preset", "list_presets", "modes", "simulate",
    "RigidError", "ParameterError", "SweepFormatError", "MissingChannelError", "UnitError", "RigFileError",
    "DataQualityError", "OptionalDependencyError", "IdentificationError",
    "RigidWarning", "DataQualityWarning", "IdentifiabilityWarning", "ConvergenceWarning",
]
