"""The name rigid is distributed under, and the version installed.

The import package and the command are ``rigid``; the distribution (what ``pip`` installs, what
``importlib.metadata`` knows) is ``rigid-oscillator``: a distribution called ``rigid`` on the
public package index is an unrelated project, so no install hint and no version lookup may
name it.
"""

from __future__ import annotations

__all__ = ["DISTRIBUTION", "installed_version"]

#: the ``[project] name`` of pyproject.toml
DISTRIBUTION = "rigid-oscillator"


def installed_version() -> str:
    """The installed distribution's version; ``rigid.__version__`` when rigid runs from a source
    folder that is not installed (``PYTHONPATH``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(DISTRIBUTION)
    except PackageNotFoundError:
        import rigid

        return str(rigid.__version__)
