"""Figures in the seed's style.  Plotting only: every number comes from the library."""

from .trajectories import com_path as com_path
from .trajectories import stance_forces as stance_forces
from .designs import design_comparison as design_comparison
from .designs import design_objective as design_objective
from .gaits import bifurcation_diagram as bifurcation_diagram
from .gaits import boundary_overlay as boundary_overlay
from .gaits import multipliers as multipliers
from .hopper import design_front as design_front
from .hopper import hopper_overview as hopper_overview
from .hopper import hopper_stance_forces as hopper_stance_forces
from .hopper import swing_commands as swing_commands
from .legs import force_length as force_length
from .robustness import basin_map as basin_map
from .robustness import first_passage as first_passage
from .robustness import mfpt_map as mfpt_map
from .maps import hopper_map as hopper_map
from .maps import poincare as poincare
from .maps import stable_region as stable_region
from .maps import steps_map as steps_map
from .quadruped import quadruped_stride as quadruped_stride

__all__ = ["basin_map", "bifurcation_diagram", "boundary_overlay", "com_path", "design_comparison", "design_front", "design_objective", "first_passage", "force_length", "hopper_map", "hopper_overview",
           "hopper_stance_forces", "mfpt_map", "multipliers", "swing_commands", "poincare", "quadruped_stride", "stable_region", "stance_forces", "steps_map"]
