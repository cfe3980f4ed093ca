"""Equations of motion of the controlled hopper (compiled).

Angles are virtual-leg angles from the ground, measured so that the foot sits
at ``COM + L (cos θ, -sin θ)``: θ = α0 at touchdown (foot ahead), π - α0 at
a symmetric lift-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import KERNEL
from ..legs._laws import LAW, leg_force_of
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
    if t <= ts and ts > 0.0:  # (at the swing's end, the value before it: its last series step ends there)
        return p[H.L_TD] - p[H.L_RET] * math.sin(math.pi * t / ts)
    return p[H.L_TD]


#: the arctangent series serves rotations up to this tangent: its first left-out term, u¹⁵/15,
#: is then below 2e-21 rad (a larger rotation takes atan2 itself)
SERIES_LIMIT = 0.05


@njit(cache=True, error_model="numpy", inline="always")
def small_atan(u):
    """arctan(u) for |u| <= SERIES_LIMIT: its Taylor series to the u¹³ term."""
    u2 = u * u
    return u * (1.0 + u2 * (-1.0 / 3.0 + u2 * (1.0 / 5.0 + u2 * (-1.0 / 7.0 + u2 * (
        1.0 / 9.0 + u2 * (-1.0 / 11.0 + u2 * (1.0 / 13.0)))))))


#: the stance's leg is this close to its table sample's (a tangent; a rotation of at most dt·dθ/dt
#: plus the difference between two stances, some 0.004 in a running gait): the series to u⁷
#: serves it, its first left-out term u⁹/9 below 1.2e-19 rad
NEAR_LIMIT = 0.01


@njit(cache=True, error_model="numpy", inline="always")
def near_atan(u):
    """arctan(u) for |u| <= NEAR_LIMIT: its Taylor series to the u⁷ term."""
    u2 = u * u
    return u * (1.0 + u2 * (-1.0 / 3.0 + u2 * (1.0 / 5.0 + u2 * (-1.0 / 7.0))))


@njit(cache=True, error_model="numpy", inline="always")
def rotation_between(ref_x, ref_z, x, z):
    """``(cross, dot)`` of the legs from the foot to the COMs ``(ref_x, ref_z)`` and ``(x, z)``
    (directions ``(-x, z)``): the rotation from the first leg to the second is
    ``atan2(cross, dot)``."""
    return ref_z * x - ref_x * z, ref_x * x + ref_z * z


@njit(cache=True, error_model="numpy", inline="always")
def leg_angle_near(ref, ref_x, ref_z, x, z):
    """The leg angle ``atan2(z, -x)`` of the COM at ``(x, z)`` from the foot, as the angle
    ``ref`` of a leg ``(ref_x, ref_z)`` close to it plus the rotation between the two,
    ``arctan(cross / dot)`` by :func:`near_atan` (the same angle to an ulp; atan2 itself where
    the rotation is beyond :data:`NEAR_LIMIT`, or where there is no such leg, ``(0, 0)``)."""
    cross, dot = rotation_between(ref_x, ref_z, x, z)
    if dot > 0.0 and abs(cross) <= NEAR_LIMIT * dot:
        return ref + near_atan(cross / dot)
    return math.atan2(z, -x)


@njit(**KERNEL)
def replay_angle(p, aux, t):
    """:func:`replay_angle_of`, a call of its own (the commands of the SIMD lanes and the
    sweep's and flight's paths; the stance's right-hand side inlines it)."""
    return replay_angle_of(p, aux, t)


@njit(cache=True, error_model="numpy", inline="always")
def replay_angle_of(p, aux, t):
    """The tabulated stance trajectory at ``t``: cubic Hermite through the samples' angles and
    rates (C¹), continued along the last sample's rate; ``(θ, dθ/dt, θ_k, x_k, z_k)``, the last
    three the angle and COM (from the foot) of the sample that begins the piece (the first
    before the table, the last after it), near which :func:`leg_angle_near` takes the stance's
    own leg angle."""
    n = int(p[H.REPLAY_N])
    o = int(p[H.REPLAY_AT])
    if t <= aux[o]:
        return aux[o + n], aux[o + 2 * n], aux[o + n], aux[o + 3 * n], aux[o + 4 * n]
    if t > aux[o + n - 1]:  # (the table's own value at its end)
        rate = aux[o + 3 * n - 1]
        last = aux[o + 2 * n - 1]
        return last + rate * (t - aux[o + n - 1]), rate, last, aux[o + 4 * n - 1], aux[o + 5 * n - 1]
    # the samples lie at k·dt (the last at the stance's end): the piece by division.  The
    # indices are unsigned from here on: numba then leaves out the fix-up of negative indices
    # that it adds to every access with a signed one (three instructions each)
    one = np.uint64(1)
    top = np.uint64(n - 2)
    lo = np.uint64(min(int(t / p[H.REPLAY_DT]), n - 2))
    times = np.uint64(o)
    while lo > np.uint64(0) and aux[times + lo] > t:  # (rounding at a sample)
        lo -= one
    while lo < top and aux[times + lo + one] <= t:
        lo += one
    hi = lo + one
    angles = times + np.uint64(n)
    rates = angles + np.uint64(n)
    xs = rates + np.uint64(n)
    zs = xs + np.uint64(n)
    h = aux[times + hi] - aux[times + lo]
    s = (t - aux[times + lo]) / h
    y0, y1 = aux[angles + lo], aux[angles + hi]
    d0, d1 = aux[rates + lo] * h, aux[rates + hi] * h
    s2 = s * s
    s3 = s2 * s
    value = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * d1
    slope = ((6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * d0 + (-6 * s2 + 6 * s) * y1
             + (3 * s2 - 2 * s) * d1) / h
    return value, slope, y0, aux[xs + lo], aux[zs + lo]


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
        if t <= ts and ts > 0.0:  # (at the swing's end, the value before it: the swing's series)
            return a0 + (math.pi - 2.0 * a0) * (1.0 - t / ts), -(math.pi - 2.0 * a0) / ts
        return a0, 0.0
    if p[H.STANCE_MOTOR] == H.REPLAY:
        angle, rate, _, _, _ = replay_angle(p, aux, t)
        return angle, rate
    a0 = p[H.THETA_TD]
    ts = p[H.T_STANCE]
    if t <= ts and ts > 0.0:  # (the value before the sweep's end at it)
        return a0 + (math.pi - 2.0 * a0) * t / ts, (math.pi - 2.0 * a0) / ts
    return math.pi - a0, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def stance_commands(p, aux, t):
    """The stance motor's commanded angle and rate at ``t`` and the leg near which the
    stance's leg angle is taken, ``(θ_m, dθ_m/dt, θ_k, x_k, z_k)``: the replayed table's
    sample (:func:`replay_angle`), or none, ``(0, 0, 0)``, for the sweep; all zero with the
    motor off."""
    if p[H.STANCE_MOTOR] == H.REPLAY:
        return replay_angle(p, aux, t)
    if p[H.STANCE_MOTOR] == H.MOTOR_OFF:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    angle, rate = motor(p, aux, t)
    return angle, rate, 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def hip_moment_of(p, o, s, angle, rate, theta, theta_rate):
    """The moment of the spring and damper between motor and leg on the leg (N·m), from the
    motor's commanded ``angle`` and ``rate``: ``k_rot (θ_m - θ) + d_rot (dθ_m/dt - dθ/dt)``
    with the relative damper (in series with the motor, Fig. 3.1), ``k_rot (θ_m - θ) -
    d_rot dθ/dt`` with eq. 3.1.8 as printed.  The row's slot ``q`` is ``p[o + q * s]``
    (``o = 0, s = 1``: a row of its own; the SIMD lanes of :mod:`leglab.control._hopper_lanes`
    hold their rows interleaved)."""
    if p[o + H.DAMPER * s] == H.DAMPER_RELATIVE:
        return p[o + H.K_ROT * s] * (angle - theta) + p[o + H.D_ROT * s] * (rate - theta_rate)
    return p[o + H.K_ROT * s] * (angle - theta) - p[o + H.D_ROT * s] * theta_rate


@njit(cache=True, error_model="numpy", inline="always")
def flight_rhs_of(p, o, s, length, angle, rate, theta, theta_rate):
    """The flight's leg rotation, ``(dθ/dt, d²θ/dt²)``, at the commanded leg length and motor
    angle and rate (the row's slot ``q`` at ``p[o + q * s]``)."""
    if p[o + H.IDEAL_SWING * s] != 0.0:
        return 0.0, 0.0
    inertia = p[o + H.LEG_MASS * s] * length * length / 3.0
    return theta_rate, hip_moment_of(p, o, s, angle, rate, theta, theta_rate) / inertia


@njit(cache=True, error_model="numpy", inline="always")
def hopper_rhs(p, aux, t, s0, s1, s2, s3, s4):
    """Flight: leg rotation about the hip under the motor spring and damper.
    Stance: COM on the leg spring plus the hip torque as a force M/L normal to the leg,
    and the hip's work on the COM as a fifth state (:func:`stance_rhs`).  Each phase's is a
    call, compiled once: the stance's inlined into each of the Runge–Kutta step's stages,
    with its force laws, made the step the largest part of the hopper's compile.  Both are
    :func:`flight_rhs_of` and :func:`stance_rhs_of` with the motor's commands at ``t``, as
    the SIMD lanes compute them too (:mod:`leglab.control._hopper_lanes`)."""
    if p[H.PHASE] == H.FLIGHT:
        if p[H.IDEAL_SWING] != 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0
        d0, d1 = flight_rhs(p, aux, t, s0, s1)
        return d0, d1, 0.0, 0.0, 0.0
    return stance_rhs(p, aux, t, s0, s1, s2, s3)


@njit(**KERNEL)
def flight_rhs(p, aux, t, theta, theta_rate):
    """The flight's right-hand side (see :func:`hopper_rhs`), a call of its own, as the
    stance's is."""
    angle, rate = motor(p, aux, t)
    return flight_rhs_of(p, 0, 1, flight_length(p, t), angle, rate, theta, theta_rate)


@njit(cache=True, error_model="numpy", inline="always")
def stance_rhs_of(p, o, s, aux, kind, angle, rate, ref, ref_x, ref_z, x, z, vx, vz):
    """:func:`stance_rhs` with the motor's commands ``angle``, ``rate`` given (and the leg
    ``ref``, ``ref_x``, ``ref_z`` near which the leg angle is taken: :func:`stance_commands`) and
    the leg's law ``kind``, for a row whose slot ``q`` is ``p[o + q * s]``."""
    l2 = x * x + z * z
    length = math.sqrt(l2)
    inv_length = 1.0 / length  # (three divisions instead of eight: a stance step 12 % faster)
    inv_l2 = 1.0 / l2
    length_rate = (x * vx + z * vz) * inv_length
    force = leg_force_of(p, o + H.LEG * s, s, aux, length, length_rate, kind)
    theta_rate = (z * vx - x * vz) * inv_l2
    moment = 0.0
    if p[o + H.STANCE_MOTOR * s] != H.MOTOR_OFF:
        moment = hip_moment_of(p, o, s, angle, rate, leg_angle_near(ref, ref_x, ref_z, x, z), theta_rate)
    inv_m = 1.0 / p[o + H.MASS * s]
    # leg force along foot → COM; the hip torque by virtual work, δW = M δθ, θ = atan2(z, -x)
    radial = force * inv_length
    normal = moment * inv_l2
    ax = (radial * x + normal * z) * inv_m
    az = (radial * z - normal * x) * inv_m - p[o + H.G * s]
    return vx, vz, ax, az, moment * theta_rate


@njit(**KERNEL)
def stance_rhs(p, aux, t, x, z, vx, vz):
    """The stance's right-hand side (see :func:`hopper_rhs`)."""
    if p[H.STANCE_MOTOR] == H.REPLAY:  # (inlined: a call, and the spills of its caller's registers
        angle, rate, ref, ref_x, ref_z = replay_angle_of(p, aux, t)  # around it, cost more)
    else:
        angle, rate, ref, ref_x, ref_z = stance_commands(p, aux, t)
    return stance_rhs_of(p, 0, 1, aux, int(p[H.LEG + LAW]), angle, rate, ref, ref_x, ref_z, x, z, vx, vz)


@njit(**KERNEL)
def hopper_rhs_call(p, aux, t, s0, s1, s2, s3, s4):
    """:func:`hopper_rhs` as a function callable from Python (the SIMD lanes' test and
    benchmark take f at a state with it; the compiled steps inline :func:`hopper_rhs`)."""
    return hopper_rhs(p, aux, t, s0, s1, s2, s3, s4)
