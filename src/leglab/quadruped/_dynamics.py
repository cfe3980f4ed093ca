"""The bounding quadruped's equations: the stance's right-hand side (any contact set) and
the flight in closed form (docs/model.md §7)."""

from __future__ import annotations

import math

from numba import njit

from ..legs._laws import leg_force
from . import _layout as Q


@njit(cache=True, error_model="numpy", inline="always")
def standing_leg(p, o, aux, d, foot, x, z, vx, vz, w, c, s):
    """A standing leg (packed at ``o``) from its foot at (foot, 0) to its hip, ``d`` along the
    body axis from the COM (front > 0; ``c``, ``s`` the pitch's cosine and sine): the leg's
    vector (rx, hz), its length and its axial force (its rate from the hip's velocity)."""
    hx = x + d * c
    hz = z + d * s
    rx = hx - foot
    length = math.sqrt(rx * rx + hz * hz)
    rate = (rx * (vx - d * w * s) + hz * (vz + d * w * c)) / length
    return rx, hz, length, leg_force(p, o, aux, length, rate)


@njit(cache=True, error_model="numpy", inline="always")
def quadruped_rhs(p, aux, t, x, z, th, vx, vz, w):
    """The body's accelerations with the standing legs' forces at their hips:
    m a = Σ F - m g ẑ, I ω' = Σ (p - c) × F."""
    fx = 0.0
    fz = 0.0
    moment = 0.0
    c = math.cos(th)
    s = math.sin(th)
    for front in (True, False):
        if p[Q.IN_F if front else Q.IN_H] != 0.0:
            d = p[Q.D_F] if front else -p[Q.D_H]
            rx, hz, length, force = standing_leg(p, Q.LEG_F if front else Q.LEG_H, aux, d,
                                                 p[Q.FOOT_F if front else Q.FOOT_H], x, z, vx, vz, w, c, s)
            ax = force * rx / length
            az = force * hz / length
            fx += ax
            fz += az
            moment += d * (c * az - s * ax)
    m = p[Q.MASS]
    return vx, vz, w, fx / m, fz / m - p[Q.G], moment / p[Q.INERTIA]


@njit(cache=True, error_model="numpy", inline="always")
def flight_state(p, t, x, z, th, vx, vz, w):
    """The flight's state ``t`` after (x, z, θ, vx, vz, ω): a parabola and a steady spin."""
    g = p[Q.G]
    return x + vx * t, z + vz * t - 0.5 * g * t * t, th + w * t, vx, vz - g * t, w


@njit(cache=True, error_model="numpy", inline="always")
def held_angle(p, front, clock):
    """A flying leg's angle ``clock`` after the last apex: its touchdown angle, retracting at
    its retraction speed."""
    if front:
        return p[Q.ALPHA_F] + p[Q.OMEGA_F] * clock
    return p[Q.ALPHA_H] + p[Q.OMEGA_H] * clock


@njit(cache=True, error_model="numpy", inline="always")
def foot_height(p, front, z, th, clock):
    """A flying leg's foot height: its hip's height less the leg held at its angle."""
    if front:
        return z + p[Q.D_F] * math.sin(th) - p[Q.LTD_F] * math.sin(held_angle(p, True, clock))
    return z - p[Q.D_H] * math.sin(th) - p[Q.LTD_H] * math.sin(held_angle(p, False, clock))


@njit(cache=True, error_model="numpy", inline="always")
def foot_x(p, front, x, th, clock):
    """Where a leg touching down ``clock`` after the last apex places its foot."""
    if front:
        return x + p[Q.D_F] * math.cos(th) + p[Q.LTD_F] * math.cos(held_angle(p, True, clock))
    return x - p[Q.D_H] * math.cos(th) + p[Q.LTD_H] * math.cos(held_angle(p, False, clock))
