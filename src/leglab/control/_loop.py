"""The controlled hopper's closed loop, compiled: apex, energy controller, flight and stance,
step after step, and whole batches of hoppers on the threads.

:func:`closed_loop` is :func:`leglab.control.run`'s step loop (``_Simulation``) for the
built-in controllers (:class:`~leglab.control.PID`, :class:`~leglab.control.FixedLiftoff`),
operation for operation, so both give the same numbers (a test compares them); the Python
loop remains for controllers written in Python and for sampled trajectories.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL, BatchKernel
from ..engine import stance as st
from ..engine.stance import Runner
from ..engine.driver import Samples
from ..engine._layout import L_LO as P_L_LO
from ..engine._layout import OUT_FLIGHT_TIME, OUT_STANCE_TIME, OUT_WIDTH
from ..engine.step import (FELL_OVERRAN, FELL_SLOWED, INTEGRATION_FAILED, LIFTOFF_DOWNWARD, NO_LIFTOFF,
                           OK, REVERSED, apex_step)
from ..engine.status import StepStatus
from . import _kernels as k
from . import _layout as H
from ._dynamics import SERIES_LIMIT, flight_length, rotation_between, small_atan, terrain_height

# the run's settings, a float row
C_PID = 0  # 1: PID on the apex energy, 0: a fixed lift-off length
C_FIXED = 1  # the fixed lift-off length (m)
C_KP, C_KI, C_KD = 2, 3, 4
C_LOWER, C_UPPER = 5, 6  # the PID's clamp (m)
C_SETPOINT = 7  # the PID's set point (J)
C_SWING = 8  # swing fraction
C_PREDICT_MODEL = 9  # 1: the passive runner predicts the phase durations
C_MOTOR_MODEL = 10  # 1: the stance motor replays the passive runner's stance from each apex
C_REPLAY_LAST = 11  # 1: the stance motor replays the previous stance
C_UNTIL_X = 12  # stop once the COM passes this x (inf: never)
C_KICK_STEP = 13  # the apex at which the kinetic energy changes (-1: none)
C_KICK_ENERGY = 14  # by this much (J)
C_GROUND0 = 15  # ground height under the start
C_DT_STANCE = 16  # the stance's sampling interval: the replay table's spacing
C_T_LIMIT = 17  # phase time limit
C_PASSIVE_TD = 18  # the passive runner's touchdown height
C_FIRST_REPLAY = 19  # 1: set up the first stance's table from the passive runner here
C_REST_LENGTH = 20
C_PREDICT_FIRST = 21  # 1: predict the first step's durations from the passive runner here
C_WIDTH = 22

# the loop's state at the start of a step (an apex, or a lift-off), a float row updated in
# place after every step: the COM, the leg's angle and rate, 1 while the flight starts from an
# apex, the PID's memory, the predicted stance and flight times
S_X, S_Z, S_VX, S_VZ, S_THETA, S_THETA_RATE, S_FROM_APEX = range(7)
S_INTEGRAL, S_PREVIOUS, S_HAVE_PREVIOUS, S_T_STANCE, S_T_FLIGHT = range(7, 12)
S_WIDTH = 12

#: a stance is sampled for the stance motor's table up to this long (× sqrt(L0/g)); the
#: table of a longer one ends there (a stance that long is far outside a running gait)
REPLAY_SPAN = 10.0

# a step's record
R_APEX_X, R_APEX_Y, R_SPEED, R_ENERGY, R_L_LO, R_T_ST, R_T_FL, R_WORK, R_STATUS = range(9)
R_WIDTH = 9

#: the passive runner's steps inside the loop use leglab.step's tolerances
PASSIVE_RTOL, PASSIVE_ATOL = 1e-10, 1e-12

OVERCOMPRESSED = int(StepStatus.OVERCOMPRESSED)
NO_FLIGHT = int(StepStatus.NO_FLIGHT)
#: a flight shorter than this (× sqrt(L_td/g)) ends the run as NO_FLIGHT: the hopper is
#: bouncing on its leg in ever shorter steps (a Zeno sequence), not running
MIN_FLIGHT = 1e-3
KICK_TOO_LARGE = -2  # (the energy kick removes more than the kinetic energy: an error)


@njit(**KERNEL)
def replay_capacity(rest_length, gravity, dt_stance):
    """Samples the stance motor's table holds (and a stance's sampling buffer)."""
    return int(REPLAY_SPAN * math.sqrt(rest_length / gravity) / dt_stance) + 3


#: the table's leg angles: one arctangent every ANCHOR samples, and from it each sample's angle
#: by the arctangent series of its small rotation (a sample's atan2 was most of the table's cost)
ANCHOR = 16


@njit(**KERNEL)
def set_replay(p, aux, t, states, n, stride):
    """The stance motor's table in ``aux`` from ``n`` stance samples (x, z, vx, vz relative to
    the foot, from column 0 of ``states``) at times ``t``: times, leg angles and rates of every
    ``stride``-th sample and of the last (the lift-off), and their COMs (x, z).  (The Python loop samples a stance more
    finely than the table where its trajectory asks for it, by a power of two: its table's
    samples are then those of the table's own spacing, to the bit.)

    A sample's leg angle is ``atan2(z, -x)``; between anchors (every :data:`ANCHOR` entries,
    where it is that) it is the anchor's angle plus the rotation from the anchor's leg to the
    sample's, ``arctan(cross / dot)`` by :func:`small_atan`: the same angle to an ulp (a test
    compares them), and cheaper than an ``atan2`` per evaluation."""
    o = int(p[H.REPLAY_AT])
    n_out = (n - 2) // stride + 2 if n > 1 else n  # entries 0, stride, 2 stride, ... before the last
    anchor, ax, az = 0.0, -1.0, 0.0  # the anchor's angle and COM
    # the columns' offsets, unsigned: numba leaves out its fix-up of negative indices (three
    # instructions a store) for unsigned ones
    times = np.uint64(o)
    angles = times + np.uint64(n_out)
    rates = angles + np.uint64(n_out)
    xs = rates + np.uint64(n_out)
    zs = xs + np.uint64(n_out)
    for j in range(n_out):
        i = j * stride if j < n_out - 1 else n - 1
        x, z, vx, vz = states[i, 0], states[i, 1], states[i, 2], states[i, 3]
        ju = np.uint64(j)
        aux[times + ju] = t[i]
        cross, dot = rotation_between(ax, az, x, z)  # the rotation from the anchor's leg
        if j % ANCHOR != 0 and dot > 0.0 and abs(cross) <= SERIES_LIMIT * dot:
            angle = anchor + small_atan(cross / dot)
        else:  # (an anchor, or a rotation too large for the series)
            angle = math.atan2(z, -x)
            if j % ANCHOR == 0:
                anchor, ax, az = angle, x, z
        aux[angles + ju] = angle
        aux[rates + ju] = (z * vx - x * vz) / (x * x + z * z)
        aux[xs + ju] = x
        aux[zs + ju] = z
    p[H.REPLAY_DT] = aux[o + 1] - aux[o] if n_out > 2 else aux[o + n_out - 1] - aux[o]  # (the spacing)
    p[H.REPLAY_N] = n_out


@njit(**KERNEL)
def passive_stance(passive, apex_height, speed, l_lo, out, samples, ws):
    """The stance of the passive runner ``passive`` (a :class:`~leglab.engine.stance.Runner`)
    from this apex with lift-off length ``l_lo``, sampled into ``samples``: the number of
    samples for the stance motor's table (:func:`set_replay`), 0 where the runner has no
    such stance (the table is then kept)."""
    passive.row[P_L_LO] = l_lo
    status, n = apex_step(passive, apex_height, speed, out, samples, ws)
    return n if n >= 2 and (status == OK or status == LIFTOFF_DOWNWARD) else 0


@njit(**KERNEL)
def flight_status(p, outcome, t_flight):
    """OK for a flight that ended in a touchdown that counts; else the step's status: the
    ground, no touchdown in time, or a flight too short to count (:data:`MIN_FLIGHT`)."""
    if outcome == k.TOUCHDOWN:
        return NO_FLIGHT if t_flight < MIN_FLIGHT * math.sqrt(p[H.L_TD] / p[H.G]) else OK
    return FELL_OVERRAN if outcome == k.GROUND else NO_LIFTOFF


@njit(**KERNEL)
def stance_status(outcome, x_rel):
    """The step status of a stance that ended with ``outcome`` other than lift-off."""
    if outcome == k.GROUND:
        return FELL_SLOWED if x_rel < 0.0 else FELL_OVERRAN
    if outcome == k.REVERSAL:
        return REVERSED
    if outcome == k.LEG_LIMIT:
        return OVERCOMPRESSED
    if outcome == k.TIMEOUT:
        return NO_LIFTOFF
    return INTEGRATION_FAILED


@njit(**KERNEL)
def _record(records, i, values):
    """Step ``i``'s record (the ``R_WIDTH`` values, in the order of the ``R_*`` slots)."""
    for q in range(R_WIDTH):
        records[i, q] = values[q]


class Loop(NamedTuple):
    """A hopper's closed loop: the hopper's row ``p`` and its tables ``aux`` (the leg's, the
    terrain's and the stance motor's, set up for the first stance; both updated in place),
    the passive runner's row and tables (its lift-off length set per step), the run's
    settings ``c`` (slots ``C_*``), the factor on the apex speed the controller sees at each
    step, and the integrator's tolerances."""

    p: np.ndarray
    aux: np.ndarray
    passive: np.ndarray
    paux: np.ndarray
    c: np.ndarray
    seen: np.ndarray
    rtol: float
    atol: float


@njit(**ALLOCATING)
def closed_loop(loop, state, steps, records):
    """``steps`` steps of the hopper (a :class:`Loop`) from ``state`` (``S_*``: an apex, or a
    lift-off); a record per step into ``records``.  Returns ``(records written, final
    status)``; ``state`` is updated in place after each successful step (the next step's
    start).
    """
    p, aux, passive, paux, c, seen, rtol, atol = loop
    ws = k.workspace()
    pws = st.workspace()
    out = np.empty(OUT_WIDTH)
    dt_stance = c[C_DT_STANCE]
    t_limit = c[C_T_LIMIT]
    cap = replay_capacity(c[C_REST_LENGTH], p[H.G], dt_stance)
    buf_t = np.empty(cap)
    buf_y = np.empty((cap, 4))  # (a stance's samples: the COM's state; not the hip's work)
    pbuf = np.empty((cap, 4))
    y0 = np.empty(H.STATE_SIZE)
    g = p[H.G]
    m = p[H.MASS]
    ground0 = c[C_GROUND0]
    x, z, vx, vz = state[S_X], state[S_Z], state[S_VX], state[S_VZ]
    theta, theta_rate = state[S_THETA], state[S_THETA_RATE]
    from_apex = state[S_FROM_APEX] != 0.0
    integral, previous = state[S_INTEGRAL], state[S_PREVIOUS]
    have_previous = state[S_HAVE_PREVIOUS] != 0.0
    t_stance, t_flight = state[S_T_STANCE], state[S_T_FLIGHT]
    status = OK
    n = 0
    replay = Runner(passive, paux, rtol, atol)
    replay_samples = Samples(dt_stance, buf_t, pbuf)
    passive_start = from_apex and z - ground0 >= c[C_PASSIVE_TD]  # (the runner has a step from it)
    stepped = False  # whether out holds the passive step from the start apex at leglab.step's tolerances
    if c[C_FIRST_REPLAY] != 0.0 and passive_start:
        n_rep = passive_stance(replay, z - ground0, vx, p[H.L_TD], out, replay_samples, pws)
        if n_rep > 0:
            set_replay(p, aux, buf_t, pbuf, n_rep, 1)
        stepped = rtol == PASSIVE_RTOL and atol == PASSIVE_ATOL  # (sampled or not, the same step)
    if c[C_PREDICT_FIRST] != 0.0 and passive_start:
        # the first step's durations: the passive runner's from the start apex, as leglab.step
        # gives them (its lift-off length the touchdown length); the state holds the fallbacks
        if not stepped:
            passive[P_L_LO] = p[H.L_TD]
            apex_step(Runner(passive, paux, PASSIVE_RTOL, PASSIVE_ATOL), z - ground0, vx, out,
                      Samples(0.0, buf_t, pbuf), pws)
        if math.isfinite(out[OUT_STANCE_TIME]):
            t_stance = out[OUT_STANCE_TIME]
        if math.isfinite(out[OUT_FLIGHT_TIME]):
            t_flight = out[OUT_FLIGHT_TIME]
    for index in range(steps):
        if x >= c[C_UNTIL_X]:
            break
        if vz < 0.0:
            status = LIFTOFF_DOWNWARD
            break
        if index == c[C_KICK_STEP]:
            vx2 = vx * vx + 2 * c[C_KICK_ENERGY] / m
            if vx2 <= 0.0:
                return n, KICK_TOO_LARGE
            vx = math.sqrt(vx2)
        # apex: the controller's lift-off length, the predictions
        t_apex = max(vz, 0.0) / g
        apex_x = x + vx * t_apex
        apex_y = z + vz * t_apex - 0.5 * g * t_apex * t_apex
        energy = m * (0.5 * vx ** 2 + g * apex_y)
        if c[C_PID] != 0.0:
            v_seen = vx * seen[index]
            e = c[C_SETPOINT] - m * (0.5 * v_seen ** 2 + g * apex_y)
            integral += e
            de = e - previous if have_previous else 0.0
            previous = e
            have_previous = True
            u = p[H.L_TD] + c[C_KP] * e + c[C_KI] * integral + c[C_KD] * de
            l_lo = min(max(u, c[C_LOWER]), c[C_UPPER])
        else:
            l_lo = c[C_FIXED]
        if c[C_PREDICT_MODEL] != 0.0 and apex_y - ground0 >= c[C_PASSIVE_TD]:
            passive[P_L_LO] = l_lo
            code, _ = apex_step(Runner(passive, paux, PASSIVE_RTOL, PASSIVE_ATOL), apex_y - ground0,
                                vx, out, Samples(0.0, buf_t, pbuf), pws)
            if code == OK:
                t_stance = out[OUT_STANCE_TIME]
                t_flight = out[OUT_FLIGHT_TIME]
        if c[C_MOTOR_MODEL] != 0.0 and apex_y - ground0 >= c[C_PASSIVE_TD]:
            n_rep = passive_stance(replay, apex_y - ground0, vx, l_lo, out, replay_samples, pws)
            if n_rep > 0:
                set_replay(p, aux, buf_t, pbuf, n_rep, 1)
        # flight
        p[H.PHASE] = H.FLIGHT
        p[H.X0] = x
        p[H.Z0] = z
        p[H.VX0] = vx
        p[H.VZ0] = vz
        p[H.L_LO] = l_lo
        p[H.T_SWING] = 0.0 if from_apex else c[C_SWING] * t_flight
        p[H.T_STANCE] = t_stance
        y0[0] = theta
        y0[1] = theta_rate
        y0[2] = 0.0
        y0[3] = 0.0
        y0[4] = 0.0
        outcome, t_fl, _ = k.integrate_phase(p, aux, y0, t_limit, rtol, atol, 0.0, buf_t, buf_y, ws)
        fl_status = flight_status(p, outcome, t_fl)
        if fl_status != OK:
            status = fl_status
            _record(records, n, (apex_x, apex_y, vx, energy, l_lo, math.nan, t_fl, math.nan,
                                 float(status)))
            n += 1
            break
        theta_td = k.flight_leg_angle(p, aux, t_fl, ws.y_end[0])
        length_td = flight_length(p, t_fl)
        xc = x + vx * t_fl
        zc = z + vz * t_fl - 0.5 * g * t_fl * t_fl
        vzc = vz - g * t_fl
        foot_x = xc + length_td * math.cos(theta_td)
        foot_z = terrain_height(p, aux, foot_x)
        # stance
        p[H.PHASE] = H.STANCE
        p[H.X_FOOT] = foot_x
        p[H.Z_FOOT] = foot_z
        p[H.THETA_TD] = theta_td
        y0[0] = xc - foot_x
        y0[1] = zc - foot_z
        y0[2] = vx
        y0[3] = vzc
        y0[4] = 0.0
        sample = dt_stance if c[C_REPLAY_LAST] != 0.0 else 0.0
        outcome, t_st, n_samples = k.integrate_phase(p, aux, y0, t_limit, rtol, atol, sample, buf_t,
                                                     buf_y, ws)
        ys = ws.y_end
        if outcome != k.LIFTOFF:
            status = stance_status(outcome, ys[0])
            _record(records, n, (apex_x, apex_y, vx, energy, l_lo, t_st, t_fl, math.nan,
                                 float(status)))
            n += 1
            break
        _record(records, n, (apex_x, apex_y, vx, energy, l_lo, t_st, t_fl, ys[4], float(OK)))
        n += 1
        if c[C_REPLAY_LAST] != 0.0:
            set_replay(p, aux, buf_t, buf_y, n_samples, 1)
        if c[C_PREDICT_MODEL] == 0.0:
            t_stance = t_st
            if not from_apex:
                t_flight = t_fl
        # lift-off: the next flight, the leg leaving at its kinematic angle and rate
        length2 = ys[0] * ys[0] + ys[1] * ys[1]
        x = foot_x + ys[0]
        z = foot_z + ys[1]
        vx = ys[2]
        vz = ys[3]
        theta = math.atan2(ys[1], -ys[0])
        theta_rate = (ys[1] * ys[2] - ys[0] * ys[3]) / length2
        from_apex = False
        state[S_X], state[S_Z], state[S_VX], state[S_VZ] = x, z, vx, vz
        state[S_THETA], state[S_THETA_RATE], state[S_FROM_APEX] = theta, theta_rate, 0.0
        state[S_INTEGRAL], state[S_PREVIOUS] = integral, previous
        state[S_HAVE_PREVIOUS] = 1.0 if have_previous else 0.0
        state[S_T_STANCE], state[S_T_FLIGHT] = t_stance, t_flight
    return n, status


class HopperBatch(NamedTuple):
    """A batch of closed loops: per hopper (row ``i`` of each), its row, its leg's and
    terrain's tables (``AUX[i]``; the stance motor's table is made per run, after them, at
    ``P[i, REPLAY_AT]``), the passive runner's row and tables, the run's settings, start
    state and sensed-speed factors; the steps and tolerances, shared; the results: the
    records, their count and the final status of each run."""

    P: np.ndarray
    AUX: np.ndarray
    PASSIVE: np.ndarray
    PAUX: np.ndarray
    C: np.ndarray
    S: np.ndarray
    SEEN: np.ndarray
    steps: int
    rtol: float
    atol: float
    RECORDS: np.ndarray
    COUNT: np.ndarray
    STATUS: np.ndarray


def _batch(batch, chunk, n_chunks):
    """:func:`closed_loop` for the points ``chunk, chunk + n_chunks, ...`` of the
    :class:`HopperBatch` ``batch``, each on its own copies of its rows."""
    P, C = batch.P, batch.C
    for i in range(chunk, batch.S.shape[0], n_chunks):
        p = P[i].copy()
        cap = replay_capacity(C[i, C_REST_LENGTH], p[H.G], C[i, C_DT_STANCE])
        at = int(p[H.REPLAY_AT])
        aux = np.zeros(at + H.REPLAY_COLUMNS * cap)
        aux[:at] = batch.AUX[i, :at]
        loop = Loop(p, aux, batch.PASSIVE[i].copy(), batch.PAUX[i], C[i], batch.SEEN[i],
                    batch.rtol, batch.atol)
        n, status = closed_loop(loop, batch.S[i].copy(), batch.steps, batch.RECORDS[i])
        batch.COUNT[i] = n
        batch.STATUS[i] = status


batch_kernel = BatchKernel(_batch, "batches of controlled hoppers")
