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
        return g0 > CLEARANCE * model.p[H.L_TD]
    return g0 < 0.0


@implements(driver.breakpoint_of, HopperPhase, inline="always")
def _breakpoint_of(model):
    return breakpoint(model.p, model.aux)


@implements(driver.locate_event, HopperPhase)
def _locate_event(model, step, which, g0, g1, first, s_first):
    return driver.locate(model, step, which, g0, g1), False


@njit(**KERNEL)
def integrate_phase(p, aux, y0, t_max, rtol, atol, sample_dt, buf_t, buf_y, ws):
    """Integrate a flight (``p[PHASE] = 0``) or a stance from ``y0``:
    :func:`leglab.engine.driver.integrate` of the :class:`HopperPhase`.

    Returns ``(outcome, t_end, n_samples)``, the state at the end in the
    workspace's ``y_end``; with ``sample_dt > 0`` the
    state is written every ``sample_dt`` into ``buf_t``/``buf_y`` (start and
    event included).  (Its arguments are flat: the Python step loop calls it per phase,
    and numba's dispatcher types a tuple argument in Python, about 1 µs each.)
    """
    code, t_end, n_samples = driver.integrate(HopperPhase(p, aux, ws.scratch), y0, t_max, rtol,
                                              atol, driver.Samples(sample_dt, buf_t, buf_y), ws)
    if code == TIMEOUT or code == STEP_FAILED:
        return code, t_end, n_samples
    if p[H.PHASE] == H.FLIGHT:
        return (TOUCHDOWN if code == 0 else GROUND), t_end, n_samples
    return (LIFTOFF, GROUND, REVERSAL, LEG_LIMIT)[code], t_end, n_samples
