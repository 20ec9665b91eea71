"""Errors and warnings of the estimation stage."""

from __future__ import annotations

from rigid.exceptions import DataQualityWarning, MissingChannelError

__all__ = ["WhitenessWarning", "FlowsMissingError"]


class WhitenessWarning(DataQualityWarning):
    """Kalman innovations are far from white: the kinematic model or the noise levels do not
    fit the channel (an unmodelled oscillation, outliers, a step, clipping...).  Estimates and
    their standard deviations are then less trustworthy than reported."""


class FlowsMissingError(MissingChannelError):
    """Leakage tracking needs the entrance-flow channels, which the log does not have.

    Parameters
    ----------
    path : str
        The log.
    missing : list of str
        Flow channels needed.
    found : list of str
        Channels present.
    """

    def __init__(self, path: str, missing: list[str], found: list[str]) -> None:
        super().__init__(
            path, missing, found,
            fix=("leakage and bulk modulus cannot be tracked without logged entrance flows; "
                 "log the flows (q_*) or report leakage as undetermined"),
        )
