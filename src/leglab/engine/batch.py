"""The batch engine: many (model, start) pairs on all threads.

:func:`run_batch` deals the points to chunks over the threads.  A chunk runs
in :func:`run_lanes` when every leg in the batch follows one of ``LANE_LAWS``
(:func:`lanes_kernel`), else in :func:`leglab.engine.step.run_points` (two stances
side by side, :func:`pairs_kernel`).

:func:`run_lanes` is :func:`leglab.engine.step.run_points` for a batch whose legs
all follow the telescopic or all the pantograph law (the laws inlined into the
stages).  Its points run in ``LANES`` lanes; each pass takes one Runge–Kutta step
in every lane (``rk_lanes_*``, a loop the compiler vectorises, see
``tools/generate_dop853.py``) and then judges each lane in scalar code, as
:func:`leglab.engine.driver.check` and ``advance`` do.  Only the
rare steps that end a stance (an event, a failure, the time limit) go through
the scalar engine's own functions, on one scalar workspace that the lane's data
are copied into.  A lane whose point ends takes the next one.  The arithmetic
is the scalar engine's, operation for operation, so results are identical bit
for bit (a test checks this).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from .._jit import KERNEL
from .._jit import batch_kernel as batch_kernel_of
from ..legs._laws import LANE_LAWS as _LAWS_BY_NAME
from . import dop853 as rk
from . import driver
from . import stance as st
from . import _dop853_unrolled as _unrolled
from ._layout import (LANES, LEG, LIN_H, LIN_K0, LIN_ROW, LIN_Y, LOUT_ERR, LOUT_G, LOUT_GROW,
                      LOUT_K, LOUT_ROWS, LOUT_SHRINK, LOUT_Y_NEW, OUT_WIDTH)
from .step import (
    OK,
    P_WIDTH,
    Batch,
    Lane,
    clear,
    lane_begin_step,
    lane_finish,
    lane_point_start,
    lane_run_out,
    lane_stance_over,
    make_lane,
    run_points,
)

# Each lane law has a type of its own, so that the batch kernel compiles per law, on
# first use, with that law's lane step only (a kernel that chose the step by a law code
# at run time compiled them all).  Their one field is the law code, for reading; numba
# tells them apart by their class.  One type per entry of ``LANE_LAWS``, with the
# generator's ``rk_lanes_<name>``.
_TYPES = {name: NamedTuple(f"{''.join(p.capitalize() for p in name.split('_'))}Lanes", [("law", int)])
          for name in _LAWS_BY_NAME}
_LANE_STEPS = {_TYPES[name]: getattr(_unrolled, f"rk_lanes_{name}") for name in _LAWS_BY_NAME}
#: the law type of each lane law code (what :func:`lanes_kernel` takes)
LANE_LAW_TYPES = {code: _TYPES[name](code) for name, code in _LAWS_BY_NAME.items()}
#: the law codes with a lane kernel
LANE_LAWS = tuple(LANE_LAW_TYPES)
globals().update({t.__name__: t for t in _TYPES.values()})  # (numba's cache finds them by name)


def lanes_step(law, lin, lout, aux, rtol, atol):
    """One Runge–Kutta step in every lane (``rk_lanes_<law>``) for the lane law ``law``
    (an instance of one of the ``*Lanes`` types); compiled code only."""
    raise NotImplementedError


@overload(lanes_step, jit_options=KERNEL)
def _lanes_step(law, lin, lout, aux, rtol, atol):
    step = _LANE_STEPS.get(getattr(law, "instance_class", None))
    if step is None:
        return None

    def impl(law, lin, lout, aux, rtol, atol):
        step(lin, lout, aux, rtol, atol)
    return impl

# a lane's integrator scalars, in ``ls[lane]``
LS_T = 0  # time since touchdown at the start of the current step
LS_T_MAX = 1  # stance time limit
LS_ARMED = 2  # 1 once the leg has compressed: lift-off may count
LS_REJECTED = 3  # 1 once the current step has been rejected
LS_LIVE = 4  # 1 while the lane has a point
LS_G = 5  # event values at the state (4)
LS_CHECKS = LS_G + st.N_EVENTS  # steps judged in this stance (the driver's STEP_BUDGET)
LS_WIDTH = LS_CHECKS + 1
N = st.STATE_SIZE

#: once a chunk has no more points to hand out and at most this many lanes run,
#: they finish one by one in the scalar engine: a pass of the lane kernel costs
#: about as much as four scalar steps
RUN_OUT = 4


@njit(inline="always", **KERNEL)
def _next_point(i, stride):
    """The point after ``i`` in a chunk: chunks take groups of ``LANES`` neighbouring
    points, every ``stride``-th group, so that a chunk's points spread over the
    batch (the threads' loads even out) while its lanes hold neighbours."""
    i += 1
    if i % LANES == 0:
        i += (stride - 1) * LANES
    return i


class Lanes(NamedTuple):
    """A chunk's ``LANES`` lanes: the interleaved arrays ``rk_lanes_*`` reads and writes
    (slot ``(SLOT + k) * LANES + lane``), each lane's integrator scalars (``LS_*``)
    and each lane's own :class:`~leglab.engine.step.Lane` arrays, one row per lane."""

    lin: np.ndarray  # the step's inputs: state, first stage, step size, model row
    lout: np.ndarray  # its outputs: stages, end state, error, events, step factors
    ls: np.ndarray  # LANES × LS_WIDTH
    rows: np.ndarray  # LANES × width: each lane's model row
    points: np.ndarray  # LANES × P_WIDTH
    results: np.ndarray  # LANES × OUT_WIDTH


@njit(inline="always", **KERNEL)
def _lane(lanes, lane):
    """Lane ``lane``'s own arrays, as the scalar engine's functions take them."""
    return Lane(lanes.rows[lane], lanes.points[lane], lanes.results[lane])


@njit(**KERNEL)
def _lane_take(ws, lane, lanes):
    """Lane ``lane``'s stance, as the driver's ``begin`` left it in ``ws``, into the lane arrays."""
    lin, ls = lanes.lin, lanes.ls
    K, y, g_old, sc = ws.K, ws.y, ws.g_old, ws.scalars
    for k in range(N):
        lin[(LIN_Y + k) * LANES + lane] = y[k]
        lin[(LIN_K0 + k) * LANES + lane] = K[0, k]
    for k in range(st.N_EVENTS):
        ls[lane, LS_G + k] = g_old[k]
    lin[LIN_H * LANES + lane] = sc[driver.S_H]
    ls[lane, LS_T] = sc[driver.S_T]
    ls[lane, LS_T_MAX] = sc[driver.S_T_MAX]
    ls[lane, LS_ARMED] = sc[driver.S_ARMED]
    ls[lane, LS_REJECTED] = 0.0
    ls[lane, LS_CHECKS] = sc[driver.S_N_CHECKS]


@njit(**KERNEL)
def _lane_give(ws, lane, lanes):
    """The lane's current step into the scalar workspace ``ws``: its state and
    step size; after a pass of ``rk_lanes_*``, also the step's stages and end."""
    lin, lout, ls = lanes.lin, lanes.lout, lanes.ls
    K, y, y_new, g_old, g_new, sc = ws.K, ws.y, ws.y_new, ws.g_old, ws.g_new, ws.scalars
    for k in range(N):
        y[k] = lin[(LIN_Y + k) * LANES + lane]
        y_new[k] = lout[(LOUT_Y_NEW + k) * LANES + lane]
        K[0, k] = lin[(LIN_K0 + k) * LANES + lane]
        for s in range(1, rk.N_STAGES + 1):
            K[s, k] = lout[(LOUT_K + N * (s - 1) + k) * LANES + lane]
    for k in range(st.N_EVENTS):
        g_old[k] = ls[lane, LS_G + k]
        g_new[k] = lout[(LOUT_G + k) * LANES + lane]
    sc[driver.S_T] = ls[lane, LS_T]
    sc[driver.S_H] = lin[LIN_H * LANES + lane]
    sc[driver.S_ARMED] = ls[lane, LS_ARMED]
    sc[driver.S_REJECTED] = ls[lane, LS_REJECTED]
    sc[driver.S_T_MAX] = ls[lane, LS_T_MAX]
    sc[driver.S_N_CHECKS] = ls[lane, LS_CHECKS]


@njit(**KERNEL)
def _lane_load(batch, i, stride, lane, lanes, ws):
    """Start lane ``lane`` on the next point from ``i`` on (every ``stride``-th) that
    gets to a stance, finishing the others; returns the next ``i``."""
    n = batch.apex_height.shape[0]
    width = batch.rows.shape[1]
    lin, ls = lanes.lin, lanes.ls
    own = _lane(lanes, lane)
    row = own.row
    while i < n:
        lane_point_start(batch, i, own)
        for q in range(width):
            lin[(LIN_ROW + q) * LANES + lane] = row[q]
        code = OK
        if batch.max_steps > 0:
            code = lane_begin_step(batch, own, ws)
            if code == OK:
                _lane_take(ws, lane, lanes)
                ls[lane, LS_LIVE] = 1.0
                return _next_point(i, stride)
        else:
            clear(own.res)
        lane_finish(batch, own, code)
        i = _next_point(i, stride)
    ls[lane, LS_LIVE] = 0.0
    lin[LIN_H * LANES + lane] = 0.0
    return i


@njit(inline="always", **KERNEL)
def _lane_judge(batch, lane, lanes, ws):
    """Judge the lane's step (the driver's ``check`` and ``advance`` on the lane
    arrays): -2 while its stance goes on, -1 when the next stance of its point is
    set up, else the point's final status."""
    lin, lout, ls = lanes.lin, lanes.lout, lanes.ls
    own = _lane(lanes, lane)
    h = lin[LIN_H * LANES + lane]
    err = lout[LOUT_ERR * LANES + lane]
    ls[lane, LS_CHECKS] += 1.0
    if ls[lane, LS_CHECKS] > driver.STEP_BUDGET:  # (out of its budget: a failed step)
        _lane_give(ws, lane, lanes)
        for k in range(N):
            ws.y_end[k] = ws.y[k]
        return lane_stance_over(batch, own, ws, st.STEP_FAILED)
    if not (err < 1.0):
        h, failed = driver.after_rejection(h, lout[LOUT_SHRINK * LANES + lane], ls[lane, LS_T_MAX])
        lin[LIN_H * LANES + lane] = h
        ls[lane, LS_REJECTED] = 1.0
        if not failed:
            return -2
        code = st.STEP_FAILED
        _lane_give(ws, lane, lanes)
        for k in range(N):
            ws.y_end[k] = ws.y[k]
    else:
        g = LOUT_G * LANES + lane
        model = st.PassiveStance(own.row, batch.aux)
        armed = ls[lane, LS_ARMED] != 0.0
        crossing = False
        for which in range(st.N_EVENTS):
            crossing |= driver.crossed(model, which, armed, ls[lane, LS_G + which],
                                       lout[g + which * LANES])
        if not crossing:  # accepted, no event: advance
            factor = driver.held(lout[LOUT_GROW * LANES + lane], ls[lane, LS_REJECTED] != 0.0)
            t, h_next, more = driver.after_acceptance(ls[lane, LS_T], h, factor, ls[lane, LS_T_MAX])
            ls[lane, LS_T] = t
            for k in range(N):
                lin[(LIN_Y + k) * LANES + lane] = lout[(LOUT_Y_NEW + k) * LANES + lane]
                lin[(LIN_K0 + k) * LANES + lane] = lout[(LOUT_K + N * (rk.N_STAGES - 1) + k) * LANES + lane]
            for k in range(st.N_EVENTS):
                ls[lane, LS_G + k] = lout[g + k * LANES]
            ls[lane, LS_ARMED] = 1.0 if driver.arm(model, armed, ls[lane, LS_G + st.LIFTOFF]) else 0.0
            ls[lane, LS_REJECTED] = 0.0
            if more:
                lin[LIN_H * LANES + lane] = h_next
                return -2
            code = st.TIMEOUT
            _lane_give(ws, lane, lanes)
            ws.scalars[driver.S_T] = t
            for k in range(N):
                ws.y_end[k] = ws.y[k]
        else:  # the stance ends in this step: locate the event on the interpolant
            _lane_give(ws, lane, lanes)
            code = driver.events_in_step(model, ws)
    return lane_stance_over(batch, own, ws, code)


@njit(**KERNEL)
def run_lanes(batch, first, stride, law, lanes, ws):
    """:func:`leglab.engine.step.run_points` for legs of the lane law ``law`` (one of
    ``LANE_LAW_TYPES``), ``LANES`` points at a time."""
    i = np.int64(first)  # keep index arithmetic signed
    lin, lout, ls, aux = lanes.lin, lanes.lout, lanes.ls, batch.aux
    rtol, atol = batch.rtol, batch.atol
    live = 0
    for lane in range(LANES):
        i = _lane_load(batch, i, stride, lane, lanes, ws)
        live += ls[lane, LS_LIVE] != 0.0
    n = batch.apex_height.shape[0]
    while live > 0:
        if live <= RUN_OUT and i >= n:
            for lane in range(LANES):
                if ls[lane, LS_LIVE] != 0.0:
                    _lane_give(ws, lane, lanes)
                    lane_run_out(batch, _lane(lanes, lane), ws)
            return
        lanes_step(law, lin, lout, aux, rtol, atol)
        for lane in range(LANES):
            if ls[lane, LS_LIVE] == 0.0:
                continue
            code = _lane_judge(batch, lane, lanes, ws)
            if code == -2:
                continue
            if code == -1:
                _lane_take(ws, lane, lanes)
                continue
            lane_finish(batch, _lane(lanes, lane), code)
            i = _lane_load(batch, i, stride, lane, lanes, ws)
            if ls[lane, LS_LIVE] == 0.0:
                live -= 1


def lane_law(rows) -> int:
    """The law code shared by every leg in ``rows`` if it has a lane kernel, else -1."""
    if rows.shape[0] == 0:
        return -1
    kind = rows[0, LEG]
    if not np.all(rows[:, LEG] == kind) or int(kind) not in LANE_LAWS:
        return -1
    return int(kind)


def run_batch(rows, aux, apex_height, speed, max_steps, rtol, atol, out, count, status, keep_apex):
    """Up to ``max_steps`` chained steps (:func:`leglab.engine.step.apex_step`) of many
    (model row, start) pairs, on all threads: in SIMD lanes (:func:`lanes_kernel`) when every leg follows one law of
    ``LANE_LAWS``, else two at a time (:func:`pairs_kernel`).  Each kernel compiles on
    its first use, so a batch compiles the path it takes only."""
    kind = lane_law(rows)
    batch = Batch(rows, aux, apex_height, speed, int(max_steps), float(rtol), float(atol), out,
                  count, status, bool(keep_apex))
    if kind >= 0:
        lanes_kernel(rows.shape[0], batch, LANE_LAW_TYPES[kind])
    else:
        pairs_kernel(rows.shape[0], batch)


@batch_kernel_of("batches of steps")
def lanes_kernel(batch, law, chunk, n_chunks):
    """The batch engine for legs of one lane law ``law`` (of ``LANE_LAW_TYPES``, each
    compiled on its first use): chunk ``chunk`` of
    the points dealt to ``n_chunks`` interleaved chunks (see :func:`leglab._jit.batch_chunks`
    and :class:`leglab._jit.BatchKernel`), so that neighbouring, similarly costly points
    spread over the threads, in :func:`run_lanes`.  The kernels keep no reference counts,
    so the threads share the input arrays without contending."""
    width = batch.rows.shape[1]
    lanes = Lanes(np.zeros((LIN_ROW + width) * LANES), np.zeros(LOUT_ROWS * LANES),
                  np.zeros((LANES, LS_WIDTH)), np.zeros((LANES, width)),
                  np.zeros((LANES, P_WIDTH)), np.zeros((LANES, OUT_WIDTH)))
    run_lanes(batch, chunk * LANES, n_chunks, law, lanes, st.workspace())


@batch_kernel_of("batches of mixed legs")
def pairs_kernel(batch, chunk, n_chunks):
    """The batch engine for any legs: as :func:`lanes_kernel`, each chunk two points at a
    time (:func:`~leglab.engine.step.run_points`)."""
    width = batch.rows.shape[1]
    run_points(batch, chunk, n_chunks, make_lane(width), make_lane(width), st.workspace(),
               st.workspace())
