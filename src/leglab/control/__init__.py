"""The controlled hopper (seed chapter 3): hip drive, swing trajectory, energy control, terrain."""

from .controllers import PID as PID
from .controllers import FixedLiftoff as FixedLiftoff
from .hopper import ControlledHopper as ControlledHopper
from .gait import HopperGait as HopperGait
from .hopper import HopperRun as HopperRun
from .hopper import HopperState as HopperState
from .hopper import run as run
from .hopper import run_batch as run_batch
from .studies import closest_seed_hopper as closest_seed_hopper
from .studies import seed_hopper as seed_hopper
from .terrain import Terrain as Terrain

__all__ = ["ControlledHopper", "FixedLiftoff", "HopperGait", "HopperRun", "HopperState", "PID", "Terrain", "run", "run_batch", "seed_hopper", "closest_seed_hopper"]
