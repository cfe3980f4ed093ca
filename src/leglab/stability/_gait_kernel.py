"""Compiled Newton iterations for periodic gaits.

:func:`newton_gait_tangent` (the default) takes the Jacobian from the variational
equations (:mod:`leglab.engine.tangent`): one period map per evaluation, for every leg
law.  :func:`newton_gait` is the cross-check with Richardson differences on the SIMD lanes of
the batch engine: each iteration runs the period map at the apex state and at the eight
points of the differences in one pass of the lanes kernel.  Both take the Newton step along
the energy level for a conservative runner, and halve it until the residual shrinks.  The
differences' arithmetic is that of ``leglab.stability.gaits`` (the same difference points,
the same extrapolation, the same acceptance rule), whose Python loop remains for legs
without a lane kernel (two-segment, tabulated).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL
from ..engine._layout import ANGLE, GRAVITY, L_TD, LEG, MASS, OUT_APEX, OUT_SPEED, OUT_WIDTH
from ..engine.batch import lanes_kernel
from ..engine.stance import Runner, workspace
from ..engine.step import Batch
from ..engine.tangent import period_map_with_jacobian, tangent_workspace
from ..legs._laws import REST_LENGTH

_LANES = lanes_kernel.kernel

# result slots
R_Y, R_V, R_RESIDUAL, R_ITERATIONS, R_STATUS = 0, 1, 2, 3, 4
R_J = 5  # J00, J01, J10, J11
R_ERROR = 9
R_FIRST = 10  # the status of the first step from the guess (newton_gait_tangent)
R_WIDTH = 11
# statuses
CONVERGED, NOT_CONVERGED, FELL = 0, 1, 2
#: the variational Jacobian's error estimate: its change at this many times the tolerance
LOOSER = 100.0
#: Newton's far iterations: the period map's tolerance while the residual is above
COARSE_RTOL, COARSE_ABOVE = 1e-8, 1e-3


class Newton(NamedTuple):
    """Newton's method for a period-``period`` gait: along the energy level for a
    ``conservative`` runner; the period map's tolerances; at most ``max_iterations``; a
    residual (m, m/s) below ``tol`` converges, one that no step reduces converges below
    ``noise_tol`` (the engine's noise floor)."""

    period: int
    conservative: bool
    rtol: float
    atol: float
    max_iterations: int
    tol: float
    noise_tol: float


@njit(**ALLOCATING)
def _points(row, y, v, step, ys, vs):
    """The state and the eight Richardson points into ys[0..8], vs[0..8]; (hy, hv), hy 0
    where there is no room above the touchdown height."""
    hy = step * row[LEG + REST_LENGTH]
    hv = step * v
    room = y - row[L_TD] * math.sin(row[ANGLE])
    if room < 2 * hy:
        hy = 0.5 * room
    ys[0], vs[0] = y, v
    k = 1
    for h in (1.0, 0.5):
        ys[k], vs[k] = y + h * hy, v
        ys[k + 1], vs[k + 1] = y - h * hy, v
        ys[k + 2], vs[k + 2] = y, v + h * hv
        ys[k + 3], vs[k + 3] = y, v - h * hv
        k += 4
    return hy, hv


@njit(**ALLOCATING)
def _richardson(out, hy, hv, J):
    """J from the period map at the eight points (out[1..8]); the error estimate."""
    err = 0.0
    for comp, col in ((0, OUT_APEX), (1, OUT_SPEED)):
        d0y = (out[1, col] - out[2, col]) / (2 * hy)
        d0v = (out[3, col] - out[4, col]) / (2 * hv)
        d1y = (out[5, col] - out[6, col]) / (2 * 0.5 * hy)
        d1v = (out[7, col] - out[8, col]) / (2 * 0.5 * hv)
        J[comp, 0] = (4.0 * d1y - d0y) / 3.0
        J[comp, 1] = (4.0 * d1v - d0v) / 3.0
        err = max(err, abs(d1y - d0y) / 3.0, abs(d1v - d0v) / 3.0)
    return err


@njit(**KERNEL)
def trial_point(y, v, dy, dv, conservative, energy, m, g):
    """The Newton step's trial apex: (y + dy, v + dv), or on the energy level (v from y)."""
    y_new = y + dy
    if conservative:
        v2 = 2.0 * (energy / m - g * y_new)
        return y_new, math.sqrt(v2) if v2 > 0.0 else math.nan
    return y_new, v + dv


@njit(**KERNEL)
def newton_direction(J, r0, r1, conservative, g, v):
    """The Newton step for the residual (r0, r1) with the period map's Jacobian J: along
    the energy level for a conservative runner (v follows y, dv/dy = -g / v)."""
    if conservative:
        dv = -g / v
        dy = -r0 / (J[0, 0] + J[0, 1] * dv - 1.0)
        return dy, dv * dy
    a, b, c, d = J[0, 0] - 1.0, J[0, 1], J[1, 0], J[1, 1] - 1.0
    det = a * d - b * c
    return (-r0 * d + b * r1) / det, (-a * r1 + c * r0) / det


@njit(**KERNEL)
def _residual(runner, y, v, period, out, J, ws, tw):
    """The period map of ``runner`` at (y, v) with its Jacobian into ``J``: the residual's
    max norm (inf where the runner falls) and the status of the first step."""
    n, first = period_map_with_jacobian(runner, y, v, period, out, J, ws, tw)
    if n != period:
        return math.inf, first if n == 0 else 0
    return max(abs(out[OUT_APEX] - y), abs(out[OUT_SPEED] - v)), 0


@njit(**ALLOCATING)
def newton_gait_tangent(row, aux, y, v, newton, result):
    """Newton's method (settings ``newton``, a :class:`Newton`) for a gait from (y, v)
    with the exact Jacobian of the variational equations (:mod:`leglab.engine.tangent`):
    one period map per evaluation, its Jacobian along.  The acceptance rule is
    :func:`newton_gait`'s; the result into ``result`` (slots ``R_*``).

    Far from the gait (residual above ``COARSE_ABOVE``) the map is integrated at
    ``COARSE_RTOL``: its error there is far below the residual, so the steps are as good,
    and cheaper; near the gait, and for the result, at ``rtol``.
    """
    period, conservative, rtol, atol, max_iterations, tol, noise_tol = newton
    ws = workspace()
    tw = tangent_workspace()
    out = np.empty(OUT_WIDTH)
    J = np.empty((2, 2))
    J_trial = np.empty((2, 2))
    m, g = row[MASS], row[GRAVITY]
    y_td = row[L_TD] * math.sin(row[ANGLE])
    energy = m * (0.5 * v * v + g * y)
    coarse = max(rtol, COARSE_RTOL)
    code, it = NOT_CONVERGED, 0
    norm, first = _residual(Runner(row, aux, coarse, atol), y, v, period, out, J, ws, tw)
    tight = coarse == rtol
    result[R_FIRST] = first
    for it in range(1, max_iterations + 1):
        if not math.isfinite(norm):
            code = FELL
            break
        if norm <= tol and not tight:  # judge the point at the tight tolerance
            norm, _ = _residual(Runner(row, aux, rtol, atol), y, v, period, out, J, ws, tw)
            tight = True
            if not math.isfinite(norm):
                code = FELL
                break
        if norm <= tol:
            break
        r0, r1 = out[OUT_APEX] - y, out[OUT_SPEED] - v
        s0, s1 = newton_direction(J, r0, r1, conservative, g, v)
        trial_rtol = rtol if norm <= COARSE_ABOVE else coarse
        scale, moved = 1.0, False
        for _ in range(30):  # halved until the map is defined there and the residual shrinks
            y_new, v_new = trial_point(y, v, scale * s0, scale * s1, conservative, energy, m, g)
            if math.isfinite(y_new) and math.isfinite(v_new) and y_new > y_td and v_new > 0.0:
                norm_new, _ = _residual(Runner(row, aux, trial_rtol, atol), y_new, v_new, period,
                                        out, J_trial, ws, tw)
                if norm_new < norm:
                    y, v, norm, moved = y_new, v_new, norm_new, True
                    tight = trial_rtol == rtol
                    J[:, :] = J_trial
                    break
            scale *= 0.5
        if not moved and not tight:  # judge the point at the tight tolerance, and go on
            norm, _ = _residual(Runner(row, aux, rtol, atol), y, v, period, out, J, ws, tw)
            tight = True
        elif not moved:  # no smaller residual near: the engine's noise floor, or no gait
            code = CONVERGED if norm <= noise_tol else FELL
            break
    if norm <= tol and tight:
        code = CONVERGED
    error = math.inf
    if math.isfinite(norm):  # the error estimate: J's change when the tolerance is 100× looser
        n, _ = period_map_with_jacobian(Runner(row, aux, LOOSER * rtol, atol), y, v, period, out,
                                        J_trial, ws, tw)
        if n == period:
            error = 0.0
            for a in range(2):
                for b in range(2):
                    error = max(error, abs(J_trial[a, b] - J[a, b]))
    else:
        J[:, :] = math.nan
    result[R_Y], result[R_V], result[R_RESIDUAL] = y, v, norm
    result[R_ITERATIONS], result[R_STATUS] = it, code
    result[R_J], result[R_J + 1], result[R_J + 2], result[R_J + 3] = J[0, 0], J[0, 1], J[1, 0], J[1, 1]
    result[R_ERROR] = error


@njit(**ALLOCATING)
def newton_gait(row, aux, y, v, newton, law, step, result):
    """Newton's method (settings ``newton``, a :class:`Newton`) for a gait from (y, v) on
    the lanes of the leg law ``law``, with Richardson differences of relative step ``step``
    (see the module); the result into ``result`` (slots ``R_*``)."""
    period, conservative, rtol, atol, max_iterations, tol, noise_tol = newton
    width = row.shape[0]
    rows = np.empty((9, width))
    for k in range(9):
        rows[k, :] = row
    ys, vs = np.empty(9), np.empty(9)
    out = np.empty((9, OUT_WIDTH))
    count = np.empty(9, np.int32)
    status = np.empty(9, np.int8)
    J = np.empty((2, 2))
    m, g = row[MASS], row[GRAVITY]
    y_td = row[L_TD] * math.sin(row[ANGLE])
    energy = m * (0.5 * v * v + g * y)
    code, it = NOT_CONVERGED, 0
    for it in range(1, max_iterations + 1):
        hy, hv = _points(row, y, v, step, ys, vs)
        n = 9 if hy > 0.0 else 1
        _LANES(Batch(rows[:n], aux, ys[:n], vs[:n], period, rtol, atol, out[:n], count[:n],
                     status[:n], True), law, 0, 1)
        if count[0] != period:
            code = FELL
            break
        r0, r1 = out[0, OUT_APEX] - y, out[0, OUT_SPEED] - v
        norm = max(abs(r0), abs(r1))
        if norm <= tol:
            code = CONVERGED
            break
        if n == 1:
            code = FELL
            break
        fell = False
        for k in range(1, 9):
            fell = fell or count[k] != period
        if fell:
            code = FELL
            break
        _richardson(out, hy, hv, J)
        s0, s1 = newton_direction(J, r0, r1, conservative, g, v)
        scale, moved = 1.0, False
        for _ in range(30):  # halved until the map is defined there and the residual shrinks
            y_new, v_new = trial_point(y, v, scale * s0, scale * s1, conservative, energy, m, g)
            if math.isfinite(y_new) and math.isfinite(v_new) and y_new >= y_td and v_new > 0.0:
                ys[0], vs[0] = y_new, v_new
                _LANES(Batch(rows[:1], aux, ys[:1], vs[:1], period, rtol, atol, out[:1], count[:1],
                             status[:1], True), law, 0, 1)
                if count[0] == period and max(abs(out[0, OUT_APEX] - y_new),
                                              abs(out[0, OUT_SPEED] - v_new)) < norm:
                    y, v, moved = y_new, v_new, True
                    break
            scale *= 0.5
        if not moved:  # no smaller residual near: the engine's noise floor, or no gait
            code = CONVERGED if norm <= noise_tol else FELL
            break
    # the result: residual and Jacobian at the final state
    hy, hv = _points(row, y, v, step, ys, vs)
    n = 9 if hy > 0.0 else 1
    _LANES(Batch(rows[:n], aux, ys[:n], vs[:n], period, rtol, atol, out[:n], count[:n], status[:n],
                 True), law, 0, 1)
    residual = math.inf
    if count[0] == period:
        residual = max(abs(out[0, OUT_APEX] - y), abs(out[0, OUT_SPEED] - v))
    if code == NOT_CONVERGED and residual <= tol:
        code = CONVERGED
    ok = n == 9 and math.isfinite(residual)
    for k in range(1, n):
        ok = ok and count[k] == period
    if ok:
        result[R_ERROR] = _richardson(out, hy, hv, J)
    else:
        J[:, :] = math.nan
        result[R_ERROR] = math.inf
    result[R_Y], result[R_V], result[R_RESIDUAL] = y, v, residual
    result[R_ITERATIONS], result[R_STATUS] = it, code
    result[R_J], result[R_J + 1], result[R_J + 2], result[R_J + 3] = J[0, 0], J[0, 1], J[1, 0], J[1, 1]
