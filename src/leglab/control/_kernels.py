"""The controlled hopper's flight and stance, as models of the integrator driver.

:class:`HopperPhase` ``(p, aux, scratch)`` is one phase of the hopper (``p[PHASE]``:
flight or stance), time-dependent through its motor's commands, with its own events;
this module gives the driver (:mod:`leglab.engine.driver`) its model functions, and
:func:`integrate_phase` integrates one phase.  The step logic (controller, predictions,
swing planning) lives in :mod:`leglab.control.hopper` and :mod:`leglab.control._loop`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL
from ..engine import driver
from ..engine._roots import illinois_guess, illinois_update
from ..engine.driver import implements
from . import _dop853_hopper as rk
from . import _layout as H
from ._dynamics import flight_length, hopper_rhs, motor, terrain_height

# outcomes
TOUCHDOWN = 0
LIFTOFF = 1
GROUND = 2
REVERSAL = 3
LEG_LIMIT = 4
TIMEOUT = driver.TIMEOUT
STEP_FAILED = driver.STEP_FAILED
N_EVENTS = 4
N = H.STATE_SIZE
#: touchdown counts once the foot has cleared the ground by this much (× L_td): a foot that
#: leaves the ground only to rounding (a lift-off at the touchdown length with the foot moving
#: down) would otherwise touch down at once, step after step, in flights of no duration
CLEARANCE = 1e-6


@njit(cache=True, error_model="numpy", inline="always")
def touchdown_armed(p, g0):
    """Whether a flight's touchdown may count, from the foot's clearance ``g0``: once the foot
    has left the ground by :data:`CLEARANCE` × L_td."""
    return g0 > CLEARANCE * p[H.L_TD]


@njit(**KERNEL)
def flight_com(p, t):
    """Ballistic COM at time t of the flight."""
    return (p[H.X0] + p[H.VX0] * t, p[H.Z0] + p[H.VZ0] * t - 0.5 * p[H.G] * t * t)


@njit(**KERNEL)
def flight_leg_angle(p, aux, t, theta_state):
    """The leg's angle in flight: the motor's with an ideal swing, else the state's."""
    return motor(p, aux, t)[0] if p[H.IDEAL_SWING] != 0.0 else theta_state


@njit(**KERNEL)
def commands_at(p, aux, t, angle, rate):
    """The motor's commanded angle and rate at the times ``t`` of the phase, into ``angle``
    and ``rate`` (the Python loop's record: one call per phase, not one per sample)."""
    for i in range(t.shape[0]):
        angle[i], rate[i] = motor(p, aux, t[i])


@njit(**KERNEL)
def flight_legs_at(p, aux, t, theta_state, angle, length):
    """The leg's angle (:func:`flight_leg_angle`, from the state's ``theta_state``) and
    length at the times ``t`` of the flight, into ``angle`` and ``length``."""
    for i in range(t.shape[0]):
        angle[i] = flight_leg_angle(p, aux, t[i], theta_state[i])
        length[i] = flight_length(p, t[i])


@njit(**KERNEL)
def events(p, aux, t, s0, s1, s2, s3, g):
    """Event functions of the phase (each crossing downward through zero, lift-off upward)."""
    if p[H.PHASE] == H.FLIGHT:
        x, z = flight_com(p, t)
        theta = flight_leg_angle(p, aux, t, s0)
        length = flight_length(p, t)
        foot_x = x + length * math.cos(theta)
        g[0] = z - length * math.sin(theta) - terrain_height(p, aux, foot_x)  # foot clearance
        g[1] = z - terrain_height(p, aux, x)  # COM above ground
        g[2] = 1.0
        g[3] = 1.0
    else:
        length = math.sqrt(s0 * s0 + s1 * s1)
        g[0] = length - p[H.L_LO]
        g[1] = p[H.Z_FOOT] + s1 - terrain_height(p, aux, p[H.X_FOOT] + s0)
        g[2] = s2
        g[3] = length - p[H.MIN_LENGTH]


@njit(**KERNEL)
def breakpoint(p, aux):
    """Where the phase's commands have a kink (s from the phase's start; -1 for none): the
    sweep's or the replayed table's end in stance.  The integrator lands a step on it
    instead of resolving it by rejected steps.  (The integrator's flights are ideal swings,
    without one: the others are :func:`flight`'s.)"""
    if p[H.PHASE] == H.FLIGHT:
        return -1.0
    if p[H.STANCE_MOTOR] == H.SWEEP:
        return p[H.T_STANCE]
    if p[H.STANCE_MOTOR] == H.REPLAY:
        return aux[int(p[H.REPLAY_AT]) + int(p[H.REPLAY_N]) - 1]
    return -1.0


class HopperPhase(NamedTuple):
    """One phase of the hopper: its packed row ``p`` (the phase in ``p[PHASE]``), its tables
    ``aux`` and a scratch array for the event search (N_EVENTS)."""

    p: np.ndarray
    aux: np.ndarray
    scratch: np.ndarray


# ---------------------------------------------------------------------------------------
# The driver's model functions for the hopper's phases

@implements(driver.derivative, HopperPhase)
def _derivative(model, t, y, K, stage):
    d = hopper_rhs(model.p, model.aux, t, y[0], y[1], y[2], y[3], y[4])
    for k in range(N):
        K[stage, k] = d[k]


# A function of its own (with the right-hand side inlined into its 13 stages), not inlined
# into the driver's loop: inlined, numba types the whole step again there, which nearly
# doubles the hopper's first compile for no measurable gain in its loop.
@implements(driver.rk_step, HopperPhase)
def _rk_step(model, t, y, h, K, y_new):
    rk.rk_step(model.p, model.aux, t, y, h, K, y_new)


@implements(driver.error_norm, HopperPhase, inline="always")
def _error_norm(model, K, h, y, y_new, rtol, atol):
    return rk.error_norm(K, h, y, y_new, rtol, atol)


@implements(driver.dense_coefficients, HopperPhase)
def _dense_coefficients(model, t, h, y, y_new, K, F):
    rk.dense_coefficients(model.p, model.aux, t, h, y, y_new, K, F)


@implements(driver.n_events, HopperPhase, inline="always")
def _n_events(model):
    return N_EVENTS


@implements(driver.event_order, HopperPhase, inline="always")
def _event_order(model, k):
    return k


@implements(driver.event_values, HopperPhase)
def _event_values(model, t, y, K, stage, g):
    events(model.p, model.aux, t, y[0], y[1], y[2], y[3], g)


@implements(driver.event_at, HopperPhase)
def _event_at(model, step, s, which):
    g = model.scratch
    F, y_old = step.F, step.y
    events(model.p, model.aux, step.t + s * step.h, driver.dense_component(F, y_old, s, 0),
           driver.dense_component(F, y_old, s, 1), driver.dense_component(F, y_old, s, 2),
           driver.dense_component(F, y_old, s, 3), g)
    return g[which]


@implements(driver.event_slope_at, HopperPhase)
def _event_slope_at(model, step, s, which):
    return math.nan, math.nan  # no slopes: the Illinois method (has_slope)


@implements(driver.has_slope, HopperPhase, inline="always")
def _has_slope(model, which):
    return False


@implements(driver.zero_is_root, HopperPhase, inline="always")
def _zero_is_root(model, which):
    return True


@implements(driver.rises, HopperPhase, inline="always")
def _rises(model, which):
    return which == 0 and model.p[H.PHASE] != H.FLIGHT  # lift-off rises, the rest fall


@implements(driver.arm, HopperPhase, inline="always")
def _arm(model, armed, g0):
    """Flight: touchdown counts once the foot has left the ground; stance: lift-off once
    the leg has compressed."""
    if armed:
        return True
    if model.p[H.PHASE] == H.FLIGHT:
        return touchdown_armed(model.p, g0)
    return g0 < 0.0


@implements(driver.breakpoint_of, HopperPhase, inline="always")
def _breakpoint_of(model):
    return breakpoint(model.p, model.aux)


@implements(driver.locate_event, HopperPhase)
def _locate_event(model, step, which, g0, g1, first, s_first):
    return driver.locate(model, step, which, g0, g1), False


#: after the swing the flight's leg is a damped oscillator about α0 (see :func:`flight`),
#: whose events are looked for at this spacing, × 1/ω0 (and at most SETTLED_SCAN_TIME
#: sqrt(L_td/g)): 25 looks per period, as many as the integrator's steps there took
SETTLED_SCAN = 0.25
SETTLED_SCAN_TIME = 0.05
#: ωd² τ² below this takes C and S from their series (critical damping and its neighbourhood,
#: where neither the circular nor the hyperbolic form is accurate): its first left-out term is
#: then below 1e-18
SERIES_BELOW = 0.1
#: the swing's Taylor series (:func:`swing_series`): its order, and the local error each of its
#: steps is held to, × max(1, |θ|) rad (the step size by Jorba & Zou's rule from the last two
#: coefficients, at most SWING_REACH × the distance to the nearest pole of 1/L(t)²)
SWING_ORDER = 20
SWING_EPS = 1e-15
SWING_REACH = 0.5
# the hopper's scratch (the workspace's): the event values, then the swing's series: the leg
# angle's coefficients, the inertia's, those of I θ'', and two tables of the inertia's
SC_C = N_EVENTS
SC_I = SC_C + SWING_ORDER + 1
SC_D = SC_I + SWING_ORDER + 1
SC_A = SC_D + SWING_ORDER + 1
SC_B = SC_A + SWING_ORDER + 1
N_SCRATCH = SC_B + SWING_ORDER + 1


@njit(**ALLOCATING)
def workspace():
    """A fresh driver workspace for the hopper's phases (its scratch holds the swing's series)."""
    return driver.workspace_with_scratch(N, N_EVENTS, N_SCRATCH)


@njit(cache=True, error_model="numpy", inline="always")
def damped_basis(beta, wd2, tau):
    """``(e^{-βτ} C(τ), e^{-βτ} S(τ))`` of ``φ'' + 2β φ' + ω0² φ = 0`` with ``ωd² = ω0² - β²``:
    ``C = cos(ωd τ)``, ``S = sin(ωd τ)/ωd`` (cosh and sinh of ``sqrt(-ωd²) τ`` where
    ``ωd² < 0``, their series near ``ωd² τ² = 0``), so that ``φ(τ) = e^{-βτ} (φ0 C + (φ0' + β φ0)
    S)``.  The overdamped products are sums of exponentials, which stay finite for any τ."""
    x = wd2 * tau * tau
    if abs(x) < SERIES_BELOW:
        c = 1.0 + x * (-1.0 / 2 + x * (1.0 / 24 + x * (-1.0 / 720 + x * (1.0 / 40320 + x * (
            -1.0 / 3628800 + x * (1.0 / 479001600 + x * (-1.0 / 87178291200)))))))
        s = tau * (1.0 + x * (-1.0 / 6 + x * (1.0 / 120 + x * (-1.0 / 5040 + x * (1.0 / 362880 + x * (
            -1.0 / 39916800 + x * (1.0 / 6227020800 + x * (-1.0 / 1307674368000))))))))
        e = math.exp(-beta * tau)
        return e * c, e * s
    if x > 0.0:
        w = math.sqrt(wd2)
        e = math.exp(-beta * tau)
        return e * math.cos(w * tau), e * math.sin(w * tau) / w
    mu = math.sqrt(-wd2)
    slow = math.exp((mu - beta) * tau)  # (mu < beta: both decay)
    fast = math.exp(-(mu + beta) * tau)
    return 0.5 * (slow + fast), 0.5 * (slow - fast) / mu


@njit(**KERNEL)
def settled_leg(beta, wd2, alpha, phi0, rate0, tau):
    """The leg's angle and rate ``τ`` after the swing's end, from ``θ = α + φ0`` and ``rate0``
    there (:func:`damped_basis`)."""
    ec, es = damped_basis(beta, wd2, tau)
    b = rate0 + beta * phi0
    return alpha + phi0 * ec + b * es, rate0 * ec - (beta * b + wd2 * phi0) * es


@njit(**KERNEL)
def swing_tables(p, sc):
    """The swing's constant parts of the inertia's Taylor coefficients, into the scratch ``sc``:
    with ``I = m_leg L² / 3``, ``L = L_td - L_ret sin(ωt)``, ``ω = π / T_swing``,
    ``I = m_leg / 3 (L_td² - 2 L_td L_ret sin(ωt) + L_ret² (1 - cos(2ωt)) / 2)``: its n-th
    coefficient about any time is ``A_n`` × a derivative of sin(ωt) plus ``B_n`` × one of
    cos(2ωt), ``A_n = -2 m_leg/3 L_td L_ret ω^n / n!``, ``B_n = -m_leg/6 L_ret² (2ω)^n / n!``."""
    m3 = p[H.LEG_MASS] / 3.0
    w = math.pi / p[H.T_SWING]
    a = -2.0 * m3 * p[H.L_TD] * p[H.L_RET]
    b = -0.5 * m3 * p[H.L_RET] * p[H.L_RET]
    for n in range(1, SWING_ORDER + 1):
        a *= w / n
        b *= 2.0 * w / n
        sc[SC_A + n] = a
        sc[SC_B + n] = b


@njit(**KERNEL)
def swing_series(p, sc, t, theta, rate):
    """The Taylor coefficients, to order :data:`SWING_ORDER`, of the swinging leg's angle about
    ``t`` (the leg at ``theta``, ``rate``), into ``sc[SC_C:]`` (:func:`swing_tables` first).

    The swing's equation is linear in the leg: ``I(t) θ'' = k_rot (ψ - θ) + d_rot (ψ' - θ')``
    (relative damper; ``- d_rot θ'`` for eq. 3.1.8 as printed), the motor's ``ψ`` linear in t.
    With ``D_n = (n + 2)(n + 1) θ_{n+2}``, the coefficients of θ'', the n-th coefficient of the
    equation solves for the next: ``I_0 D_n = r_n - Σ_{j=1..n} I_j D_{n-j}``, ``r_n`` the
    right-hand side's (``k_rot ψ_n + d_rot (n + 1) ψ_{n+1} - k_rot θ_n - d_rot (n + 1) θ_{n+1}``)."""
    ts = p[H.T_SWING]
    w = math.pi / ts
    S = math.sin(w * t)
    C = math.cos(w * t)
    C2 = C * C - S * S
    S2 = 2.0 * S * C
    length = p[H.L_TD] - p[H.L_RET] * S
    sc[SC_I] = p[H.LEG_MASS] * length * length / 3.0
    for n in range(1, SWING_ORDER + 1):  # (the n-th derivatives of sin and cos, over n!)
        r = n & 3
        if r == 1:
            sc[SC_I + n] = sc[SC_A + n] * C - sc[SC_B + n] * S2
        elif r == 2:
            sc[SC_I + n] = -sc[SC_A + n] * S - sc[SC_B + n] * C2
        elif r == 3:
            sc[SC_I + n] = -sc[SC_A + n] * C + sc[SC_B + n] * S2
        else:
            sc[SC_I + n] = sc[SC_A + n] * S + sc[SC_B + n] * C2
    a0 = p[H.ALPHA]
    slope = -(math.pi - 2.0 * a0) / ts
    kr = p[H.K_ROT]
    dr = p[H.D_ROT]
    r0 = kr * (a0 + (math.pi - 2.0 * a0) * (1.0 - t / ts))
    if p[H.DAMPER] == H.DAMPER_RELATIVE:
        r0 += dr * slope
    r1 = kr * slope
    sc[SC_C] = theta
    sc[SC_C + 1] = rate
    inv = 1.0 / sc[SC_I]
    for n in range(SWING_ORDER - 1):
        acc = -kr * sc[SC_C + n] - dr * (n + 1) * sc[SC_C + n + 1]
        if n == 0:
            acc += r0
        elif n == 1:
            acc += r1
        # the sum in four parts, each every fourth term (their additions overlap), the newest
        # term (j = 1) last: the older ones add up while it is computed
        s0 = s1 = s2 = s3 = 0.0
        j = n
        while j >= 4:
            s0 += sc[SC_I + j] * sc[SC_D + n - j]
            s1 += sc[SC_I + j - 1] * sc[SC_D + n - j + 1]
            s2 += sc[SC_I + j - 2] * sc[SC_D + n - j + 2]
            s3 += sc[SC_I + j - 3] * sc[SC_D + n - j + 3]
            j -= 4
        while j >= 1:
            s0 += sc[SC_I + j] * sc[SC_D + n - j]
            j -= 1
        d = (acc - ((s0 + s1) + (s2 + s3))) * inv
        sc[SC_D + n] = d
        sc[SC_C + n + 2] = d / ((n + 2) * (n + 1))


@njit(cache=True, error_model="numpy", inline="always")
def swing_step(sc, theta):
    """The series' step size, by Jorba & Zou's rule: its last two terms at most the local
    error :data:`SWING_EPS` × max(1, |θ|) (infinite where both coefficients vanish, zero where
    they are not finite)."""
    e = SWING_EPS * max(1.0, abs(theta))
    a = abs(sc[SC_C + SWING_ORDER - 1])
    b = abs(sc[SC_C + SWING_ORDER])
    if not (a < math.inf and b < math.inf):  # (overflowed, or NaN)
        return 0.0
    h = math.inf
    if a > 0.0:
        h = (e / a) ** (1.0 / (SWING_ORDER - 1))
    if b > 0.0:
        h = min(h, (e / b) ** (1.0 / SWING_ORDER))
    return h


@njit(cache=True, error_model="numpy", inline="always")
def series_leg(sc, tau):
    """The leg's angle and rate ``τ`` into the swing's series step (Horner)."""
    theta = sc[SC_C + SWING_ORDER]
    rate = SWING_ORDER * sc[SC_C + SWING_ORDER]
    for n in range(SWING_ORDER - 1, 0, -1):
        theta = theta * tau + sc[SC_C + n]
        rate = rate * tau + n * sc[SC_C + n]
    return theta * tau + sc[SC_C], rate


@njit(cache=True, error_model="numpy", inline="always")
def flight_leg(swinging, sc, settled, tau):
    """The flight's leg ``τ`` into the current piece: the swing's series step, or the closed
    form after the swing (``settled``: β, ωd², α0 and the leg's offset and rate at the swing's
    end)."""
    if swinging:
        return series_leg(sc, tau)
    beta, wd2, alpha, phi1, rate1 = settled
    return settled_leg(beta, wd2, alpha, phi1, rate1, tau)


@njit(**KERNEL)
def flight(p, aux, theta0, rate0, t_max, sample_dt, buf_t, buf_y, ws):
    """A flight (not an ideal swing) from its start, the leg at ``theta0``, ``rate0``, to its
    first event or ``t_max``.

    The swing by its Taylor series (:func:`swing_series`), step by step; past the swing the
    motor holds α0 at rest and the leg has its touchdown length, so ``I θ'' = k_rot (α0 - θ) -
    d_rot θ'`` with a constant ``I = m_leg L_td² / 3`` (both dampers alike: the motor's rate is
    0), a damped oscillator (``β = d_rot / (2 I)``, ``ω0² = k_rot / I``) taken in closed form
    (:func:`settled_leg`) and looked at every :data:`SETTLED_SCAN` / ω0.  A series step below
    1e-14 of the swing (its coefficients overflowed) ends the flight as a failed step.  The events
    (:func:`events`) are looked for at each step's end and each look; a crossing between two is
    located by the Illinois method; touchdown counts once armed, as the driver has it.  With
    ``sample_dt > 0`` the leg is written every ``sample_dt`` into ``buf_t``/``buf_y`` (the start
    and the event included).  Returns ``(code, t_end, n_samples)`` in the driver's codes
    (the event's index, TIMEOUT or STEP_FAILED), the state at the end in ``ws.y_end``; the series' steps
    are the driver's step count (none rejected).
    """
    sc = ws.scratch
    ts = p[H.T_SWING]
    swinging = ts > 0.0
    t_swing = min(ts, t_max) if swinging else 0.0
    reach = math.inf
    if swinging:
        swing_tables(p, sc)
        ratio = p[H.L_TD] / p[H.L_RET] if p[H.L_RET] > 0.0 else math.inf
        if ratio > 1.0:  # (1/L² has its poles where sin(ωt) = L_td/L_ret: acosh of it over ω off the axis)
            reach = SWING_REACH * math.acosh(ratio) * ts / math.pi
    inertia = p[H.LEG_MASS] * p[H.L_TD] * p[H.L_TD] / 3.0
    beta = 0.5 * p[H.D_ROT] / inertia
    w02 = p[H.K_ROT] / inertia
    wd2 = w02 - beta * beta
    alpha = p[H.ALPHA]
    scan = SETTLED_SCAN_TIME * math.sqrt(p[H.L_TD] / p[H.G])
    if w02 > 0.0:
        scan = min(scan, SETTLED_SCAN / math.sqrt(w02))
    settled = (beta, wd2, alpha, theta0 - alpha, rate0)
    cap = buf_t.shape[0]
    width = min(buf_y.shape[1], H.STATE_SIZE)
    sample = sample_dt > 0.0
    n_samples = 0
    if sample and cap > 0:
        buf_t[0] = 0.0
        _put_flight_state(buf_y, 0, width, theta0, rate0)
        n_samples = 1
    events(p, aux, 0.0, theta0, rate0, 0.0, 0.0, sc)
    g0_old, g1_old = sc[0], sc[1]
    armed = touchdown_armed(p, g0_old)
    code = driver.TIMEOUT
    theta, rate = theta0, rate0
    t_ref = 0.0  # the current piece's origin: the series step's start, or the swing's end
    tau_a = 0.0  # the last look, from t_ref
    t_end = t_max
    steps = 0
    looks = 0
    while True:
        looks += 1
        if looks > driver.STEP_BUDGET:  # (a leg so light its scan never ends: a failed step)
            code = driver.STEP_FAILED
            t_end = t_ref
            break
        if swinging:
            swing_series(p, sc, t_ref, theta, rate)
            steps += 1
            tau_b = min(swing_step(sc, theta), reach)
            if not tau_b >= 1e-14 * t_swing:  # (the step underflowed, or the coefficients are not
                code = driver.STEP_FAILED     # finite: the driver's rule, a failed step)
                t_end = t_ref
                break
            last = t_ref + tau_b >= t_swing
            if last:
                tau_b = t_swing - t_ref
        else:
            tau_b = tau_a + scan
            last = t_ref + tau_b >= t_max
            if last:
                tau_b = t_max - t_ref
        theta, rate = flight_leg(swinging, sc, settled, tau_b)
        t_b = t_ref + tau_b
        events(p, aux, t_b, theta, rate, 0.0, 0.0, sc)
        g0, g1 = sc[0], sc[1]
        first = -1
        s_first = 2.0
        for which in range(2):  # (touchdown before the ground in a tie, as the driver orders them)
            ga, gb = (g0_old, g0) if which == 0 else (g1_old, g1)
            if not driver.crosses(False, which == 0, armed, ga, gb):
                continue
            s = _flight_root(p, aux, swinging, sc, settled, t_ref, tau_a, tau_b, which, ga, gb)
            if s < s_first:
                s_first, first = s, which
        if first >= 0:
            code = first
            tau_end = tau_a + s_first * (tau_b - tau_a)
            t_end = t_ref + tau_end
        if sample:
            t_stop = t_end if first >= 0 else t_b
            t_next = n_samples * sample_dt
            while t_next < t_stop and n_samples < cap - 1:
                th, th_rate = flight_leg(swinging, sc, settled, t_next - t_ref)
                buf_t[n_samples] = t_next
                _put_flight_state(buf_y, n_samples, width, th, th_rate)
                n_samples += 1
                t_next = n_samples * sample_dt
        if first >= 0:
            theta, rate = flight_leg(swinging, sc, settled, tau_end)
            if sample and n_samples < cap:
                buf_t[n_samples] = t_end
                _put_flight_state(buf_y, n_samples, width, theta, rate)
                n_samples += 1
            break
        armed = armed or touchdown_armed(p, g0)
        g0_old, g1_old = g0, g1
        if last and (not swinging or t_swing >= t_max):
            t_end = t_max
            break
        if swinging:
            t_ref = t_swing if last else t_b
            tau_a = 0.0
            if last:  # the swing's end: the closed form from here on
                swinging = False
                settled = (beta, wd2, alpha, theta - alpha, rate)
        else:
            tau_a = tau_b
    y_end = ws.y_end
    y_end[0], y_end[1] = theta, rate
    for q in range(2, H.STATE_SIZE):
        y_end[q] = 0.0
    ws.scalars[driver.S_N_STEPS] = steps
    ws.scalars[driver.S_N_REJECTED] = 0.0
    return code, t_end, n_samples


@njit(cache=True, error_model="numpy", inline="always")
def _put_flight_state(buf_y, i, width, theta, rate):
    """Row ``i`` of a flight's samples: the leg's angle and rate, the rest of the state zero."""
    for q in range(width):
        buf_y[i, q] = theta if q == 0 else (rate if q == 1 else 0.0)


@njit(**KERNEL)
def _flight_root(p, aux, swinging, sc, settled, t_ref, tau_a, tau_b, which, ga, gb):
    """Where event ``which`` crosses zero between the looks at ``tau_a`` and ``tau_b`` into the
    flight's current piece (values ``ga``, ``gb``; :func:`flight_leg`): its fraction of the
    interval, by the Illinois method to 4e-16 of it (the driver's resolution of a step); the
    scratch ``sc`` takes the event values."""
    if gb == 0.0:
        return 1.0
    a, b, side = 0.0, 1.0, 0
    for _ in range(200):
        c = illinois_guess(a, b, ga, gb)
        tau = tau_a + c * (tau_b - tau_a)
        theta, rate = flight_leg(swinging, sc, settled, tau)
        events(p, aux, t_ref + tau, theta, rate, 0.0, 0.0, sc)
        gc = sc[which]
        if gc == 0.0:
            return c
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, gc)
        if b - a < 4e-16:
            break
    return b


@njit(**KERNEL)
def integrate_phase(p, aux, y0, t_max, rtol, atol, sample_dt, buf_t, buf_y, ws):
    """Integrate a flight (``p[PHASE] = 0``) or a stance from ``y0``:
    :func:`leglab.engine.driver.integrate` of the :class:`HopperPhase`; a flight whose leg
    swings by :func:`flight` (its swing by a Taylor series, the rest in closed form).

    Returns ``(outcome, t_end, n_samples)``, the state at the end in the
    workspace's ``y_end``; with ``sample_dt > 0`` the
    state is written every ``sample_dt`` into ``buf_t``/``buf_y`` (start and
    event included).  (Its arguments are flat: the Python step loop calls it per phase,
    and numba's dispatcher types a tuple argument in Python, which costs more than flat ones.)
    """
    if p[H.PHASE] == H.FLIGHT and p[H.IDEAL_SWING] == 0.0:
        code, t_end, n_samples = flight(p, aux, y0[0], y0[1], t_max, sample_dt, buf_t, buf_y, ws)
        return _flight_outcome(code), t_end, n_samples
    model = HopperPhase(p, aux, ws.scratch)
    samples = driver.Samples(sample_dt, buf_t, buf_y)
    code, t_end, n_samples = driver.integrate(model, y0, t_max, rtol, atol, samples, ws)
    if code == TIMEOUT or code == STEP_FAILED:
        return code, t_end, n_samples
    if p[H.PHASE] == H.FLIGHT:
        return _flight_outcome(code), t_end, n_samples
    return (LIFTOFF, GROUND, REVERSAL, LEG_LIMIT)[code], t_end, n_samples


@njit(cache=True, error_model="numpy", inline="always")
def _flight_outcome(code):
    """A flight's outcome from the driver's code."""
    if code == TIMEOUT or code == STEP_FAILED:
        return code
    return TOUCHDOWN if code == 0 else GROUND
