"""Apex-to-apex steps: closed-form flight around an integrated stance (compiled)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL
from ..legs._laws import REST_LENGTH
from . import dop853 as rk
from . import driver
from . import stance as st
from ._roots import illinois_guess, illinois_update
from ._layout import (
    ANGLE,
    GRAVITY,
    L_TD,
    LEG,
    OUT_APEX,
    OUT_FLIGHT_TIME,
    OUT_LIFTOFF,
    LIFTOFF_FORCE,
    LIFTOFF_LENGTH,
    OUT_SPEED,
    OUT_STANCE_TIME,
    OUT_STEP_LENGTH,
    OUT_TD_ANGLE,
    OUT_WIDTH,
    RETRACTION_SPEED,
)
from .status import StepStatus

OK = int(StepStatus.OK)
APEX_BELOW_TOUCHDOWN = int(StepStatus.APEX_BELOW_TOUCHDOWN)
FELL_SLOWED = int(StepStatus.FELL_SLOWED)
FELL_OVERRAN = int(StepStatus.FELL_OVERRAN)
REVERSED = int(StepStatus.REVERSED)
NO_LIFTOFF = int(StepStatus.NO_LIFTOFF)
LIFTOFF_DOWNWARD = int(StepStatus.LIFTOFF_DOWNWARD)
INTEGRATION_FAILED = int(StepStatus.INTEGRATION_FAILED)
LEG_LIMIT = int(StepStatus.LEG_LIMIT)
LEG_PAST_VERTICAL = int(StepStatus.LEG_PAST_VERTICAL)

#: stance time limit in units of sqrt(L0 / g)
STANCE_TIME_LIMIT = 50.0


@njit(cache=True, error_model="numpy", inline="always")
def _clearance(apex_height, g, l_td, alpha0, omega, t):
    """Height of the foot above the ground t after apex (leg rotating at omega)."""
    return apex_height - 0.5 * g * t * t - l_td * math.sin(alpha0 + omega * t)


@njit(**KERNEL)
def touchdown_time(row, apex_height):
    """Fall time from apex to touchdown and the landing angle.

    With a fixed angle of attack in closed form; with swing-leg retraction the
    first root of the foot's clearance, bracketed on a grid and refined by the
    Illinois method.  The time is -1 when the apex is below the touchdown height
    and -2 when the rotating leg passes the vertical (or reaches the ground
    angle) before the foot touches down.
    """
    g = row[GRAVITY]
    a0 = row[ANGLE]
    w = row[RETRACTION_SPEED]
    l_td = row[L_TD]
    if not (apex_height >= l_td * math.sin(a0)):
        return -1.0, a0
    if w == 0.0:
        return math.sqrt(2.0 * (apex_height - l_td * math.sin(a0)) / g), a0
    t_end = math.sqrt(2.0 * apex_height / g)
    t_sweep = (0.5 * math.pi - a0) / w if w > 0.0 else a0 / -w
    limit = t_sweep < t_end
    if limit:
        t_end = t_sweep
    n = 16
    a = 0.0
    fa = _clearance(apex_height, g, l_td, a0, w, 0.0)
    b = -1.0
    fb = 0.0
    for k in range(1, n + 1):
        tk = t_end * k / n
        fk = _clearance(apex_height, g, l_td, a0, w, tk)
        if fk <= 0.0:
            b = tk
            fb = fk
            break
        a = tk
        fa = fk
    if b < 0.0:
        return -2.0, a0 + w * t_end
    side = 0
    for _ in range(100):
        if fb == 0.0 or b - a <= 1e-16 * b:
            break
        c = illinois_guess(a, b, fa, fb)
        fc = _clearance(apex_height, g, l_td, a0, w, c)
        a, b, fa, fb, side = illinois_update(a, b, fa, fb, side, c, fc)
    return b, a0 + w * b


@njit(**KERNEL)
def touchdown(row, apex_height, speed, y0):
    """Fall from apex to touchdown in closed form; the stance start state into ``y0``.

    Returns ``(fall time, landing angle)``; the time is negative when there is
    no touchdown (see :func:`touchdown_time`).
    """
    if not (speed > 0.0):
        return -1.0, row[ANGLE]
    t_down, alpha = touchdown_time(row, apex_height)
    if t_down < 0.0:
        return t_down, alpha
    l_td = row[L_TD]
    y0[0] = -l_td * math.cos(alpha)
    y0[1] = l_td * math.sin(alpha)
    y0[2] = speed
    y0[3] = -row[GRAVITY] * t_down
    return t_down, alpha


@njit(cache=True, error_model="numpy", inline="always")
def stance_time_limit(row):
    return STANCE_TIME_LIMIT * math.sqrt(row[LEG + REST_LENGTH] / row[GRAVITY])


@njit(**KERNEL)
def after_stance(row, outcome, t_end, y, t_down, speed, x_td, out):
    """Status of the step and, after lift-off, the next apex in closed form into ``out``."""
    g = row[GRAVITY]
    out[OUT_STANCE_TIME] = t_end
    if outcome == st.GROUND:
        return FELL_SLOWED if y[0] < 0.0 else FELL_OVERRAN
    if outcome == st.REVERSAL:
        return REVERSED
    if outcome == st.LEG_LIMIT:
        return LEG_LIMIT
    if outcome == st.TIMEOUT:
        return NO_LIFTOFF
    if outcome == st.STEP_FAILED:
        return INTEGRATION_FAILED
    out[OUT_LIFTOFF] = LIFTOFF_FORCE if outcome == st.UNLOADED else LIFTOFF_LENGTH
    vz = y[3]
    if not (math.isfinite(y[0]) and math.isfinite(y[1]) and math.isfinite(y[2]) and math.isfinite(vz)):
        return INTEGRATION_FAILED
    if vz <= 0.0:
        return LIFTOFF_DOWNWARD
    t_up = vz / g
    out[OUT_APEX] = y[1] + 0.5 * vz * vz / g
    out[OUT_SPEED] = y[2]
    out[OUT_FLIGHT_TIME] = t_down + t_up
    out[OUT_STEP_LENGTH] = speed * t_down - x_td + y[0] + y[2] * t_up
    return OK


@njit(**KERNEL)
def clear(out):
    for k in range(OUT_WIDTH):
        out[k] = math.nan


@njit(inline="always", **KERNEL)
def apex_step(runner, apex_height, speed, out, samples, ws):
    """One step of ``runner`` (a :class:`~leglab.engine.stance.Runner`) from apex
    ``(apex_height, speed)``; writes ``out[OUT_WIDTH]``, and with ``samples.dt > 0`` the
    stance's trajectory into ``samples`` (:class:`~leglab.engine.driver.Samples`).

    Returns ``(status, n_samples)``; ``ws`` is a :func:`~leglab.engine.stance.workspace`
    (its ``y0`` holds the touchdown state).
    """
    row = runner.row
    clear(out)
    y0 = ws.y0
    t_down, alpha = touchdown(row, apex_height, speed, y0)
    out[OUT_TD_ANGLE] = alpha
    if t_down < 0.0:
        return (APEX_BELOW_TOUCHDOWN if t_down == -1.0 else LEG_PAST_VERTICAL), 0
    x_td = y0[0]
    outcome, t_end, n_samples = st.integrate_stance(runner, y0, stance_time_limit(row), samples, ws)
    return after_stance(row, outcome, t_end, ws.y_end, t_down, speed, x_td, out), n_samples


@njit(**KERNEL)
def step_kernel(row, aux, apex_height, speed, rtol, atol, out, sample_dt, buf_t, buf_y, ws):
    """:func:`apex_step` for callers in Python: its arguments flat, since numba's
    dispatcher types a tuple argument in Python, at a cost comparable with a step's."""
    return apex_step(st.Runner(row, aux, rtol, atol), apex_height, speed, out,
                     driver.Samples(sample_dt, buf_t, buf_y), ws)


# a batch lane's point, in its ``point`` array
P_INDEX = 0  # index of the point in the batch
P_STEPS = 1  # successful steps so far
P_APEX = 2  # last apex reached: height (m)
P_SPEED = 3  # and horizontal speed (m/s)
P_T_DOWN = 4  # fall time of the current step
P_X_TD = 5  # COM relative to the foot at its touchdown
P_WIDTH = 6


class Batch(NamedTuple):
    """A batch of (model row, start apex) points, its results and its settings: what
    every batch kernel shares (numba passes it as a struct)."""

    rows: np.ndarray  # the points' packed model rows (n × width)
    aux: np.ndarray  # the rows' auxiliary table (tabulated laws)
    apex_height: np.ndarray  # start apex height (m), per point
    speed: np.ndarray  # start horizontal speed (m/s), per point
    max_steps: int  # steps to run each point for at most
    rtol: float  # the integrator's tolerances
    atol: float
    out: np.ndarray  # each point's last step (n × OUT_WIDTH)
    count: np.ndarray  # each point's successful steps
    status: np.ndarray  # and its final status
    keep_apex: bool  # ``out``'s apex fields hold the last apex reached


class Lane(NamedTuple):
    """A lane's own arrays: the model row it reads at every stage, its point
    (slots ``P_*``) and its current step's result (``OUT_WIDTH``)."""

    row: np.ndarray
    point: np.ndarray
    res: np.ndarray


@njit(**ALLOCATING)
def make_lane(width):
    """A fresh :class:`Lane` for model rows of ``width`` slots."""
    return Lane(np.empty(width), np.empty(P_WIDTH), np.empty(OUT_WIDTH))


@njit(**KERNEL)
def lane_begin_step(batch, lane, ws):
    """Touchdown from the lane's last apex and the stance set up; OK, or the
    status that ends the point before any stance."""
    row, point, res = lane
    clear(res)
    y0 = ws.y0
    t_down, alpha = touchdown(row, point[P_APEX], point[P_SPEED], y0)
    res[OUT_TD_ANGLE] = alpha
    if t_down < 0.0:
        return APEX_BELOW_TOUCHDOWN if t_down == -1.0 else LEG_PAST_VERTICAL
    point[P_T_DOWN] = t_down
    point[P_X_TD] = y0[0]
    driver.begin(st.PassiveStance(row, batch.aux), y0, stance_time_limit(row), batch.rtol,
                 batch.atol, ws)
    return OK


@njit(**KERNEL)
def _stance_after_rk(model, rtol, atol, ws):
    """Judge a Runge–Kutta step of the stance in ``ws`` and go on: -1 while the stance
    goes on, else its outcome.  (The batch's hot call: it takes only what it needs.)"""
    code = driver.check(model, rtol, atol, ws)
    if code == driver.REJECTED:
        return -1
    if code == driver.ACCEPTED:
        return -1 if driver.advance(model, ws) else st.TIMEOUT
    return code


@njit(inline="always", **KERNEL)
def _lane_after_rk(batch, lane, ws):
    """Judge the lane's Runge–Kutta step and go on; -1 while its point runs on,
    else the point's final status (as chained :func:`apex_step` calls would end)."""
    code = _stance_after_rk(st.PassiveStance(lane.row, batch.aux), batch.rtol, batch.atol, ws)
    if code < 0:
        return -1
    return lane_stance_over(batch, lane, ws, code)


@njit(**KERNEL)
def lane_stance_over(batch, lane, ws, code):
    """The lane's stance ended with outcome ``code`` (its end state in ``ws``): the
    step's result, and the next stance set up in ``ws`` (-1) or the point's final
    status."""
    row, point, res = lane
    status = after_stance(row, code, driver.end_time(ws, code), ws.y_end, point[P_T_DOWN],
                          point[P_SPEED], point[P_X_TD], res)
    if status != OK:
        return status
    point[P_STEPS] += 1.0
    point[P_APEX] = res[OUT_APEX]
    point[P_SPEED] = res[OUT_SPEED]
    if point[P_STEPS] >= batch.max_steps:
        return OK
    status = lane_begin_step(batch, lane, ws)
    return -1 if status == OK else status


@njit(**KERNEL)
def lane_finish(batch, lane, code):
    """The lane's point ended with status ``code``: its results into the batch's."""
    point, res = lane.point, lane.res
    i = int(point[P_INDEX])
    if batch.keep_apex:
        res[OUT_APEX] = point[P_APEX]
        res[OUT_SPEED] = point[P_SPEED]
    out = batch.out
    for q in range(OUT_WIDTH):
        out[i, q] = res[q]
    batch.count[i] = int(point[P_STEPS])
    batch.status[i] = code


@njit(inline="always", **KERNEL)
def lane_point_start(batch, i, lane):
    """A lane takes point ``i``: its model row into ``lane.row`` (the lane's own, read
    at every stage), its start apex and step count into ``lane.point``."""
    rows, row, point = batch.rows, lane.row, lane.point
    for q in range(row.shape[0]):
        row[q] = rows[i, q]
    point[P_INDEX] = i
    point[P_STEPS] = 0.0
    point[P_APEX] = batch.apex_height[i]
    point[P_SPEED] = batch.speed[i]


@njit(**KERNEL)
def _lane_load(batch, i, stride, lane, ws):
    """Start the lane on the next point from ``i`` on (every ``stride``-th) that
    gets to a stance, finishing the others; returns (next i, whether loaded)."""
    n = batch.apex_height.shape[0]
    while i < n:
        lane_point_start(batch, i, lane)
        code = OK
        if batch.max_steps > 0:
            code = lane_begin_step(batch, lane, ws)
            if code == OK:
                return i + stride, True
        else:
            clear(lane.res)
        lane_finish(batch, lane, code)
        i += stride
    return i, False


@njit(**KERNEL)
def lane_run_out(batch, lane, ws):
    """Run a lane's current point to its end alone."""
    while True:
        rk.rk_step(lane.row, batch.aux, 0.0, ws.y, ws.scalars[driver.S_H], ws.K, ws.y_new)
        code = _lane_after_rk(batch, lane, ws)
        if code >= 0:
            lane_finish(batch, lane, code)
            return


@njit(**KERNEL)
def run_points(batch, first, stride, a, b, ws_a, ws_b):
    """Chained :func:`apex_step` calls for the points ``first, first + stride, ...`` of a batch,
    two at a time: lanes ``a`` and ``b`` (workspaces ``ws_a``, ``ws_b``) step their
    stances together (``rk_step2``), each taking the next point as soon as its own ends."""
    i = np.int64(first)  # keep index arithmetic signed
    i, live_a = _lane_load(batch, i, stride, a, ws_a)
    i, live_b = _lane_load(batch, i, stride, b, ws_b)
    sc_a = ws_a.scalars
    sc_b = ws_b.scalars
    while live_a and live_b:
        rk.rk_step2(a.row, b.row, batch.aux, ws_a.y, ws_b.y, sc_a[driver.S_H], sc_b[driver.S_H],
                    ws_a.K, ws_b.K, ws_a.y_new, ws_b.y_new)
        code = _lane_after_rk(batch, a, ws_a)
        if code >= 0:
            lane_finish(batch, a, code)
            i, live_a = _lane_load(batch, i, stride, a, ws_a)
        code = _lane_after_rk(batch, b, ws_b)
        if code >= 0:
            lane_finish(batch, b, code)
            i, live_b = _lane_load(batch, i, stride, b, ws_b)
    if live_a:
        lane_run_out(batch, a, ws_a)
    if live_b:
        lane_run_out(batch, b, ws_b)
