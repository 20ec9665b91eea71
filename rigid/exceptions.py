"""Errors and warnings of rigid.

One root, :class:`RigidError`; every error also inherits the matching builtin so that
``except ValueError`` keeps working for callers who do not know rigid.  Each error builds
its message from structured arguments so that the command line can print it as one line
naming the file, channel or row and what to do.
"""

from __future__ import annotations

__all__ = [
    "RigidError",
    "ParameterError",
    "SweepFormatError",
    "MissingChannelError",
    "UnitError",
    "RigFileError",
    "DataQualityError",
    "OptionalDependencyError",
    "IdentificationError",
    "ModalInputError",
    "check_pencil",
    "RigidWarning",
    "DataQualityWarning",
    "IdentifiabilityWarning",
    "ConvergenceWarning",
]


def _located(path: str, problem: str, fix: str, *, row: int | None, channel: str | None) -> str:
    """"file, channel c, row r: problem; fix" - the one-line form of every located error."""
    parts = [path]
    if channel is not None:
        parts.append(f"channel {channel}")
    if row is not None:
        parts.append(f"row {row}")
    return ", ".join(parts) + f": {problem}" + (f"; {fix}" if fix else "")


class RigidError(Exception):
    """Root of all errors raised by rigid on bad input or an impossible request."""


class ParameterError(RigidError, ValueError):
    """A physical parameter is invalid (negative mass, V0 below the swept volume, ...).

    Parameters
    ----------
    name : str
        Parameter name, e.g. ``"mass_kg"``.
    value : object
        The offending value.
    expected : str
        What a valid value looks like, in words.
    where : str, optional
        The object or file the parameter belongs to.
    """

    def __init__(self, name: str, value: object, expected: str, where: str = "") -> None:
        self.name = name
        self.value = value
        self.expected = expected
        self.where = where
        loc = f"{where}: " if where else ""
        super().__init__(f"{loc}parameter {name} = {value!r} is invalid; expected {expected}")


class SweepFormatError(RigidError, ValueError):
    """A log file cannot be read or is malformed.

    Parameters
    ----------
    path : str
        The file.
    problem : str
        What was found.
    fix : str, optional
        What the user can do.
    row : int, optional
        1-based data row where the problem is (header excluded).
    channel : str, optional
        The column/channel concerned.
    """

    def __init__(
        self,
        path: str,
        problem: str,
        fix: str = "",
        *,
        row: int | None = None,
        channel: str | None = None,
    ) -> None:
        self.path = str(path)
        self.problem = problem
        self.fix = fix
        self.row = row
        self.channel = channel
        super().__init__(_located(self.path, problem, fix, row=row, channel=channel))


class MissingChannelError(RigidError, KeyError):
    """Required channels are missing from a log."""

    def __init__(self, path: str, missing: list[str], found: list[str], fix: str = "") -> None:
        self.path = str(path)
        self.missing = list(missing)
        self.found = list(found)
        fix = fix or "map it under [channels] in the rig file"
        self.msg = (
            f"{', '.join(self.missing)} missing in {self.path}; found: "
            f"{', '.join(self.found) if self.found else '(no channels)'}; {fix}"
        )
        super().__init__(self.msg)

    def __str__(self) -> str:  # KeyError would quote the message
        return self.msg


class UnitError(RigidError, ValueError):
    """A unit is unknown or does not fit the channel's quantity."""

    def __init__(self, unit: str, problem: str, *, path: str = "", channel: str = "") -> None:
        self.unit = unit
        self.path = path
        self.channel = channel
        loc = ", ".join(p for p in (path, f"channel {channel}" if channel else "") if p)
        super().__init__(f"{loc + ': ' if loc else ''}unit [{unit}] {problem}")


class RigFileError(RigidError, ValueError):
    """A rig description (TOML) or parameter file is malformed."""

    def __init__(self, path: str, problem: str, fix: str = "") -> None:
        self.path = str(path)
        self.problem = problem
        msg = f"{self.path}: {problem}"
        if fix:
            msg += f"; {fix}"
        super().__init__(msg)


class DataQualityError(RigidError, ValueError):
    """A log is readable but cannot be analysed (too short, large gaps, irregular time...)."""

    def __init__(self, path: str, problem: str, fix: str = "", *, row: int | None = None,
                 channel: str | None = None) -> None:
        self.path = str(path)
        self.problem = problem
        self.fix = fix
        self.row = row
        self.channel = channel
        super().__init__(_located(self.path, problem, fix, row=row, channel=channel))


class OptionalDependencyError(RigidError, ImportError):
    """An optional format needs an extra that is not installed."""

    def __init__(self, what: str, extra: str, package: str) -> None:
        self.extra = extra
        super().__init__(
            f"{what} needs the optional package {package}; install it with: pip install '{package}' "
            f"(or, in rigid's source folder, pip install '.[{extra}]')"
        )


class IdentificationError(RigidError, RuntimeError):
    """Identification cannot proceed on this log (e.g. no motion at all)."""


class ModalInputError(RigidError, ValueError):
    """The matrices of an eigen-problem cannot give modes: a non-finite entry, or a mass matrix
    that is not symmetric positive-definite (from data, typically a swapped or sign-flipped
    sensor channel).  Raised by :func:`check_pencil`; callers turn it into ``null`` + reason.

    Parameters
    ----------
    what : str
        Which eigen-problem (e.g. ``"mechanical modes"``).
    problem : str
        What is wrong, with the numbers.
    """

    def __init__(self, what: str, problem: str) -> None:
        self.what = what
        self.problem = problem
        super().__init__(f"{what}: {problem}")


def check_pencil(M: object, K: object, what: str) -> None:
    """Raise :class:`ModalInputError` unless ``M`` is a finite, symmetric positive-definite square
    matrix and ``K`` a finite matrix of the same shape (the pencil of ``eigh(K, M)``)."""
    import numpy as np

    M_ = np.asarray(M, dtype=np.float64)
    K_ = np.asarray(K, dtype=np.float64)
    if M_.ndim != 2 or M_.shape[0] != M_.shape[1] or K_.shape != M_.shape:
        raise ModalInputError(what, f"mass {M_.shape} and stiffness {K_.shape} matrices are not square alike")
    if not np.all(np.isfinite(M_)):
        raise ModalInputError(what, f"the mass matrix is not finite ({M_.tolist()})")
    if not np.all(np.isfinite(K_)):
        raise ModalInputError(what, f"the stiffness matrix is not finite ({K_.tolist()})")
    scale = float(np.max(np.abs(M_))) or 1.0
    if float(np.max(np.abs(M_ - M_.T))) > 1e-9 * scale:
        raise ModalInputError(what, "the mass matrix is not symmetric")
    ev = np.linalg.eigvalsh(0.5 * (M_ + M_.T))
    if not float(ev.min()) > 1e-12 * scale:
        raise ModalInputError(what, f"the mass matrix is not positive definite (eigenvalues {ev.tolist()})")


class RigidWarning(UserWarning):
    """Root of rigid's warnings."""


class DataQualityWarning(RigidWarning):
    """Something in the data was repaired or looks suspicious (gaps, clipping, units)."""


class IdentifiabilityWarning(RigidWarning):
    """A parameter is poorly determined by the log (collinear regressors, no excitation)."""


class ConvergenceWarning(RigidWarning):
    """An iterative estimate did not converge as well as hoped."""
