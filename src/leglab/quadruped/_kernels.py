"""The bounding quadruped on the integrator driver: its stances as driver models, its
flights in closed form, and the section map (apex to apex) batched on the threads.

:class:`QuadrupedStance` ``(p, aux, scratch)`` is a stance phase (one or both legs standing,
``p[IN_F]``, ``p[IN_H]``); the driver (:mod:`leglab.engine.driver`) integrates it with the
DOP853 step generated for its six states (``_dop853_quadruped``) to its first event:

0. the flying leg's touchdown (its foot reaches the ground moving down; armed once the foot
   has cleared the ground), in single stance only;
1. and 2. the front's and the hind's lift-off: its length reaches the lift-off length, or
   its force reaches zero (contact is unilateral), whichever first;
3. a fall: a hip or the COM at the ground, or the pitch at its limit;
4. a standing leg at its shortest length.

A flight is closed form (a parabola and a steady spin); its events (either foot's
touchdown, the apex, the pitch limit) are the first zeros of their closed forms, bracketed on
a grid and located by the Illinois method to the last bit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL, batch_kernel
from ..engine import driver
from ..engine._roots import illinois_guess, illinois_update
from ..engine.driver import implements
from ..engine.status import StepStatus
from . import _dop853_quadruped as rk
from . import _layout as Q
from ._dynamics import flight_state, foot_height, foot_x, held_angle, quadruped_rhs, standing_leg

N = Q.STATE_SIZE
N_EVENTS = 5
TOUCHDOWN, LIFTOFF_F, LIFTOFF_H, FALL, LEG_LIMIT = range(N_EVENTS)
#: a foot's touchdown counts once it has cleared the ground by this much (× L_td): a foot
#: that leaves the ground only to rounding would otherwise touch down at once
CLEARANCE = 1e-6
#: two legs' lift-offs or touchdowns this close (× L_td, in their functions) are one: both
#: lift off, or touch down, together
TIE = 1e-12
#: a stance longer than this (× sqrt(L0/g)) has not lifted off: a fall
STANCE_TIME = 40.0
#: phases in one section (apex to apex) at most: more is no flight, a fall
MAX_PHASES = Q.MAX_PHASES

OK = int(StepStatus.OK)
APEX_BELOW_TOUCHDOWN = int(StepStatus.APEX_BELOW_TOUCHDOWN)
REVERSED = int(StepStatus.REVERSED)
NO_LIFTOFF = int(StepStatus.NO_LIFTOFF)
INTEGRATION_FAILED = int(StepStatus.INTEGRATION_FAILED)
LEG_LIMIT_STATUS = int(StepStatus.LEG_LIMIT)
NO_FLIGHT = int(StepStatus.NO_FLIGHT)
PITCH_LIMIT = int(StepStatus.PITCH_LIMIT)
LEG_PAST_VERTICAL = int(StepStatus.LEG_PAST_VERTICAL)
BODY_GROUND = int(StepStatus.BODY_GROUND)


class QuadrupedStance(NamedTuple):
    """A stance phase: the quadruped's row ``p`` (its phase in ``IN_*``, ``FOOT_*``), the
    legs' tables ``aux`` and a scratch array for the event search."""

    p: np.ndarray
    aux: np.ndarray
    scratch: np.ndarray


@njit(cache=True, error_model="numpy", inline="always")
def _scale(p):
    """A length for the events' mixed units: the front leg's touchdown length."""
    return p[Q.LTD_F]


@njit(**KERNEL)
def stance_events(p, aux, t, x, z, th, vx, vz, w, g):
    """The stance's event values at a state ``t`` into the phase (see the module's
    docstring)."""
    scale = _scale(p)
    weight = p[Q.MASS] * p[Q.G]
    c = math.cos(th)
    s = math.sin(th)
    hz_f = z + p[Q.D_F] * s
    hz_h = z - p[Q.D_H] * s
    if p[Q.IN_F] != 0.0 and p[Q.IN_H] != 0.0:
        g[TOUCHDOWN] = 1.0  # (nothing to touch down)
    elif p[Q.IN_F] != 0.0:
        g[TOUCHDOWN] = foot_height(p, False, z, th, p[Q.CLOCK] + t)
    else:
        g[TOUCHDOWN] = foot_height(p, True, z, th, p[Q.CLOCK] + t)
    shortest = math.inf
    g[LIFTOFF_F] = -1.0
    g[LIFTOFF_H] = -1.0
    for front in (True, False):
        if p[Q.IN_F if front else Q.IN_H] != 0.0:
            rx, hz, length, force = standing_leg(p, Q.LEG_F if front else Q.LEG_H, aux,
                                                 p[Q.D_F] if front else -p[Q.D_H],
                                                 p[Q.FOOT_F if front else Q.FOOT_H], x, z, vx, vz, w, c, s)
            g[LIFTOFF_F if front else LIFTOFF_H] = max(length - p[Q.LLO_F if front else Q.LLO_H],
                                                       -force * scale / weight)
            shortest = min(shortest, length - p[Q.MIN_F if front else Q.MIN_H])
    g[FALL] = min(hz_f, hz_h, z, (p[Q.PITCH_LIMIT] - abs(th)) * scale)
    g[LEG_LIMIT] = shortest


@implements(driver.derivative, QuadrupedStance)
def _derivative(model, t, y, K, stage):
    d0, d1, d2, d3, d4, d5 = quadruped_rhs(model.p, model.aux, t, y[0], y[1], y[2], y[3], y[4], y[5])
    K[stage, 0] = d0
    K[stage, 1] = d1
    K[stage, 2] = d2
    K[stage, 3] = d3
    K[stage, 4] = d4
    K[stage, 5] = d5


@implements(driver.rk_step, QuadrupedStance)
def _rk_step(model, t, y, h, K, y_new):
    rk.rk_step(model.p, model.aux, t, y, h, K, y_new)


@implements(driver.error_norm, QuadrupedStance, inline="always")
def _error_norm(model, K, h, y, y_new, rtol, atol):
    return rk.error_norm(K, h, y, y_new, rtol, atol)


@implements(driver.dense_coefficients, QuadrupedStance)
def _dense_coefficients(model, t, h, y, y_new, K, F):
    rk.dense_coefficients(model.p, model.aux, t, h, y, y_new, K, F)


@implements(driver.n_events, QuadrupedStance, inline="always")
def _n_events(model):
    return N_EVENTS


@implements(driver.event_order, QuadrupedStance, inline="always")
def _event_order(model, k):
    return k


@implements(driver.event_values, QuadrupedStance)
def _event_values(model, t, y, K, stage, g):
    stance_events(model.p, model.aux, t, y[0], y[1], y[2], y[3], y[4], y[5], g)


@implements(driver.event_at, QuadrupedStance)
def _event_at(model, step, s, which):
    g = model.scratch
    F, y = step.F, step.y
    stance_events(model.p, model.aux, step.t + s * step.h, driver.dense_component(F, y, s, 0),
                  driver.dense_component(F, y, s, 1), driver.dense_component(F, y, s, 2),
                  driver.dense_component(F, y, s, 3), driver.dense_component(F, y, s, 4),
                  driver.dense_component(F, y, s, 5), g)
    return g[which]


@implements(driver.event_slope_at, QuadrupedStance)
def _event_slope_at(model, step, s, which):
    return math.nan, math.nan  # no slopes: the Illinois method


@implements(driver.has_slope, QuadrupedStance, inline="always")
def _has_slope(model, which):
    return False


@implements(driver.zero_is_root, QuadrupedStance, inline="always")
def _zero_is_root(model, which):
    return True


@implements(driver.rises, QuadrupedStance, inline="always")
def _rises(model, which):
    return which == LIFTOFF_F or which == LIFTOFF_H


@implements(driver.arm, QuadrupedStance, inline="always")
def _arm(model, armed, g0):
    """The flying foot's touchdown counts once it has cleared the ground (in this phase, or
    before it: ``ARMED_*``)."""
    p = model.p
    before = p[Q.ARMED_H] if p[Q.IN_F] != 0.0 else p[Q.ARMED_F]
    return armed or before != 0.0 or g0 > CLEARANCE * _scale(p)


@implements(driver.breakpoint_of, QuadrupedStance, inline="always")
def _breakpoint_of(model):
    return -1.0


@implements(driver.locate_event, QuadrupedStance)
def _locate_event(model, step, which, g0, g1, first, s_first):
    return driver.locate(model, step, which, g0, g1), False


@njit(**ALLOCATING)
def workspace():
    """A fresh driver workspace for the quadruped's stances."""
    return driver.workspace(N, N_EVENTS)


# ---------------------------------------------------------------------------------------
# The flight, in closed form

F_APEX, F_TD_FRONT, F_TD_HIND, F_TD_BOTH, F_PITCH, F_GROUND, F_NONE = range(7)


@njit(cache=True, error_model="numpy", inline="always")
def _foot_at(p, which, t, z, th, vz, w):
    """At ``t`` into the flight: the front foot's height (``which`` 0), the hind's (1), or the
    lowest of the hips and the COM (2)."""
    g = p[Q.G]
    zt = z + vz * t - 0.5 * g * t * t
    tht = th + w * t
    if which == 2:
        s = math.sin(tht)
        return min(zt + p[Q.D_F] * s, zt - p[Q.D_H] * s, zt)
    return foot_height(p, which == 0, zt, tht, p[Q.CLOCK] + t)


@njit(**KERNEL)
def _first_touchdown(p, which, z, th, vz, w, armed, t_end, n):
    """The first time in (0, t_end] a foot (``which``: see :func:`_foot_at`; 2: the body)
    crosses the ground moving down after it has cleared it (``armed``: it has already):
    bracketed on ``n`` intervals, then bisected."""
    clearance = CLEARANCE * _scale(p)
    a = 0.0
    ga = _foot_at(p, which, 0.0, z, th, vz, w)
    if ga > clearance:
        armed = True
    for k in range(1, n + 1):
        b = t_end * k / n
        gb = _foot_at(p, which, b, z, th, vz, w)
        if armed and ga > 0.0 and gb <= 0.0:  # the Illinois method on the bracket, to the last bit
            if gb == 0.0:
                return b
            side = 0
            for _ in range(100):
                c = illinois_guess(a, b, ga, gb)
                if c <= a or c >= b:
                    break
                gc = _foot_at(p, which, c, z, th, vz, w)
                if gc == 0.0:
                    return c
                a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, gc)
                if b - a <= 4e-16 * b:
                    break
            return b
        if gb > clearance:
            armed = True
        a = b
        ga = gb
    return math.inf


@njit(**KERNEL)
def cleared_by(p, which, z, th, vz, w, t, n):
    """Whether the foot ``which`` clears the ground at some time of [0, t] of the flight (on
    ``n`` intervals): its touchdown counts from then on."""
    clearance = CLEARANCE * _scale(p)
    for k in range(n + 1):
        if _foot_at(p, which, t * k / n, z, th, vz, w) > clearance:
            return True
    return False


@njit(**KERNEL)
def flight_event(p, z, th, vz, w, armed_f, armed_h):
    """The flight's first event from (z, θ, vz, ω) at t = 0: ``(kind, t)`` with kind one of
    F_APEX (vz = 0, only ahead: a flight starting at its apex finds none), F_TD_FRONT,
    F_TD_HIND, F_TD_BOTH (the same instant), F_PITCH (the pitch limit), F_GROUND (a hip or
    the COM at the ground: a foot that never cleared it) or F_NONE."""
    g = p[Q.G]
    reach = p[Q.D_F] + p[Q.D_H] + p[Q.LTD_F] + p[Q.LTD_H]
    # by t_end the COM is far below the ground: every foot has touched down
    t_end = (vz + math.sqrt(vz * vz + 2.0 * g * (max(z, 0.0) + 2.0 * reach))) / g
    n = 64 + int(min(abs(w) * t_end * 16.0, 4096.0))
    t_f = _first_touchdown(p, 0, z, th, vz, w, armed_f, t_end, n)
    t_h = _first_touchdown(p, 1, z, th, vz, w, armed_h, t_end, n)
    # (a hip or the COM reaches the ground before a foot only where a foot never cleared it)
    t_ground = math.inf if armed_f and armed_h else _first_touchdown(p, 2, z, th, vz, w, True, t_end, n)
    t_apex = vz / g if vz > 0.0 else math.inf
    t_pitch = math.inf
    if w > 0.0:
        t_pitch = (p[Q.PITCH_LIMIT] - th) / w
    elif w < 0.0:
        t_pitch = (-p[Q.PITCH_LIMIT] - th) / w
    t_td = min(t_f, t_h)
    t = min(t_td, t_apex, t_pitch, t_ground)
    if t == math.inf:
        return F_NONE, t
    if t == t_ground and t < t_td:
        return F_GROUND, t
    if t == t_pitch and t < t_td:
        return F_PITCH, t
    if t == t_apex and t_apex < t_td:
        return F_APEX, t
    if t_f == t_h:
        return F_TD_BOTH, t
    return (F_TD_FRONT if t_f < t_h else F_TD_HIND), t


# ---------------------------------------------------------------------------------------
# The section map: apex to apex

@njit(**KERNEL)
def _touch_down(p, front, y):
    """The leg stands from now on, its foot where its held angle puts it."""
    if front:
        p[Q.IN_F] = 1.0
        p[Q.FOOT_F] = foot_x(p, True, y[0], y[2], p[Q.CLOCK])
    else:
        p[Q.IN_H] = 1.0
        p[Q.FOOT_H] = foot_x(p, False, y[0], y[2], p[Q.CLOCK])


@njit(**KERNEL)
def _past_vertical(p, front):
    """Whether a leg touching down now has retracted to or past the vertical (its foot at or
    behind its hip): a fall, as the runner's LEG_PAST_VERTICAL."""
    return held_angle(p, front, p[Q.CLOCK]) >= 0.5 * math.pi


@njit(**KERNEL)
def _phase_code(p):
    if p[Q.IN_F] != 0.0 and p[Q.IN_H] != 0.0:
        return Q.BOTH
    if p[Q.IN_F] != 0.0:
        return Q.FRONT
    if p[Q.IN_H] != 0.0:
        return Q.HIND
    return Q.FLIGHT


#: the columns of a trace: time, the state (x, z, θ, vx, vz, ω), the phase's code, the
#: standing feet's x (NaN for a leg in the air), the sections (apexes) passed, the time since
#: the last apex (the retraction's clock)
TRACE_WIDTH = 12


@njit(**KERNEL)
def _record(trace, n, t, x_offset, y, p, count, clock):
    """Write one row of a trace (if it has room); the rows written.  A row at the time of the
    one before replaces it (an event's state, then the next phase's first sample)."""
    if n > 0 and trace[n - 1, 0] >= t:
        n -= 1
    if n >= trace.shape[0]:
        return n
    trace[n, 0] = t
    trace[n, 1] = y[0] + x_offset
    for k in range(1, N):
        trace[n, 1 + k] = y[k]
    trace[n, 7] = _phase_code(p)
    trace[n, 8] = p[Q.FOOT_F] + x_offset if p[Q.IN_F] != 0.0 else math.nan
    trace[n, 9] = p[Q.FOOT_H] + x_offset if p[Q.IN_H] != 0.0 else math.nan
    trace[n, 10] = count
    trace[n, 11] = clock
    return n + 1


@njit(**KERNEL)
def _trace_flight(p, trace, n, t0, x_offset, y, t_event, dt, y_k, count):
    """The flight from ``y`` sampled every ``dt`` before its event at ``t_event``."""
    k = 0
    while k * dt < t_event and n < trace.shape[0]:
        y_k[0], y_k[1], y_k[2], y_k[3], y_k[4], y_k[5] = flight_state(p, k * dt, y[0], y[1], y[2],
                                                                     y[3], y[4], y[5])
        n = _record(trace, n, t0 + k * dt, x_offset, y_k, p, count, p[Q.CLOCK] + k * dt)
        k += 1
    return n


@njit(**KERNEL)
def sections(p, aux, start, steps, rtol, atol, ws, samples, y, phases, out, trace, n_trace):
    """``steps`` sections on from the apex ``start`` = (height, pitch, speed, pitch rate)
    (``p`` is written: the phase).  Returns ``(count, status, n_phases)``: the sections
    reached, the status of the fall that ended the run (OK: none), and the last section's
    phases in ``phases`` (codes of ``_layout``; the running one's if it fell); the state at the
    last apex reached in ``out`` (the section's four coordinates).  ``y`` is a scratch of
    the six states.  With ``samples.dt > 0`` the motion is traced into the rows of ``trace``
    (:data:`TRACE_WIDTH` columns; x from the start, time from the start), every
    ``samples.dt`` and at every event, their number in ``n_trace[0]``; ``samples`` is the
    stances' buffer (the driver's :class:`~leglab.engine.driver.Samples`)."""
    tracing = samples.dt > 0.0
    t_total = 0.0
    x_offset = 0.0
    n_trace[0] = 0
    p[Q.IN_F] = 0.0
    p[Q.IN_H] = 0.0
    p[Q.CLOCK] = 0.0
    y[0] = 0.0
    y[1] = start[0]
    y[2] = start[1]
    y[3] = start[2]
    y[4] = 0.0
    y[5] = start[3]
    out[0] = start[0]
    out[1] = start[1]
    out[2] = start[2]
    out[3] = start[3]
    if foot_height(p, True, y[1], y[2], p[Q.CLOCK]) <= 0.0 or foot_height(p, False, y[1], y[2], p[Q.CLOCK]) <= 0.0:
        return 0, APEX_BELOW_TOUCHDOWN, 0
    t_stance = STANCE_TIME * math.sqrt(max(p[Q.LTD_F], p[Q.LTD_H]) / p[Q.G])
    model = QuadrupedStance(p, aux, ws.scratch)
    count = 0
    n_phases = 0
    armed_f = True
    armed_h = True
    while count < steps:
        if n_phases >= MAX_PHASES:
            return count, NO_FLIGHT, n_phases
        phases[n_phases] = _phase_code(p)
        n_phases += 1
        p[Q.ARMED_F] = 1.0 if armed_f else 0.0
        p[Q.ARMED_H] = 1.0 if armed_h else 0.0
        if p[Q.IN_F] == 0.0 and p[Q.IN_H] == 0.0:
            kind, t = flight_event(p, y[1], y[2], y[4], y[5], armed_f, armed_h)
            if kind == F_NONE:
                return count, APEX_BELOW_TOUCHDOWN, n_phases
            if tracing:
                n_trace[0] = _trace_flight(p, trace, n_trace[0], t_total, x_offset, y, t, samples.dt,
                                           samples.y[0], count)  # (the stances' buffer: free in flight)
            if not armed_f:
                armed_f = cleared_by(p, 0, y[1], y[2], y[4], y[5], t, 64)
            if not armed_h:
                armed_h = cleared_by(p, 1, y[1], y[2], y[4], y[5], t, 64)
            y[0], y[1], y[2], y[3], y[4], y[5] = flight_state(p, t, y[0], y[1], y[2], y[3], y[4], y[5])
            t_total += t
            p[Q.CLOCK] += t
            if tracing and kind != F_APEX:
                n_trace[0] = _record(trace, n_trace[0], t_total, x_offset, y, p, count, p[Q.CLOCK])
            if kind == F_PITCH:
                return count, PITCH_LIMIT, n_phases
            if kind == F_GROUND:
                return count, BODY_GROUND, n_phases
            if kind == F_APEX:
                y[4] = 0.0
                if y[3] <= 0.0:
                    return count, REVERSED, n_phases
                count += 1
                p[Q.CLOCK] = 0.0  # (the retraction's clock starts at every apex)
                if tracing:
                    n_trace[0] = _record(trace, n_trace[0], t_total, x_offset, y, p, count, 0.0)
                x_offset += y[0]
                y[0] = 0.0
                out[0] = y[1]
                out[1] = y[2]
                out[2] = y[3]
                out[3] = y[5]
                if count < steps:
                    n_phases = 0
                    # from an apex a leg that cannot be placed (its foot below the ground,
                    # held at its angle) ends the run, as at the start
                    if foot_height(p, True, y[1], y[2], p[Q.CLOCK]) <= 0.0 or foot_height(p, False, y[1], y[2], p[Q.CLOCK]) <= 0.0:
                        return count, APEX_BELOW_TOUCHDOWN, n_phases
                continue
            # a foot within TIE of the ground when the other touches down (the two of a pronk,
            # which rounding alone tells apart) touches down with it
            tie = TIE * _scale(p)
            if kind == F_TD_FRONT and armed_h and foot_height(p, False, y[1], y[2], p[Q.CLOCK]) <= tie:
                kind = F_TD_BOTH
            if kind == F_TD_HIND and armed_f and foot_height(p, True, y[1], y[2], p[Q.CLOCK]) <= tie:
                kind = F_TD_BOTH
            if (kind != F_TD_HIND and _past_vertical(p, True)) or (kind != F_TD_FRONT and _past_vertical(p, False)):
                return count, LEG_PAST_VERTICAL, n_phases
            if kind == F_TD_FRONT or kind == F_TD_BOTH:
                _touch_down(p, True, y)
            if kind == F_TD_HIND or kind == F_TD_BOTH:
                _touch_down(p, False, y)
            continue
        code, t_end, n_samples = driver.integrate(model, y, t_stance, rtol, atol, samples, ws)
        for k in range(N):
            y[k] = ws.y_end[k]
        if tracing:
            for j in range(n_samples):
                n_trace[0] = _record(trace, n_trace[0], t_total + samples.t[j], x_offset, samples.y[j], p,
                                     count, p[Q.CLOCK] + samples.t[j])
        t_total += t_end
        p[Q.CLOCK] += t_end
        if ws.scalars[driver.S_ARMED] != 0.0:  # (the flying foot cleared the ground in stance)
            if p[Q.IN_F] == 0.0:
                armed_f = True
            elif p[Q.IN_H] == 0.0:
                armed_h = True
        if code == driver.TIMEOUT:
            return count, NO_LIFTOFF, n_phases
        if code == driver.STEP_FAILED:
            return count, INTEGRATION_FAILED, n_phases
        if code == TOUCHDOWN:
            if _past_vertical(p, p[Q.IN_F] == 0.0):
                return count, LEG_PAST_VERTICAL, n_phases
            _touch_down(p, p[Q.IN_F] == 0.0, y)
        elif code == LIFTOFF_F or code == LIFTOFF_H:
            # a leg whose lift-off lies within TIE of the one that ended the phase (the two
            # legs of a pronk, which rounding alone tells apart) lifts off with it
            g = ws.scratch
            stance_events(p, aux, 0.0, y[0], y[1], y[2], y[3], y[4], y[5], g)  # (the clock advanced)
            both = p[Q.IN_F] != 0.0 and p[Q.IN_H] != 0.0
            if code == LIFTOFF_F or (both and g[LIFTOFF_F] >= -TIE * _scale(p)):
                p[Q.IN_F] = 0.0
                armed_f = foot_height(p, True, y[1], y[2], p[Q.CLOCK]) > CLEARANCE * _scale(p)
            if code == LIFTOFF_H or (both and g[LIFTOFF_H] >= -TIE * _scale(p)):
                p[Q.IN_H] = 0.0
                armed_h = foot_height(p, False, y[1], y[2], p[Q.CLOCK]) > CLEARANCE * _scale(p)
        elif code == FALL:  # (whichever of the fall's margins reached zero)
            margin = (p[Q.PITCH_LIMIT] - abs(y[2])) * _scale(p)
            heights = min(y[1] + p[Q.D_F] * math.sin(y[2]), y[1] - p[Q.D_H] * math.sin(y[2]), y[1])
            return count, (PITCH_LIMIT if margin <= heights else BODY_GROUND), n_phases
        else:
            return count, LEG_LIMIT_STATUS, n_phases
    return count, OK, n_phases


@batch_kernel("the bounding quadruped's strides", min_parallel=4)
def section_batch(rows, aux, starts, steps, rtol, atol, out, count, status, phases, n_phases,
                  chunk, n_chunks):
    """:func:`sections` of many (row, start) pairs: chunk ``chunk`` of ``n_chunks``
    (every ``n_chunks``-th point), each on its own copy of its row."""
    ws = workspace()
    samples = driver.Samples(0.0, np.empty(0), np.empty((0, N)))
    trace = np.empty((0, TRACE_WIDTH))
    n_trace = np.zeros(1, np.int64)
    y = np.empty(N)
    p = np.empty(rows.shape[1])
    for i in range(chunk, rows.shape[0], n_chunks):
        for k in range(rows.shape[1]):
            p[k] = rows[i, k]
        c, s, m = sections(p, aux, starts[i], steps, rtol, atol, ws, samples, y, phases[i], out[i],
                           trace, n_trace)
        count[i] = c
        status[i] = s
        n_phases[i] = m


@njit(**ALLOCATING)
def traced(row, aux, start, steps, rtol, atol, dt, capacity, stance_capacity):
    """:func:`sections` of one start with its motion traced every ``dt``: ``(trace, n_trace,
    count, status)`` (at most ``capacity`` rows; a stance holds at most ``stance_capacity``
    samples)."""
    ws = workspace()
    samples = driver.Samples(dt, np.empty(stance_capacity), np.empty((stance_capacity, N)))
    trace = np.full((capacity, TRACE_WIDTH), np.nan)
    n_trace = np.zeros(1, np.int64)
    y = np.empty(N)
    p = row.copy()
    phases = np.zeros(MAX_PHASES, np.int8)
    out = np.empty(Q.SECTION_SIZE)
    c, s, _ = sections(p, aux, start, steps, rtol, atol, ws, samples, y, phases, out, trace, n_trace)
    return trace, n_trace[0], c, s
