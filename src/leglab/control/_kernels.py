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
    swing's end in flight, the sweep's or the replayed table's end in stance.  The
    integrator lands a step on it instead of resolving it by rejected steps."""
    if p[H.PHASE] == H.FLIGHT:
        return p[H.T_SWING] if p[H.T_SWING] > 0.0 and p[H.IDEAL_SWING] == 0.0 else -1.0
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


@njit(**ALLOCATING)
def workspace():
    """A fresh driver workspace for the hopper's phases."""
    return driver.workspace(N, N_EVENTS)


# ---------------------------------------------------------------------------------------
# The driver's model functions for the hopper's phases

@implements(driver.derivative, HopperPhase)
def _derivative(model, t, y, K, stage):
    d = hopper_rhs(model.p, model.aux, t, y[0], y[1], y[2], y[3], y[4])
    for k in range(N):
        K[stage, k] = d[k]


# A function of its own (with the right-hand side inlined into its 13 stages), not inlined
# into the driver's loop: inlined, numba typed the whole step again there, and the first
# hopper run compiled for 110 s instead of about 60, for a loop 0-2 % faster.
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


#: after the swing the flight's leg is a damped oscillator about α0 (see :func:`settled_flight`),
#: whose events are looked for at this spacing, × 1/ω0 (and at most SETTLED_SCAN_TIME
#: sqrt(L_td/g)): 25 looks per period, as many as the integrator's steps there took
SETTLED_SCAN = 0.25
SETTLED_SCAN_TIME = 0.05
#: ωd² τ² below this takes C and S from their series (critical damping and its neighbourhood,
#: where neither the circular nor the hyperbolic form is accurate): its first left-out term is
#: then below 1e-18
SERIES_BELOW = 0.1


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
def settled_flight(p, aux, t1, theta1, rate1, armed, t_max, sample_dt, buf_t, buf_y, n_samples, ws):
    """The flight after the swing, from ``t1`` (the leg at ``theta1``, ``rate1``) to its
    first event or ``t_max``, in closed form.

    Past the swing the motor holds α0 at rest and the leg has its touchdown length, so
    ``I θ'' = k_rot (α0 - θ) - d_rot θ'`` with a constant ``I = m_leg L_td² / 3`` (both dampers
    alike: the motor's rate is 0): a damped oscillator, ``β = d_rot / (2 I)``, ``ω0² = k_rot / I``.
    The events (:func:`events`) are looked for every :data:`SETTLED_SCAN` / ω0, each crossing
    between two looks located by the Illinois method; touchdown counts once armed, as the
    driver has it (``armed``: its state at ``t1``).  The samples continue the driver's, every
    ``sample_dt`` from the flight's start, and the event's state ends them.  Returns the
    driver's ``(code, t_end, n_samples)``, the state at the end in ``ws.y_end``.
    """
    g = ws.scratch
    inertia = p[H.LEG_MASS] * p[H.L_TD] * p[H.L_TD] / 3.0
    beta = 0.5 * p[H.D_ROT] / inertia
    w02 = p[H.K_ROT] / inertia
    wd2 = w02 - beta * beta
    alpha = p[H.ALPHA]
    phi1 = theta1 - alpha
    scan = SETTLED_SCAN_TIME * math.sqrt(p[H.L_TD] / p[H.G])
    if w02 > 0.0:
        scan = min(scan, SETTLED_SCAN / math.sqrt(w02))
    cap = buf_t.shape[0]
    width = min(buf_y.shape[1], H.STATE_SIZE)
    sample = sample_dt > 0.0
    # g_old: the event values at the last look
    events(p, aux, t1, theta1, rate1, 0.0, 0.0, g)
    g0_old, g1_old = g[0], g[1]
    if not armed:
        armed = touchdown_armed(p, g0_old)
    code = driver.TIMEOUT
    theta, rate = theta1, rate1
    tau_a = 0.0
    t_end = t_max
    while True:
        tau_b = tau_a + scan
        last = t1 + tau_b >= t_max
        if last:
            tau_b = t_max - t1
        theta, rate = settled_leg(beta, wd2, alpha, phi1, rate1, tau_b)
        events(p, aux, t1 + tau_b, theta, rate, 0.0, 0.0, g)
        g0, g1 = g[0], g[1]
        first = -1
        s_first = 2.0
        for which in range(2):  # (touchdown before the ground in a tie, as the driver orders them)
            ga, gb = (g0_old, g0) if which == 0 else (g1_old, g1)
            if not driver.crosses(False, which == 0, armed, ga, gb):
                continue
            s = _settled_root(p, aux, beta, wd2, alpha, phi1, rate1, t1, tau_a, tau_b, which, ga, gb, g)
            if s < s_first:
                s_first, first = s, which
        t_b = t1 + tau_b
        if first >= 0:
            code = first
            tau_end = tau_a + s_first * (tau_b - tau_a)
            t_end = t1 + tau_end
        if sample:
            t_stop = t_end if first >= 0 else t_b
            t_next = n_samples * sample_dt
            while t_next < t_stop and n_samples < cap - 1:
                th, th_rate = settled_leg(beta, wd2, alpha, phi1, rate1, t_next - t1)
                buf_t[n_samples] = t_next
                _put_flight_state(buf_y, n_samples, width, th, th_rate)
                n_samples += 1
                t_next = n_samples * sample_dt
        if first >= 0:
            theta, rate = settled_leg(beta, wd2, alpha, phi1, rate1, tau_end)
            if sample and n_samples < cap:
                buf_t[n_samples] = t_end
                _put_flight_state(buf_y, n_samples, width, theta, rate)
                n_samples += 1
            break
        if last:
            t_end = t_max
            break
        armed = armed or touchdown_armed(p, g0)
        g0_old, g1_old = g0, g1
        tau_a = tau_b
    y_end = ws.y_end
    y_end[0], y_end[1] = theta, rate
    for q in range(2, H.STATE_SIZE):
        y_end[q] = 0.0
    return code, t_end, n_samples


@njit(cache=True, error_model="numpy", inline="always")
def _put_flight_state(buf_y, i, width, theta, rate):
    """Row ``i`` of a flight's samples: the leg's angle and rate, the rest of the state zero."""
    for q in range(width):
        buf_y[i, q] = theta if q == 0 else (rate if q == 1 else 0.0)


@njit(**KERNEL)
def _settled_root(p, aux, beta, wd2, alpha, phi1, rate1, t1, tau_a, tau_b, which, ga, gb, scratch):
    """Where event ``which`` crosses zero between the looks at ``tau_a`` and ``tau_b`` (values
    ``ga``, ``gb``): its fraction of the interval, by the Illinois method to 4e-16 of it (the
    driver's resolution of a step); ``scratch`` takes the event values."""
    if gb == 0.0:
        return 1.0
    a, b, side = 0.0, 1.0, 0
    for _ in range(200):
        c = illinois_guess(a, b, ga, gb)
        tau = tau_a + c * (tau_b - tau_a)
        theta, rate = settled_leg(beta, wd2, alpha, phi1, rate1, tau)
        events(p, aux, t1 + tau, theta, rate, 0.0, 0.0, scratch)
        gc = scratch[which]
        if gc == 0.0:
            return c
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, gc)
        if b - a < 4e-16:
            break
    return b


@njit(**KERNEL)
def integrate_phase(p, aux, y0, t_max, rtol, atol, sample_dt, buf_t, buf_y, ws):
    """Integrate a flight (``p[PHASE] = 0``) or a stance from ``y0``:
    :func:`leglab.engine.driver.integrate` of the :class:`HopperPhase`; a flight's part
    after the swing in closed form (:func:`settled_flight`).

    Returns ``(outcome, t_end, n_samples)``, the state at the end in the
    workspace's ``y_end``; with ``sample_dt > 0`` the
    state is written every ``sample_dt`` into ``buf_t``/``buf_y`` (start and
    event included).  (Its arguments are flat: the Python step loop calls it per phase,
    and numba's dispatcher types a tuple argument in Python, about 1 µs each.)
    """
    model = HopperPhase(p, aux, ws.scratch)
    samples = driver.Samples(sample_dt, buf_t, buf_y)
    if p[H.PHASE] == H.FLIGHT and p[H.IDEAL_SWING] == 0.0:
        ts = p[H.T_SWING]
        if ts > 0.0:  # the swing integrated, to its end
            code, t_end, n_samples = driver.integrate(model, y0, min(ts, t_max), rtol, atol, samples, ws)
            if code != TIMEOUT or t_end >= t_max:
                return _flight_outcome(code), t_end, n_samples
            code, t_end, n_samples = settled_flight(p, aux, t_end, ws.y_end[0], ws.y_end[1],
                                                    ws.scalars[driver.S_ARMED] != 0.0, t_max, sample_dt,
                                                    buf_t, buf_y, n_samples, ws)
        else:  # (from the start apex: no swing, and no integrator steps to count)
            ws.scalars[driver.S_N_STEPS] = 0.0
            ws.scalars[driver.S_N_REJECTED] = 0.0
            n_samples = 0
            if sample_dt > 0.0 and buf_t.shape[0] > 0:
                buf_t[0] = 0.0
                _put_flight_state(buf_y, 0, min(buf_y.shape[1], H.STATE_SIZE), y0[0], y0[1])
                n_samples = 1
            code, t_end, n_samples = settled_flight(p, aux, 0.0, y0[0], y0[1], False, t_max, sample_dt,
                                                    buf_t, buf_y, n_samples, ws)
        return _flight_outcome(code), t_end, n_samples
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
