"""Parameter sweeps: stability maps over any one to three model parameters."""

from . import hopper_maps as hopper_maps  # (registers the controlled hopper's maps)
from .methods import METHODS as METHODS
from .methods import MapMethod as MapMethod
from .methods import register_method as register_method
from .._warnings import InterruptedSweepWarning as InterruptedSweepWarning
from .maps import stability_map as stability_map
from ..parameters import PARAMETERS as PARAMETERS

__all__ = ["METHODS", "MapMethod", "PARAMETERS", "InterruptedSweepWarning", "register_method", "stability_map"]
