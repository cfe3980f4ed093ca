"""Equations of motion of the controlled hopper (compiled).

Angles are virtual-leg angles from the ground, measured so that the foot sits
at ``COM + L (cos θ, -sin θ)``: θ = α0 at touchdown (foot ahead), π - α0 at
a symmetric lift-off.
"""

from __future__ import annotations

import math

from numba import njit

from .._jit import KERNEL
from ..legs._laws import leg_force
from . import _layout as H


@njit(cache=True, error_model="numpy", inline="always")
def terrain_height(p, aux, x):
    """Ground height at x: piecewise linear through the knots, constant beyond them."""
    n = int(p[H.N_TERRAIN])
    if n == 0:
        return 0.0
    o = int(p[H.TERRAIN_AT])
    if x <= aux[o]:
        return aux[o + n]
    if x >= aux[o + n - 1]:
        return aux[o + 2 * n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if aux[o + mid] <= x:
            lo = mid
        else:
            hi = mid
    x0 = aux[o + lo]
    x1 = aux[o + hi]
    return aux[o + n + lo] + (aux[o + n + hi] - aux[o + n + lo]) * (x - x0) / (x1 - x0)


@njit(cache=True, error_model="numpy", inline="always")
def flight_length(p, t):
    """Commanded leg length in flight: sinusoidal retraction over the swing time."""
    ts = p[H.T_SWING]
    if t <= ts and ts > 0.0:  # (at a kink, the value before it: driver.breakpoint_of)
        return p[H.L_TD] - p[H.L_RET] * math.sin(math.pi * t / ts)
    return p[H.L_TD]


@njit(**KERNEL)
def replay_angle(p, aux, t):
    """The tabulated stance trajectory at ``t``: cubic Hermite through the samples'
    angles and rates (C¹), continued along the last sample's rate; ``(θ, dθ/dt)``."""
    n = int(p[H.REPLAY_N])
    o = int(p[H.REPLAY_AT])
    if t <= aux[o]:
        return aux[o + n], aux[o + 2 * n]
    if t > aux[o + n - 1]:  # (the table's own value at its end)
        rate = aux[o + 3 * n - 1]
        return aux[o + 2 * n - 1] + rate * (t - aux[o + n - 1]), rate
    # the samples lie at k·dt (the last at the stance's end): the piece by division
    lo = min(int(t / p[H.REPLAY_DT]), n - 2)
    while lo > 0 and aux[o + lo] > t:  # (rounding at a sample)
        lo -= 1
    while lo < n - 2 and aux[o + lo + 1] <= t:
        lo += 1
    hi = lo + 1
    h = aux[o + hi] - aux[o + lo]
    s = (t - aux[o + lo]) / h
    y0, y1 = aux[o + n + lo], aux[o + n + hi]
    d0, d1 = aux[o + 2 * n + lo] * h, aux[o + 2 * n + hi] * h
    s2 = s * s
    s3 = s2 * s
    value = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * d1
    slope = ((6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * d0 + (-6 * s2 + 6 * s) * y1
             + (3 * s2 - 2 * s) * d1) / h
    return value, slope


@njit(cache=True, error_model="numpy", inline="always")
def motor(p, aux, t):
    """Commanded (virtual-leg) motor angle and its rate, ``(θ_m, dθ_m/dt)``.

    Flight: π - α0 → α0 linearly over the swing time.  Stance, by ``STANCE_MOTOR``: the
    sweep from the touchdown angle θ_td to π - θ_td over the predicted stance time, or the
    tabulated trajectory (the previous stance's leg angle, or the passive runner's).
    """
    if p[H.PHASE] == H.FLIGHT:
        a0 = p[H.ALPHA]
        ts = p[H.T_SWING]
        if t <= ts and ts > 0.0:  # (at a kink, the value before it: driver.breakpoint_of)
            return a0 + (math.pi - 2.0 * a0) * (1.0 - t / ts), -(math.pi - 2.0 * a0) / ts
        return a0, 0.0
    if p[H.STANCE_MOTOR] == H.REPLAY:
        return replay_angle(p, aux, t)
    a0 = p[H.THETA_TD]
    ts = p[H.T_STANCE]
    if t <= ts and ts > 0.0:  # (the value before the sweep's end at it)
        return a0 + (math.pi - 2.0 * a0) * t / ts, (math.pi - 2.0 * a0) / ts
    return math.pi - a0, 0.0


@njit(**KERNEL)
def hip_moment(p, aux, t, theta, theta_rate):
    """The moment of the spring and damper between motor and leg on the leg (N·m):
    ``k_rot (θ_m - θ) + d_rot (dθ_m/dt - dθ/dt)`` with the relative damper (in series with
    the motor, Fig. 3.1), ``k_rot (θ_m - θ) - d_rot dθ/dt`` with eq. 3.1.8 as printed; zero in
    stance with the motor off."""
    if p[H.PHASE] != H.FLIGHT and p[H.STANCE_MOTOR] == H.MOTOR_OFF:
        return 0.0
    angle, rate = motor(p, aux, t)
    if p[H.DAMPER] == H.DAMPER_RELATIVE:
        return p[H.K_ROT] * (angle - theta) + p[H.D_ROT] * (rate - theta_rate)
    return p[H.K_ROT] * (angle - theta) - p[H.D_ROT] * theta_rate


@njit(cache=True, error_model="numpy", inline="always")
def hopper_rhs(p, aux, t, s0, s1, s2, s3, s4):
    """Flight: leg rotation about the hip under the motor spring and damper.
    Stance: COM on the leg spring plus the hip torque as a force M/L normal to the leg,
    and the hip's work on the COM as a fifth state (:func:`stance_rhs`).  The flight's few
    operations inline into each of the Runge–Kutta step's stages; the stance is a call,
    compiled once: inlined into each stage, with its force laws, it made the step the
    largest part of the hopper's compile."""
    if p[H.PHASE] == H.FLIGHT:
        if p[H.IDEAL_SWING] != 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0
        length = flight_length(p, t)
        inertia = p[H.LEG_MASS] * length * length / 3.0
        return s1, hip_moment(p, aux, t, s0, s1) / inertia, 0.0, 0.0, 0.0
    return stance_rhs(p, aux, t, s0, s1, s2, s3)


@njit(**KERNEL)
def stance_rhs(p, aux, t, x, z, vx, vz):
    """The stance's right-hand side (see :func:`hopper_rhs`)."""
    l2 = x * x + z * z
    length = math.sqrt(l2)
    inv_length = 1.0 / length  # (three divisions instead of eight: a stance step 12 % faster)
    inv_l2 = 1.0 / l2
    rate = (x * vx + z * vz) * inv_length
    force = leg_force(p, H.LEG, aux, length, rate)
    theta_rate = (z * vx - x * vz) * inv_l2
    moment = 0.0
    if p[H.STANCE_MOTOR] != H.MOTOR_OFF:
        moment = hip_moment(p, aux, t, math.atan2(z, -x), theta_rate)
    inv_m = 1.0 / p[H.MASS]
    # leg force along foot → COM; the hip torque by virtual work, δW = M δθ, θ = atan2(z, -x)
    radial = force * inv_length
    normal = moment * inv_l2
    ax = (radial * x + normal * z) * inv_m
    az = (radial * z - normal * x) * inv_m - p[H.G]
    return vx, vz, ax, az, moment * theta_rate


@njit(**KERNEL)
def hopper_rhs_call(p, aux, t, s0, s1, s2, s3, s4):
    """:func:`hopper_rhs` as a function of its own, for the interpolant's three extra
    stages (once per event, or per step where a phase is sampled): numba types an inlined
    function again at every call site."""
    return hopper_rhs(p, aux, t, s0, s1, s2, s3, s4)
