"""Stability analysis: apex return maps, fixed points, Floquet multipliers."""

from .continuation import Bifurcation as Bifurcation
from .continuation import Branch as Branch
from .continuation import continue_gait as continue_gait
from .continuation import stability_boundary as stability_boundary
from .fixed_points import ApexMap as ApexMap
from .fixed_points import FixedPoint as FixedPoint
from .fixed_points import FixedPoints as FixedPoints
from .fixed_points import apex_map as apex_map
from .fixed_points import fixed_points as fixed_points
from .gaits import Gait as Gait
from .gaits import find_gait as find_gait
from .gaits import gaits as gaits

__all__ = ["ApexMap", "Bifurcation", "Branch", "continue_gait", "FixedPoint", "FixedPoints", "Gait", "apex_map", "find_gait", "fixed_points", "gaits", "stability_boundary"]
