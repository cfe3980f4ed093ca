"""The bounding quadruped: a rigid body that pitches on two compliant legs (a leg pair each),
the robot the seed's legs are for (docs/quadruped.md, docs/model.md §7)."""

from .model import Quadruped as Quadruped
from .model import cheetah_quadruped as cheetah_quadruped
from .model import scout_quadruped as scout_quadruped
from . import trajectory as _trajectory  # noqa: F401  (registers leglab.simulate for the quadruped)
# its stances' implementations of the integrator driver's functions are registered at import, before
# any kernel is typed: a cached driver function whose index names the quadruped's types would
# otherwise import this module in the middle of typing another model's kernel, and numba refuses
# a driver function whose overloads changed while it was typing it
from . import _kernels as _kernels  # noqa: F401

__all__ = ["Quadruped", "cheetah_quadruped", "scout_quadruped"]
