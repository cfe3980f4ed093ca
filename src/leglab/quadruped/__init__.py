"""The bounding quadruped: a rigid body that pitches on two compliant legs (a leg pair each),
the robot the seed's legs are for (docs/quadruped.md, docs/model.md §7)."""

from .model import Quadruped as Quadruped
from .model import cheetah_quadruped as cheetah_quadruped
from .model import scout_quadruped as scout_quadruped
from . import trajectory as _trajectory  # noqa: F401  (registers leglab.simulate for the quadruped)

__all__ = ["Quadruped", "cheetah_quadruped", "scout_quadruped"]
