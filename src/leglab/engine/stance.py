"""Stance phase: adaptive DOP853 integration with events located on the interpolant.

A stance is three calls around each Runge–Kutta step: :func:`stance_begin`
once, then per step ``rk_step`` and :func:`stance_check`, and
:func:`stance_advance` after each accepted step without an event.  The
integrator's state lives in the per-thread workspace of :func:`workspace`
(:class:`StanceWorkspace`: arrays, and the scalars in its last array), so that a batch kernel can run
two stances side by side (``rk_step2``) and :func:`integrate_stance` one.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL
from . import dop853 as rk
from ..legs._laws import leg_force
from . import _layout
from ._roots import illinois_guess, illinois_update
from ._layout import GRAVITY, L_LO, LEG, MASS, MIN_LENGTH

# stance outcomes; the first N_EVENTS are also the events' indices
LIFTOFF = 0  # the leg re-extended to its lift-off length
GROUND = 1
REVERSAL = 2
LEG_LIMIT = 3
UNLOADED = 4  # the axial leg force fell to zero: the foot leaves the ground (unilateral contact)
TIMEOUT = 5
STEP_FAILED = 6

# results of stance_check besides the outcomes above
ACCEPTED = -1  # no event in the step: advance
REJECTED = -2  # error too large: the step size is reduced, repeat the step

N_EVENTS = _layout.N_EVENTS
#: a leg whose force at its lift-off length is above -TIE times its force at the step's start
#: unloads there to rounding: the stance ends as a lift-off
TIE = 1e-9
STATE_SIZE = rk.STATE_SIZE

# the integrator's scalars, in the workspace's last array
S_T = 0  # time since touchdown at the start of the current step
S_H = 1  # size of the current step
S_ARMED = 2  # 1 once the leg has compressed: lift-off may count
S_REJECTED = 3  # 1 once the current step has been rejected
S_T_MAX = 4  # stance time limit
S_FACTOR = 5  # step-size factor after the accepted step
S_EVENT = 6  # fraction of the step at the event
S_DENSE = 7  # 1 when F holds the current step's interpolant
N_SCALARS = 8


class StanceWorkspace(NamedTuple):
    """One stance's integrator state (per thread; numba passes it as a struct)."""

    K: np.ndarray  # stages (N_EXT × 4): K[0] = f at the state, K[1..12] the step's
    F: np.ndarray  # the last step's interpolant coefficients (N_DENSE × 4)
    y: np.ndarray  # state at the start of the current step
    y_new: np.ndarray  # state at its end
    y_end: np.ndarray  # state where the stance ended (an event, a failure, the time limit)
    g_old: np.ndarray  # event values at y (N_EVENTS)
    g_new: np.ndarray  # and at y_new
    y0: np.ndarray  # touchdown state of the stance
    scalars: np.ndarray  # the integrator's scalars, slots S_*


@njit(**ALLOCATING)
def workspace():
    """A fresh :class:`StanceWorkspace`."""
    n = STATE_SIZE
    return StanceWorkspace(np.empty((rk.N_EXT, n)), np.empty((rk.N_DENSE, n)), np.empty(n),
                           np.empty(n), np.empty(n), np.empty(N_EVENTS), np.empty(N_EVENTS),
                           np.empty(n), np.zeros(N_SCALARS))


@njit(cache=True, error_model="numpy", inline="always")
def event_values(row, y, ax, az, g):
    """The events' values at the state ``y`` whose acceleration is ``(ax, az)``.

    The unloading event is ``F·L/m = ax·x + (az + g)·z`` (the stance acceleration is
    ``F/(m L)·(x, z) - g ŷ``), positive while the leg pushes: it comes free with the
    acceleration that the Runge–Kutta step computes at its end anyway.
    """
    length = math.sqrt(y[0] * y[0] + y[1] * y[1])
    g[LIFTOFF] = length - row[L_LO]
    g[GROUND] = y[1]
    g[REVERSAL] = y[2]
    g[LEG_LIMIT] = length - row[MIN_LENGTH]
    g[UNLOADED] = ax * y[0] + (az + row[GRAVITY]) * y[1]


@njit(**KERNEL)
def _unloading_at(row, aux, F, y_old, s):
    """The unloading event ``F·L/m`` on the interpolant at ``s``, from the force law
    itself (the interpolant carries no acceleration)."""
    x = rk.dense_component(F, y_old, s, 0)
    z = rk.dense_component(F, y_old, s, 1)
    vx = rk.dense_component(F, y_old, s, 2)
    vz = rk.dense_component(F, y_old, s, 3)
    length = math.sqrt(x * x + z * z)
    rate = (x * vx + z * vz) / length
    return leg_force(row, LEG, aux, length, rate) * length / row[MASS]


@njit(**KERNEL)
def _event_slope_at(row, F, y_old, s, which):
    """Event ``which`` on the interpolant at ``s`` and its derivative in ``s``."""
    if which == LIFTOFF or which == LEG_LIMIT:
        x, dx = rk.dense_component_slope(F, y_old, s, 0)
        z, dz = rk.dense_component_slope(F, y_old, s, 1)
        length = math.sqrt(x * x + z * z)
        return length - row[L_LO if which == LIFTOFF else MIN_LENGTH], (x * dx + z * dz) / length
    return rk.dense_component_slope(F, y_old, s, 1 if which == GROUND else 2)


@njit(**KERNEL)
def _locate(row, aux, F, y_old, which, g0, g1):
    """Root of event ``which`` in s ∈ (0, 1] (g0, g1 bracket it).

    Newton's method on the interpolant from the secant's guess, kept inside the
    bracket: three or four evaluations (each with the slope) where the Illinois
    method, which takes over whenever a Newton step would leave the bracket or
    does not settle, needs five to eight, each ending on a hard-to-predict branch.
    """
    if g1 == 0.0:
        return 1.0
    a = 0.0
    b = 1.0
    ga = g0
    gb = g1
    c = g0 / (g0 - g1)
    for _ in range(6):
        gc, slope = _event_slope_at(row, F, y_old, c, which)
        if gc == 0.0:
            return c
        if (gc > 0.0) == (gb > 0.0):
            b = c
            gb = gc
        else:
            a = c
            ga = gc
        c_new = c - gc / slope
        if not (a < c_new < b):
            break
        if abs(c_new - c) <= 4e-16:
            return c_new
        c = c_new
    return _illinois(row, aux, F, y_old, which, a, b, ga, gb)


@njit(**KERNEL)
def _illinois(row, aux, F, y_old, which, a, b, ga, gb):
    """Root of event ``which`` in the bracket [a, b] by the Illinois method."""
    side = 0
    for _ in range(200):
        c = illinois_guess(a, b, ga, gb)
        if which == UNLOADED:
            gc = _unloading_at(row, aux, F, y_old, c)
        else:
            gc, _ = _event_slope_at(row, F, y_old, c, which)  # (the slope's arithmetic is dropped)
        if gc == 0.0 and which != UNLOADED:  # a force may stay zero (a slack table): find its start
            return c
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, gc)
        if b - a < 4e-16:
            break
    return b


@njit(cache=True, error_model="numpy", inline="always")
def falls_through(old, new):
    """An event value crossed zero downward in the step (from above to at or below)."""
    return old > 0.0 and new <= 0.0


@njit(cache=True, error_model="numpy", inline="always")
def rises_through(old, new):
    """An event value crossed zero upward in the step (from below to at or above)."""
    return old < 0.0 and new >= 0.0


@njit(cache=True, error_model="numpy", inline="always")
def crossed(armed, lift_old, lift_new, ground_old, ground_new, reverse_old, reverse_new, limit_old,
            limit_new, load_old, load_new):
    """Which events a step crossed, from the event values at its ends: lift-off
    (upward, once ``armed``), ground, reversal, leg limit and unloading (downward)."""
    return (armed and rises_through(lift_old, lift_new), falls_through(ground_old, ground_new),
            falls_through(reverse_old, reverse_new), falls_through(limit_old, limit_new),
            falls_through(load_old, load_new))


@njit(cache=True, error_model="numpy", inline="always")
def held(factor, rejected):
    """The step-size factor after an accepted step: no growth right after a rejection."""
    return 1.0 if rejected and factor > 1.0 else factor


@njit(cache=True, error_model="numpy", inline="always")
def underflow(h, t_max):
    """Whether a rejected step's new size is too small to go on (a failed stance)."""
    return h < 1e-14 * t_max


# The step-size decisions, in one place for the scalar stance (stance_check,
# stance_advance) and the batch engine's SIMD lanes (batch._lane_judge).

@njit(cache=True, error_model="numpy", inline="always")
def after_rejection(h, shrink_factor, t_max):
    """A rejected step: the smaller step size to retry with, and whether it underflowed."""
    h = h * shrink_factor
    return h, underflow(h, t_max)


@njit(cache=True, error_model="numpy", inline="always")
def after_acceptance(t, h, factor, t_max):
    """An accepted step without event from time ``t``: the time at its end, the next
    step's size (grown by ``factor``, not past the time limit) and whether the stance
    goes on (False: the time limit is reached)."""
    t = t + h
    return t, min(h * factor, t_max - t), t < t_max


@njit(cache=True, error_model="numpy", inline="always")
def armed_after(armed, lift):
    """Lift-off counts once the leg has been shorter than its lift-off length."""
    return armed or lift < 0.0


@njit(**KERNEL)
def check_events(row, aux, h, y, y_new, K, F, g_old, g_new, armed):
    """The first event in the accepted step, located on the interpolant.

    Returns ``(which, s, have_dense)``: the event code (-1 for none), its
    fraction of the step, and whether ``F`` now holds the step's interpolant.
    Lift-off counts only once ``armed`` (the leg has compressed).  Contact is
    unilateral: the stance also ends where the axial force reaches zero first
    (a damped leg stops pushing while it extends, a table may reach zero force
    short of the rest length); where both happen together (an undamped spring
    unloads at its rest length) it is a lift-off.
    """
    first = -1
    s_first = 2.0
    have_dense = False
    lift, ground, reverse, limit, unload = crossed(
        armed, g_old[LIFTOFF], g_new[LIFTOFF], g_old[GROUND], g_new[GROUND], g_old[REVERSAL],
        g_new[REVERSAL], g_old[LEG_LIMIT], g_new[LEG_LIMIT], g_old[UNLOADED], g_new[UNLOADED])
    if not (lift or ground or reverse or limit or unload):
        return first, s_first, have_dense
    rk.dense_coefficients(row, aux, h, y, y_new, K, F)
    have_dense = True
    if lift:
        s_first = _locate(row, aux, F, y, LIFTOFF, g_old[LIFTOFF], g_new[LIFTOFF])
        first = LIFTOFF
    if unload:
        g_end = g_new[UNLOADED]
        before = True
        if lift:  # does the leg unload before it reaches its lift-off length?  (If its force
            # there is zero to rounding, as for an undamped spring at its rest length, no.)
            g_end = _unloading_at(row, aux, F, y, s_first)
            before = not g_end > -TIE * g_old[UNLOADED]
        if before:
            s_first = _illinois(row, aux, F, y, UNLOADED, 0.0, s_first if lift else 1.0,
                                g_old[UNLOADED], g_end)
            first = UNLOADED
    if ground:
        s = _locate(row, aux, F, y, GROUND, g_old[GROUND], g_new[GROUND])
        if s < s_first:
            s_first = s
            first = GROUND
    if reverse:
        s = _locate(row, aux, F, y, REVERSAL, g_old[REVERSAL], g_new[REVERSAL])
        if s < s_first:
            s_first = s
            first = REVERSAL
    if limit:
        s = _locate(row, aux, F, y, LEG_LIMIT, g_old[LEG_LIMIT], g_new[LEG_LIMIT])
        if s < s_first:
            s_first = s
            first = LEG_LIMIT
    return first, s_first, have_dense


@njit(**KERNEL)
def stance_begin(row, aux, y0, t_max, rtol, atol, ws):
    """Set up a stance from the touchdown state ``y0`` (relative to the foot)."""
    K, y, g_old, sc = ws.K, ws.y, ws.g_old, ws.scalars
    for k in range(STATE_SIZE):
        y[k] = y0[k]
    ax, az = rk.stance_accel(row, 0, aux, y[0], y[1], y[2], y[3])
    K[0, 0] = y[2]
    K[0, 1] = y[3]
    K[0, 2] = ax
    K[0, 3] = az
    h = rk.initial_step(row, aux, y, (y[2], y[3], ax, az), rtol, atol)
    event_values(row, y, ax, az, g_old)
    sc[S_T] = 0.0
    sc[S_H] = min(h, t_max)
    sc[S_ARMED] = 1.0 if g_old[LIFTOFF] < 0.0 else 0.0
    sc[S_REJECTED] = 0.0
    sc[S_T_MAX] = t_max


@njit(**KERNEL)
def stance_check(row, aux, rtol, atol, ws):
    """Judge the step ``rk_step`` just took (size ``S_H`` from ``y``).

    Returns REJECTED (``S_H`` reduced: take the step again), STEP_FAILED (the
    step size underflowed; ``y_end`` holds the last state), ACCEPTED (no event:
    call :func:`stance_advance`) or the first event's outcome, its state in
    ``y_end`` and its fraction of the step in ``S_EVENT``.
    """
    K, y, y_new, y_end = ws.K, ws.y, ws.y_new, ws.y_end
    g_old, g_new, sc = ws.g_old, ws.g_new, ws.scalars
    h = sc[S_H]
    err = rk.error_norm(K, h, y, y_new, rtol, atol)
    if not (err < 1.0):
        h, failed = after_rejection(h, rk.reject_factor(err), sc[S_T_MAX])
        sc[S_H] = h
        sc[S_REJECTED] = 1.0
        if failed:
            for k in range(STATE_SIZE):
                y_end[k] = y[k]
            return STEP_FAILED
        return REJECTED
    sc[S_FACTOR] = held(rk.step_factor(err), sc[S_REJECTED] != 0.0)
    event_values(row, y_new, K[rk.N_STAGES, 2], K[rk.N_STAGES, 3], g_new)
    if not any_crossed(sc[S_ARMED] != 0.0, g_old, g_new):  # most steps: no call
        sc[S_DENSE] = 0.0
        return ACCEPTED
    return stance_events(row, aux, ws)


@njit(cache=True, error_model="numpy", inline="always")
def any_crossed(armed, g_old, g_new):
    """Whether the step crossed any event (see :func:`crossed`)."""
    lift, ground, reverse, limit, unload = crossed(
        armed, g_old[LIFTOFF], g_new[LIFTOFF], g_old[GROUND], g_new[GROUND], g_old[REVERSAL],
        g_new[REVERSAL], g_old[LEG_LIMIT], g_new[LEG_LIMIT], g_old[UNLOADED], g_new[UNLOADED])
    return lift or ground or reverse or limit or unload


@njit(**KERNEL)
def stance_events(row, aux, ws):
    """The first event in the accepted step ``S_H`` from ``y`` (-1 for none); after
    one, its state in ``y_end`` and its fraction of the step in ``S_EVENT``."""
    K, F, y, y_new, y_end = ws.K, ws.F, ws.y, ws.y_new, ws.y_end
    g_old, g_new, sc = ws.g_old, ws.g_new, ws.scalars
    first, s_first, have_dense = check_events(row, aux, sc[S_H], y, y_new, K, F, g_old, g_new,
                                              sc[S_ARMED] != 0.0)
    sc[S_DENSE] = 1.0 if have_dense else 0.0
    if first >= 0:
        sc[S_EVENT] = s_first
        for k in range(STATE_SIZE):
            y_end[k] = rk.dense_component(F, y, s_first, k)
    return first


@njit(inline="always", **KERNEL)
def stance_advance(ws):
    """Move to the end of the accepted step; False (``y_end`` = the state) once the
    time limit is reached."""
    K, y, y_new, y_end = ws.K, ws.y, ws.y_new, ws.y_end
    g_old, g_new, sc = ws.g_old, ws.g_new, ws.scalars
    t, h_next, more = after_acceptance(sc[S_T], sc[S_H], sc[S_FACTOR], sc[S_T_MAX])
    sc[S_T] = t
    for k in range(STATE_SIZE):
        y[k] = y_new[k]
        K[0, k] = K[rk.N_STAGES, k]
    for k in range(N_EVENTS):
        g_old[k] = g_new[k]
    sc[S_ARMED] = 1.0 if armed_after(sc[S_ARMED] != 0.0, g_old[LIFTOFF]) else 0.0
    sc[S_REJECTED] = 0.0
    if not more:
        for k in range(STATE_SIZE):
            y_end[k] = y[k]
        return False
    sc[S_H] = h_next
    return True


@njit(inline="always", **KERNEL)
def stance_end_time(ws, outcome):
    """Time from touchdown to the end of a stance that ended with ``outcome``."""
    sc = ws.scalars
    if outcome == TIMEOUT or outcome == STEP_FAILED:
        return sc[S_T]
    return sc[S_T] + sc[S_EVENT] * sc[S_H]


@njit(**KERNEL)
def integrate_stance(row, aux, y0, t_max, rtol, atol, sample_dt, buf_t, buf_y, ws):
    """Integrate one stance from touchdown state ``y0`` (relative to the foot).

    Returns ``(outcome, t_end, n_samples)``; the state at the end is the
    workspace's ``y_end``.  With ``sample_dt > 0`` the state is
    also written every ``sample_dt`` into ``buf_t``/``buf_y`` (touchdown and
    the end included), up to their capacity.
    """
    K, F, y, y_new, y_end = ws.K, ws.F, ws.y, ws.y_new, ws.y_end
    sc = ws.scalars
    n = STATE_SIZE
    stance_begin(row, aux, y0, t_max, rtol, atol, ws)
    sample = sample_dt > 0.0
    cap = buf_t.shape[0]
    n_samples = 0
    if sample and cap > 0:
        buf_t[0] = 0.0
        for k in range(n):
            buf_y[0, k] = y[k]
        n_samples = 1
    while True:
        rk.rk_step(row, aux, 0.0, y, sc[S_H], K, y_new)
        code = stance_check(row, aux, rtol, atol, ws)
        if code == REJECTED:
            continue
        if code == STEP_FAILED:
            return STEP_FAILED, sc[S_T], n_samples
        t = sc[S_T]
        h = sc[S_H]
        if sample:
            if sc[S_DENSE] == 0.0:
                rk.dense_coefficients(row, aux, h, y, y_new, K, F)
            t_end = t + (sc[S_EVENT] if code >= 0 else 1.0) * h
            t_next = n_samples * sample_dt
            while t_next < t_end and n_samples < cap - 1:
                for k in range(n):
                    buf_y[n_samples, k] = rk.dense_component(F, y, (t_next - t) / h, k)
                buf_t[n_samples] = t_next
                n_samples += 1
                t_next = n_samples * sample_dt
        if code >= 0:
            t_event = stance_end_time(ws, code)
            if sample and n_samples < cap:
                buf_t[n_samples] = t_event
                for k in range(n):
                    buf_y[n_samples, k] = y_end[k]
                n_samples += 1
            return code, t_event, n_samples
        if not stance_advance(ws):
            return TIMEOUT, sc[S_T], n_samples
