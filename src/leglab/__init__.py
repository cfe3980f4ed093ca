"""leglab: design compliant legs for running robots and test their running stability.

The public API is what this module lists; everything else is private.
"""

from ._version import __version__ as __version__
from .animation import animate as animate
from .control import PID as PID
from .control import ControlledHopper as ControlledHopper
from .control import Terrain as Terrain
from .quadruped import Quadruped as Quadruped
from .quadruped import cheetah_quadruped as cheetah_quadruped
from .quadruped import scout_quadruped as scout_quadruped
from .engine.status import LiftoffReason as LiftoffReason
from .engine.status import StepStatus as StepStatus
from .io import load as load
from .io import save as save
from .legs import AbstractLeg as AbstractLeg
from .legs import Damped as Damped
from .legs import Pantograph as Pantograph
from .legs import PowerLaw as PowerLaw
from .legs import Tabulated as Tabulated
from .legs import Telescopic as Telescopic
from .legs import TwoSegment as TwoSegment
from .model import Model as Model
from .model import Quantity as Quantity
from .model import SectionMap as SectionMap
from .model import froude as froude
from .robustness import BasinExtent as BasinExtent
from .robustness import basin as basin
from .robustness import basin_extent as basin_extent
from .robustness import gait_sensitivity as gait_sensitivity
from .robustness import recovery_steps as recovery_steps
from .robustness import rough_ground as rough_ground
from .runner import STANDARD_GRAVITY as STANDARD_GRAVITY
from .runner import SpringMass as SpringMass
from .stability import ApexMap as ApexMap
from .stability import Bifurcation as Bifurcation
from .stability import Branch as Branch
from .stability import continue_gait as continue_gait
from .stability import FixedPoint as FixedPoint
from .stability import FixedPoints as FixedPoints
from .stability import Gait as Gait
from .stability import apex_map as apex_map
from .stability import find_gait as find_gait
from .stability import fixed_points as fixed_points
from .stability import gaits as gaits
from .stability import stability_boundary as stability_boundary
from .stepping import FallResult as FallResult
from .stepping import StepResult as StepResult
from .stepping import step as step
from .stepping import steps_to_fall as steps_to_fall
from ._warnings import InterruptedSweepWarning as InterruptedSweepWarning
from .sweep import stability_map as stability_map
from .trajectory import Trajectory as Trajectory
from .trajectory import simulate as simulate

__all__ = [
    "AbstractLeg", "ApexMap", "BasinExtent", "Bifurcation", "Branch", "ControlledHopper", "Damped", "PID", "Terrain", "FallResult", "FixedPoint", "FixedPoints", "Gait", "InterruptedSweepWarning", "LiftoffReason", "Model", "Quantity", "SectionMap",
    "Pantograph", "PowerLaw", "Quadruped", "STANDARD_GRAVITY", "SpringMass", "StepResult", "StepStatus", "Tabulated", "Telescopic",
    "Trajectory", "TwoSegment", "__version__", "animate", "apex_map", "basin", "basin_extent", "continue_gait", "find_gait", "froude", "gait_sensitivity", "fixed_points", "gaits", "load", "recovery_steps", "rough_ground", "save", "simulate",
    "cheetah_quadruped", "scout_quadruped", "stability_boundary", "stability_map", "step", "steps_to_fall",
]
