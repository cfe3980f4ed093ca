"""Compiled apex-return-map kernels: P(y) at fixed energy, fixed points, multipliers."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL, batch_kernel
from ..legs._laws import REST_LENGTH
from ..engine import stance as st
from ..engine._layout import ANGLE, GRAVITY, L_TD, LEG, MASS, OUT_APEX, OUT_WIDTH
from ..engine.step import OK, step_kernel

MAX_FIXED_POINTS = 8
# fixed-point table columns
FP_APEX = 0
FP_SPEED = 1
FP_MULTIPLIER = 2
FP_MULTIPLIER_ERROR = 3
FP_WIDTH = 4


@njit(**KERNEL)
def domain(row, energy):
    """Apex heights where P is defined at most: [L_td sin α0, E / (m g)]."""
    return row[L_TD] * math.sin(row[ANGLE]), energy / (row[MASS] * row[GRAVITY])


@njit(**KERNEL)
def apex_return(row, aux, y, energy, rtol, atol, out, buf_t, buf_y, ws):
    """P(y) at fixed energy; returns (P or NaN, status)."""
    v2 = 2.0 * (energy / row[MASS] - row[GRAVITY] * y)
    if not (v2 > 0.0):
        return math.nan, 1
    status, _ = step_kernel(row, aux, y, math.sqrt(v2), rtol, atol, out, 0.0, buf_t, buf_y, ws)
    if status != OK:
        return math.nan, status
    return out[OUT_APEX], status


@njit(**KERNEL)
def _excess(row, aux, y, energy, rtol, atol, out, buf_t, buf_y, ws):
    p, _ = apex_return(row, aux, y, energy, rtol, atol, out, buf_t, buf_y, ws)
    return p - y


@njit(**KERNEL)
def _brent(row, aux, energy, a, b, fa, fb, xtol, rtol, atol, out, buf_t, buf_y, ws):
    """Brent–Dekker root of P(y) - y in [a, b] (fa, fb of opposite sign)."""
    if fa == 0.0:
        return a
    c = a
    fc = fa
    d = b - a
    e = d
    for _ in range(200):
        if (fb > 0.0) == (fc > 0.0):
            c = a
            fc = fa
            d = b - a
            e = d
        if abs(fc) < abs(fb):
            a, b, c = b, c, b
            fa, fb, fc = fb, fc, fb
        tol = 2.0 * 2.2e-16 * abs(b) + 0.5 * xtol
        m = 0.5 * (c - b)
        if abs(m) <= tol or fb == 0.0:
            return b
        if abs(e) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:
                p = 2.0 * m * s
                q = 1.0 - s
            else:
                q = fa / fc
                r = fb / fc
                p = s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0.0:
                q = -q
            else:
                p = -p
            if 2.0 * p < min(3.0 * m * q - abs(tol * q), abs(e * q)):
                e = d
                d = p / q
            else:
                d = m
                e = m
        else:
            d = m
            e = m
        a = b
        fa = fb
        b += d if abs(d) > tol else (tol if m > 0 else -tol)
        fb = _excess(row, aux, b, energy, rtol, atol, out, buf_t, buf_y, ws)
        if math.isnan(fb):
            return math.nan
    return b


@njit(**KERNEL)
def _central(row, aux, y, h, energy, rtol, atol, out, buf_t, buf_y, ws):
    """(P(y + h) - P(y - h)) / 2h."""
    p_plus, _ = apex_return(row, aux, y + h, energy, rtol, atol, out, buf_t, buf_y, ws)
    p_minus, _ = apex_return(row, aux, y - h, energy, rtol, atol, out, buf_t, buf_y, ws)
    return (p_plus - p_minus) / (2.0 * h)


@njit(**KERNEL)
def _slope(row, aux, y, energy, lo, hi, rtol, atol, out, buf_t, buf_y, ws):
    """P'(y) by Richardson-extrapolated central differences; (value, error estimate)."""
    h = 1e-4 * row[LEG + REST_LENGTH]
    room = min(y - lo, hi - y) * 0.5
    if room < h:
        h = room
    if h <= 0.0:
        return math.nan, math.inf
    d0 = _central(row, aux, y, h, energy, rtol, atol, out, buf_t, buf_y, ws)
    d1 = _central(row, aux, y, 0.5 * h, energy, rtol, atol, out, buf_t, buf_y, ws)
    value = (4.0 * d1 - d0) / 3.0
    return value, abs(d1 - d0) / 3.0 + 1e-12 * abs(value)


@njit(**ALLOCATING)
def fixed_points_kernel(row, aux, energy, n_samples, xtol, rtol, atol, samples_y, samples_p,
                        samples_status, table, ws):
    """All fixed points of P in its domain.

    Samples P on ``n_samples`` interior points, brackets sign changes of
    ``P(y) - y`` between neighbouring defined samples and refines each by Brent
    to ``xtol``; fills ``table[:count]`` (columns ``FP_*``) and returns count.
    """
    return _fixed_points(row, aux, energy, n_samples, xtol, rtol, atol, samples_y, samples_p,
                         samples_status, table, ws, np.empty(OUT_WIDTH), np.empty(0),
                         np.empty((0, 4)))


@njit(**KERNEL)
def _fixed_points(row, aux, energy, n_samples, xtol, rtol, atol, samples_y, samples_p,
                  samples_status, table, ws, out, buf_t, buf_y):
    lo, hi = domain(row, energy)
    count = 0
    if not (hi > lo):
        for k in range(n_samples):
            samples_y[k] = math.nan
            samples_p[k] = math.nan
            samples_status[k] = 1
        return 0
    for k in range(n_samples):
        y = lo + (hi - lo) * (k + 0.5) / n_samples
        p, s = apex_return(row, aux, y, energy, rtol, atol, out, buf_t, buf_y, ws)
        samples_y[k] = y
        samples_p[k] = p
        samples_status[k] = s
    for k in range(n_samples - 1):
        fa = samples_p[k] - samples_y[k]
        fb = samples_p[k + 1] - samples_y[k + 1]
        if math.isnan(fa) or math.isnan(fb) or (fa > 0.0) == (fb > 0.0) and fb != 0.0:
            continue
        if count >= table.shape[0]:
            break
        y_star = _brent(row, aux, energy, samples_y[k], samples_y[k + 1], fa, fb, xtol,
                        rtol, atol, out, buf_t, buf_y, ws)
        if math.isnan(y_star):
            continue
        slope, err = _slope(row, aux, y_star, energy, lo, hi, rtol, atol, out, buf_t, buf_y, ws)
        table[count, FP_APEX] = y_star
        table[count, FP_SPEED] = math.sqrt(max(2.0 * (energy / row[MASS] - row[GRAVITY] * y_star), 0.0))
        table[count, FP_MULTIPLIER] = slope
        table[count, FP_MULTIPLIER_ERROR] = err
        count += 1
    return count


@batch_kernel("fixed-point maps")
def stable_fixed_point_batch(rows, aux, energy, n_samples, xtol, rtol, atol, out, n_found,
                             n_defined, chunk, n_chunks):
    """For each point of chunk ``chunk`` (every ``n_chunks``-th from it): the most stable
    fixed point (smallest |λ|) into ``out[i, FP_*]``, the number of fixed points and the
    number of samples where P is defined (see :class:`leglab._jit.BatchKernel`)."""
    n = rows.shape[0]
    ws = st.workspace()
    sy = np.empty(n_samples)
    sp = np.empty(n_samples)
    ss = np.empty(n_samples, dtype=np.int8)
    table = np.empty((MAX_FIXED_POINTS, FP_WIDTH))
    row = np.empty(rows.shape[1])
    for i in range(chunk, n, n_chunks):
        for q in range(rows.shape[1]):  # a copy, not a view: no shared reference counts
            row[q] = rows[i, q]
        count = fixed_points_kernel(row, aux, energy[i], n_samples, xtol, rtol, atol,
                                    sy, sp, ss, table, ws)
        n_found[i] = count
        defined = 0
        for k in range(n_samples):
            if not math.isnan(sp[k]):
                defined += 1
        n_defined[i] = defined
        best = -1
        for k in range(count):
            if best < 0 or abs(table[k, FP_MULTIPLIER]) < abs(table[best, FP_MULTIPLIER]):
                best = k
        for q in range(FP_WIDTH):
            out[i, q] = table[best, q] if best >= 0 else math.nan
