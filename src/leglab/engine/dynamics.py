"""Equations of motion integrated by the engine (compiled)."""

from __future__ import annotations

import math

from numba import njit

from ..legs._laws import leg_force
from ._layout import GRAVITY, LEG, MASS


@njit(cache=True, error_model="numpy", inline="always")
def stance_accel(p, o, aux, x, z, vx, vz):
    """Passive stance acceleration of a point mass on a massless leg pinned at the foot.

    ``(x, z, vx, vz)`` is the COM relative to the foot; the model row is
    ``p[o:o + MODEL_WIDTH]`` (an offset, so batch kernels need no row views).
    The leg force acts along the vector foot → COM.
    """
    length = math.sqrt(x * x + z * z)
    inv_length = 1.0 / length  # one division on the stage's critical path, not two
    rate = (x * vx + z * vz) * inv_length
    f_over_ml = leg_force(p, o + LEG, aux, length, rate) * inv_length * (1.0 / p[o + MASS])
    return f_over_ml * x, f_over_ml * z - p[o + GRAVITY]


@njit(cache=True, error_model="numpy", inline="always")
def stance_rhs(row, aux, t, y, out):
    """``dy/dt`` of the stance state ``y = (x, z, vx, vz)`` into ``out``."""
    ax, az = stance_accel(row, 0, aux, y[0], y[1], y[2], y[3])
    out[0] = y[2]
    out[1] = y[3]
    out[2] = ax
    out[3] = az
