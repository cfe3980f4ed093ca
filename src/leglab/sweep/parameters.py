"""Sweepable parameters (:mod:`leglab.parameters`, where they live: below both the sweeps and
the gaits' continuation, which name parameters alike); kept here as an import path."""

from ..parameters import PARAMETERS as PARAMETERS
from ..parameters import Parameter as Parameter
from ..parameters import build_leg as build_leg
from ..parameters import check_names as check_names
from ..parameters import current_value as current_value
from ..parameters import ensure_array as ensure_array
from ..parameters import valid_names as valid_names

__all__ = ["Parameter", "PARAMETERS", "valid_names", "check_names"]
