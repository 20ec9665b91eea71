"""rigid: hydraulic test-rig sweep logs to engineering answers.

Pipeline: ``rigid.io -> rigid.estimate -> rigid.identify -> rigid.diagnose -> rigid.report``,
with ``rigid.model`` (the physics of Park, Lee & Kim 2019) beside them.
"""

from rigid.exceptions import RigidError, RigidWarning

__version__ = "0.1.0"

__all__ = ["RigidError", "RigidWarning", "__version__"]
