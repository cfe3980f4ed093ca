"""Equations of motion integrated by the engine (compiled)."""

from __future__ import annotations

import math

from numba import njit

from .._jit import KERNEL
from ..legs._laws import leg_force_of, leg_force_pair, leg_force_slopes
from ._layout import GRAVITY, LEG, MASS


@njit(cache=True, error_model="numpy", inline="always")
def stance_accel(p, o, aux, x, z, vx, vz):
    """Passive stance acceleration of a point mass on a massless leg pinned at the foot.

    ``(x, z, vx, vz)`` is the COM relative to the foot; the model row is
    ``p[o:o + MODEL_WIDTH]`` (an offset, so batch kernels need no row views).
    The leg force acts along the vector foot → COM.
    """
    return stance_accel_im(p, o, aux, 1.0 / p[o + MASS], x, z, vx, vz)


@njit(cache=True, error_model="numpy", inline="always")
def stance_accel_im(p, o, aux, inv_mass, x, z, vx, vz):
    """:func:`stance_accel` with ``1 / mass`` given: a Runge–Kutta step divides once
    for all its stages (the compiler cannot hoist the division itself, since the
    stage stores might alias the model row)."""
    return stance_accel_of(p, o, 1, aux, inv_mass, int(p[o + LEG]), x, z, vx, vz)


@njit(**KERNEL)
def stance_accel_call(p, o, aux, inv_mass, x, z, vx, vz):
    """:func:`stance_accel_im` as a function of its own: the scalar Runge–Kutta step and
    interpolant call it at each of their 15 stages, so numba types the force laws once
    instead of at every stage (numba types an inlined function again at each call site:
    ``docs/performance.md``, "Cold start").  The two-lane step inlines :func:`stance_accel_pair` (its
    interleaved stages need the arithmetic inline), the SIMD lanes :func:`stance_accel_of`."""
    return stance_accel_im(p, o, aux, inv_mass, x, z, vx, vz)


@njit(cache=True, error_model="numpy", inline="always")
def stance_accel_of(p, o, s, aux, inv_mass, kind, x, z, vx, vz):
    """:func:`stance_accel_im` with the model row's slot ``q`` at ``p[o + q * s]`` and
    the leg's law code ``kind`` given (see :func:`leglab.legs._laws.leg_force_of`)."""
    length, inv_length, rate = _leg_geometry(x, z, vx, vz)
    f_over_ml = leg_force_of(p, o + LEG * s, s, aux, length, rate, kind) * inv_length * inv_mass
    return f_over_ml * x, f_over_ml * z - p[o + GRAVITY * s]


@njit(cache=True, error_model="numpy", inline="always")
def _leg_geometry(x, z, vx, vz):
    """The leg's length, its inverse and its rate from the COM relative to the foot."""
    length = math.sqrt(x * x + z * z)
    inv_length = 1.0 / length  # one division on the stage's critical path, not two
    return length, inv_length, (x * vx + z * vz) * inv_length


@njit(cache=True, error_model="numpy", inline="always")
def stance_accel_pair(p, o, aux, inv_mass, x, z, vx, vz):
    """:func:`stance_accel_im` for the two-lane step: its force by
    :func:`leglab.legs._laws.leg_force_pair` (the telescopic law inlined, the others a call),
    so that its 24 stages do not each inline every law."""
    length, inv_length, rate = _leg_geometry(x, z, vx, vz)
    f_over_ml = leg_force_pair(p, o + LEG, aux, length, rate) * inv_length * inv_mass
    return f_over_ml * x, f_over_ml * z - p[o + GRAVITY]


@njit(cache=True, error_model="numpy", inline="always")
def stance_rhs(row, aux, t, y, out):
    """``dy/dt`` of the stance state ``y = (x, z, vx, vz)`` into ``out``."""
    ax, az = stance_accel(row, 0, aux, y[0], y[1], y[2], y[3])
    out[0] = y[2]
    out[1] = y[3]
    out[2] = ax
    out[3] = az


@njit(cache=True, error_model="numpy", inline="always")
def tangent_coefficients(row, aux, inv_mass, x, z, vx, vz):
    """The stance's variational equations at ``(x, z, vx, vz)``: with the acceleration
    ``q·(x, z) - g ẑ``, ``q = F(L, L')/(m L)``, a tangent ``(dx, dz, dvx, dvz)`` moves as
    ``(dvx, dvz, dq·x + q·dx, dq·z + q·dz)`` with ``dq = w·(dx, dz, dvx, dvz)``.  Returns
    ``(q, w0, w1, w2, w3)``."""
    length = math.sqrt(x * x + z * z)
    inv_length = 1.0 / length
    ux = x * inv_length
    uz = z * inv_length
    rate = (x * vx + z * vz) * inv_length
    force, f_length, f_rate = leg_force_slopes(row, LEG, aux, length, rate)
    c = inv_mass * inv_length
    # dq = c·((F_L - F/L)·dL + F_L'·dL'), dL = u·(dx, dz), dL' = ((v - L' u)·(dx, dz) + u·(dvx, dvz))/L
    a = (f_length - force * inv_length) * c
    b = f_rate * c
    return (force * c, a * ux + b * (vx - rate * ux) * inv_length,
            a * uz + b * (vz - rate * uz) * inv_length, b * ux, b * uz)
