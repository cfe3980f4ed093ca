"""Compiled phase integration of the controlled hopper: DOP853 with events on the interpolant.

One flight or one stance per call; the step logic (controller, predictions,
swing planning) lives in :mod:`leglab.control.hopper` so that controllers can
be plugged in from Python.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL
from ..engine.dop853 import (N_DENSE, N_EXT, N_STAGES, initial_final, initial_trial, reject_factor,
                             step_factor)
from ..engine.dop853 import dense_component as _component
from ..engine._roots import illinois_guess, illinois_update
from ..engine.stance import (after_acceptance, after_rejection, armed_after, falls_through, held,
                             rises_through)
from . import _dop853_hopper as rk
from . import _layout as H
from ._dynamics import flight_length, hopper_rhs, motor, terrain_height

# outcomes
TOUCHDOWN = 0
LIFTOFF = 1
GROUND = 2
REVERSAL = 3
LEG_LIMIT = 4
TIMEOUT = 5
STEP_FAILED = 6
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
def _event_at(p, aux, F, y_old, t, h, s, which, g):
    events(p, aux, t + s * h, _component(F, y_old, s, 0), _component(F, y_old, s, 1),
           _component(F, y_old, s, 2), _component(F, y_old, s, 3), g)
    return g[which]


@njit(**KERNEL)
def _locate(p, aux, F, y_old, t, h, which, g0, g1, g):
    """Root of event ``which`` on the interpolant in s ∈ (0, 1], by the Illinois method."""
    a = 0.0
    b = 1.0
    ga = g0
    gb = g1
    if gb == 0.0:
        return 1.0
    side = 0
    for _ in range(200):
        c = illinois_guess(a, b, ga, gb)
        gc = _event_at(p, aux, F, y_old, t, h, c, which, g)
        if gc == 0.0:
            return c
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, gc)
        if b - a < 4e-16:
            break
    return b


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


class PhaseWorkspace(NamedTuple):
    """One phase's integrator state (per call; numba passes it as a struct)."""

    K: np.ndarray  # stages (N_EXT × N)
    F: np.ndarray  # the last step's interpolant coefficients
    y: np.ndarray  # state at the start of the current step
    y_new: np.ndarray  # and at its end
    y_end: np.ndarray  # state where the phase ended
    g_old: np.ndarray  # event values at y
    g_new: np.ndarray  # and at y_new
    g_tmp: np.ndarray  # scratch for the event search


@njit(**ALLOCATING)
def workspace():
    """A fresh :class:`PhaseWorkspace`."""
    return PhaseWorkspace(np.empty((N_EXT, N)), np.empty((N_DENSE, N)), np.empty(N), np.empty(N),
                          np.empty(N), np.empty(N_EVENTS), np.empty(N_EVENTS), np.empty(N_EVENTS))


@njit(**KERNEL)
def _copy(src, dst):
    for k in range(src.shape[0]):
        dst[k] = src[k]


@njit(**KERNEL)
def integrate_phase(p, aux, y0, t_max, rtol, atol, sample_dt, buf_t, buf_y, ws):
    """Integrate a flight (``p[PHASE] = 0``) or a stance from ``y0``.

    Returns ``(outcome, t_end, n_samples)``, the state at the end in the
    workspace's ``y_end``; with ``sample_dt > 0`` the
    state is written every ``sample_dt`` into ``buf_t``/``buf_y`` (start and
    event included).
    """
    K, F, y, y_new, y_event = ws.K, ws.F, ws.y, ws.y_new, ws.y_end
    g_old, g_new, g_tmp = ws.g_old, ws.g_new, ws.g_tmp
    flight = p[H.PHASE] == H.FLIGHT
    for k in range(N):
        y[k] = y0[k]
    cap = buf_t.shape[0]
    n_samples = 0
    if sample_dt > 0.0 and cap > 0:
        buf_t[0] = 0.0
        for k in range(N):
            buf_y[0, k] = y[k]
        n_samples = 1
    t = 0.0
    d = hopper_rhs(p, aux, t, y[0], y[1], y[2], y[3], y[4])
    for k in range(N):
        K[0, k] = d[k]
    # Hairer's starting step, as the passive stance takes it (its two halves are shared)
    h0, d1 = initial_trial(y, d, rtol, atol)
    f1 = hopper_rhs(p, aux, h0, y[0] + h0 * d[0], y[1] + h0 * d[1], y[2] + h0 * d[2],
                    y[3] + h0 * d[3], y[4] + h0 * d[4])
    h = min(initial_final(y, d, f1, h0, d1, rtol, atol), t_max)
    events(p, aux, t, y[0], y[1], y[2], y[3], g_old)
    # flight: touchdown counts once the foot has left the ground; stance: lift-off once compressed
    clear = CLEARANCE * p[H.L_TD]
    armed = g_old[0] > clear if flight else g_old[0] < 0.0
    t_break = breakpoint(p, aux)
    more = True
    while more:
        rejected = False
        h_wanted = h
        cut = t < t_break < t + h
        if cut:  # land on the commands' kink, then step on from it
            h = t_break - t
        while True:  # the step-size decisions are the passive stance's (engine.stance)
            rk.rk_step(p, aux, t, y, h, K, y_new)
            err = rk.error_norm(K, h, y, y_new, rtol, atol)
            if err < 1.0:
                factor = held(step_factor(err), rejected)
                break
            h, failed = after_rejection(h, reject_factor(err), t_max)
            rejected = True
            if failed:
                _copy(y, y_event)
                return STEP_FAILED, t, n_samples
        events(p, aux, t + h, y_new[0], y_new[1], y_new[2], y_new[3], g_new)
        first = -1
        s_first = 2.0
        have_dense = False
        for which in range(N_EVENTS):  # crossing rules shared with the passive stance
            if which == 0:  # touchdown falls through zero, lift-off rises through it
                crossed = armed and (falls_through(g_old[0], g_new[0]) if flight
                                     else rises_through(g_old[0], g_new[0]))
            else:
                crossed = falls_through(g_old[which], g_new[which])
            if crossed:
                if not have_dense:
                    rk.dense_coefficients(p, aux, t, h, y, y_new, K, F)
                    have_dense = True
                s = _locate(p, aux, F, y, t, h, which, g_old[which], g_new[which], g_tmp)
                if s < s_first:
                    s_first = s
                    first = which
        if sample_dt > 0.0:
            if not have_dense:
                rk.dense_coefficients(p, aux, t, h, y, y_new, K, F)
                have_dense = True
            t_end = t + (s_first if first >= 0 else 1.0) * h
            t_next = n_samples * sample_dt
            while t_next < t_end and n_samples < cap - 1:
                for k in range(N):
                    buf_y[n_samples, k] = _component(F, y, (t_next - t) / h, k)
                buf_t[n_samples] = t_next
                n_samples += 1
                t_next = n_samples * sample_dt
        if first >= 0:
            for k in range(N):
                y_event[k] = _component(F, y, s_first, k)
            t_event = t + s_first * h
            if sample_dt > 0.0 and n_samples < cap:
                buf_t[n_samples] = t_event
                for k in range(N):
                    buf_y[n_samples, k] = y_event[k]
                n_samples += 1
            if flight:
                outcome = TOUCHDOWN if first == 0 else GROUND
            else:
                outcome = (LIFTOFF, GROUND, REVERSAL, LEG_LIMIT)[first]
            return outcome, t_event, n_samples
        t, h, more = after_acceptance(t, h, factor, t_max)
        if cut and not rejected:  # the step was cut at the kink: on from it at the wanted size
            t = t_break
            h = min(max(h, h_wanted), t_max - t)
        for k in range(N):
            y[k] = y_new[k]
            K[0, k] = K[N_STAGES, k]
        for k in range(N_EVENTS):
            g_old[k] = g_new[k]
        if not armed:  # flight: once the foot is off the ground; stance: as the passive stance
            armed = g_old[0] > clear if flight else armed_after(armed, g_old[0])
    _copy(y, y_event)
    return TIMEOUT, t, n_samples
