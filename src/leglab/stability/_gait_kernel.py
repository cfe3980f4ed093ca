"""A compiled Newton iteration for periodic gaits on the SIMD lanes of the batch engine.

:func:`newton_gait` is :func:`leglab.find_gait`'s loop in one kernel: each iteration runs the
period map at the apex state and at the eight points of the Jacobian's Richardson
differences in one pass of the lanes kernel, takes the Newton step (along the energy level for
a conservative runner), and halves it until the residual shrinks.  The arithmetic is that of
``leglab.stability.gaits`` (the same difference points, the same extrapolation, the same
acceptance rule), so both paths give the same gait; the Python one remains for legs without a
lane kernel (two-segment, tabulated).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import ALLOCATING
from ..engine._layout import ANGLE, GRAVITY, L_TD, LEG, MASS, OUT_APEX, OUT_SPEED, OUT_WIDTH
from ..engine.batch import lanes_kernel
from ..legs._laws import REST_LENGTH

_LANES = lanes_kernel.kernel

# result slots
R_Y, R_V, R_RESIDUAL, R_ITERATIONS, R_STATUS = 0, 1, 2, 3, 4
R_J = 5  # J00, J01, J10, J11
R_ERROR = 9
R_WIDTH = 10
# statuses
CONVERGED, NOT_CONVERGED, FELL = 0, 1, 2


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


@njit(**ALLOCATING)
def newton_gait(row, aux, y, v, period, conservative, kind, step, rtol, atol, max_iterations,
                tol, noise_tol, result):
    """Newton's method for a period-``period`` gait from (y, v) (see the module)."""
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
        _LANES(rows[:n], aux, ys[:n], vs[:n], period, rtol, atol, out[:n], count[:n], status[:n],
               True, kind, 0, 1)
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
        if conservative:  # along the energy level: v follows y, dv/dy = -g / v
            dv = -g / v
            dy = -r0 / (J[0, 0] + J[0, 1] * dv - 1.0)
            s0, s1 = dy, dv * dy
        else:
            a, b, c, d = J[0, 0] - 1.0, J[0, 1], J[1, 0], J[1, 1] - 1.0
            det = a * d - b * c
            s0 = (-r0 * d + b * r1) / det
            s1 = (-a * r1 + c * r0) / det
        scale, moved = 1.0, False
        for _ in range(30):  # halved until the map is defined there and the residual shrinks
            y_new = y + scale * s0
            if conservative:
                v2 = 2.0 * (energy / m - g * y_new)
                v_new = math.sqrt(v2) if v2 > 0.0 else math.nan
            else:
                v_new = v + scale * s1
            if math.isfinite(y_new) and math.isfinite(v_new) and y_new >= y_td and v_new > 0.0:
                ys[0], vs[0] = y_new, v_new
                _LANES(rows[:1], aux, ys[:1], vs[:1], period, rtol, atol, out[:1], count[:1],
                       status[:1], True, kind, 0, 1)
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
    _LANES(rows[:n], aux, ys[:n], vs[:n], period, rtol, atol, out[:n], count[:n], status[:n], True,
           kind, 0, 1)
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
