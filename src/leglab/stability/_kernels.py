"""Compiled apex-return-map kernels: P(y) at fixed energy, fixed points, multipliers."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL, batch_kernel
from ..legs._laws import REST_LENGTH
from ..engine import stance as st
from ..engine._layout import ANGLE, GRAVITY, L_TD, LEG, MASS, OUT_APEX, OUT_WIDTH
from ..engine.driver import Samples
from ..engine.status import StepStatus
from ..engine.step import OK, apex_step

MAX_FIXED_POINTS = 8
# fixed-point table columns
FP_APEX = 0
FP_SPEED = 1
FP_MULTIPLIER = 2
FP_MULTIPLIER_ERROR = 3
FP_WIDTH = 4
APEX_BELOW_TOUCHDOWN = int(StepStatus.APEX_BELOW_TOUCHDOWN)


class ReturnMap(NamedTuple):
    """The apex return map P of the packed model ``row`` (its tables in ``aux``) at the
    energy ``energy`` (J), integrated at ``rtol``/``atol``; ``out`` (``OUT_WIDTH``) takes
    each step's result, ``buf_t``/``buf_y`` are the (empty) trajectory buffers."""

    row: np.ndarray
    aux: np.ndarray
    energy: float
    rtol: float
    atol: float
    out: np.ndarray
    buf_t: np.ndarray
    buf_y: np.ndarray


class MapSamples(NamedTuple):
    """P sampled across its domain: the apex heights, P there (NaN where undefined) and
    the step's status."""

    y: np.ndarray
    p: np.ndarray
    status: np.ndarray


@njit(**ALLOCATING)
def return_map(row, aux, energy, rtol, atol):
    """A :class:`ReturnMap` with fresh result and (empty) trajectory arrays."""
    return ReturnMap(row, aux, energy, rtol, atol, np.empty(OUT_WIDTH), np.empty(0),
                     np.empty((0, 4)))


@njit(**KERNEL)
def domain(row, energy):
    """Apex heights where P is defined at most: [L_td sin α0, E / (m g)] (J, m)."""
    return row[L_TD] * math.sin(row[ANGLE]), energy / (row[MASS] * row[GRAVITY])


@njit(**KERNEL)
def apex_return(m, y, ws):
    """P(y) of the :class:`ReturnMap` ``m``; returns (P or NaN, status)."""
    row = m.row
    v2 = 2.0 * (m.energy / row[MASS] - row[GRAVITY] * y)
    if not (v2 > 0.0):
        return math.nan, 1
    status, _ = apex_step(st.Runner(row, m.aux, m.rtol, m.atol), y, math.sqrt(v2), m.out,
                          Samples(0.0, m.buf_t, m.buf_y), ws)
    if status != OK:
        return math.nan, status
    return m.out[OUT_APEX], status


@njit(**KERNEL)
def apex_returns(m, y, p, status, ws):
    """P at each apex height ``y[i]`` into ``p[i]``, the step's status into ``status[i]``
    (outside P's domain: NaN and APEX_BELOW_TOUCHDOWN)."""
    lo, hi = domain(m.row, m.energy)
    for i in range(y.shape[0]):
        if lo <= y[i] <= hi:
            p[i], status[i] = apex_return(m, y[i], ws)
        else:
            p[i], status[i] = math.nan, APEX_BELOW_TOUCHDOWN


@njit(**KERNEL)
def _excess(m, y, ws):
    p, _ = apex_return(m, y, ws)
    return p - y


@njit(**KERNEL)
def _brent(m, a, b, fa, fb, xtol, ws):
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
        mid = 0.5 * (c - b)
        if abs(mid) <= tol or fb == 0.0:
            return b
        if abs(e) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:
                p = 2.0 * mid * s
                q = 1.0 - s
            else:
                q = fa / fc
                r = fb / fc
                p = s * (2.0 * mid * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0.0:
                q = -q
            else:
                p = -p
            if 2.0 * p < min(3.0 * mid * q - abs(tol * q), abs(e * q)):
                e = d
                d = p / q
            else:
                d = mid
                e = mid
        else:
            d = mid
            e = mid
        a = b
        fa = fb
        b += d if abs(d) > tol else (tol if mid > 0 else -tol)
        fb = _excess(m, b, ws)
        if math.isnan(fb):
            return math.nan
    return b


@njit(**KERNEL)
def _central(m, y, h, ws):
    """(P(y + h) - P(y - h)) / 2h."""
    p_plus, _ = apex_return(m, y + h, ws)
    p_minus, _ = apex_return(m, y - h, ws)
    return (p_plus - p_minus) / (2.0 * h)


@njit(**KERNEL)
def _slope(m, y, lo, hi, ws):
    """P'(y) by Richardson-extrapolated central differences; (value, error estimate)."""
    h = 1e-4 * m.row[LEG + REST_LENGTH]
    room = min(y - lo, hi - y) * 0.5
    if room < h:
        h = room
    if h <= 0.0:
        return math.nan, math.inf
    d0 = _central(m, y, h, ws)
    d1 = _central(m, y, 0.5 * h, ws)
    value = (4.0 * d1 - d0) / 3.0
    return value, abs(d1 - d0) / 3.0 + 1e-12 * abs(value)


@njit(**KERNEL)
def fixed_points_kernel(m, xtol, samples, table, ws):
    """All fixed points of the :class:`ReturnMap` ``m`` in its domain.

    Samples P on ``len(samples.y)`` interior points (into ``samples``, a
    :class:`MapSamples`), brackets sign changes of ``P(y) - y`` between neighbouring
    defined samples and refines each by Brent to ``xtol``; fills ``table[:count]``
    (columns ``FP_*``) and returns count.
    """
    row, energy = m.row, m.energy
    samples_y, samples_p, samples_status = samples
    n_samples = samples_y.shape[0]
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
        p, s = apex_return(m, y, ws)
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
        y_star = _brent(m, samples_y[k], samples_y[k + 1], fa, fb, xtol, ws)
        if math.isnan(y_star):
            continue
        slope, err = _slope(m, y_star, lo, hi, ws)
        table[count, FP_APEX] = y_star
        table[count, FP_SPEED] = math.sqrt(max(2.0 * (energy / row[MASS] - row[GRAVITY] * y_star), 0.0))
        table[count, FP_MULTIPLIER] = slope
        table[count, FP_MULTIPLIER_ERROR] = err
        count += 1
    return count


class FixedPointBatch(NamedTuple):
    """A batch of fixed-point searches: the points' packed model rows and their tables,
    each point's energy (J), the search's settings (as :func:`fixed_points_kernel`'s), and
    the results: each point's most stable fixed point (``n × FP_WIDTH``), its number of
    fixed points and of samples where P is defined."""

    rows: np.ndarray
    aux: np.ndarray
    energy: np.ndarray
    n_samples: int
    xtol: float
    rtol: float
    atol: float
    out: np.ndarray
    n_found: np.ndarray
    n_defined: np.ndarray


@batch_kernel("fixed-point maps")
def stable_fixed_point_batch(batch, chunk, n_chunks):
    """For each point of chunk ``chunk`` (every ``n_chunks``-th from it) of the
    :class:`FixedPointBatch` ``batch``: the most stable fixed point (smallest |λ|) into
    ``out[i, FP_*]``, the number of fixed points and the number of samples where P is
    defined (see :class:`leglab._jit.BatchKernel`)."""
    rows, out, n_samples = batch.rows, batch.out, batch.n_samples
    n = rows.shape[0]
    ws = st.workspace()
    samples = MapSamples(np.empty(n_samples), np.empty(n_samples),
                         np.empty(n_samples, dtype=np.int8))
    sp = samples.p
    table = np.empty((MAX_FIXED_POINTS, FP_WIDTH))
    row = np.empty(rows.shape[1])
    chunk_map = return_map(row, batch.aux, 0.0, batch.rtol, batch.atol)  # (its arrays, once)
    for i in range(chunk, n, n_chunks):
        for q in range(rows.shape[1]):  # a copy, not a view: no shared reference counts
            row[q] = rows[i, q]
        m = ReturnMap(row, batch.aux, batch.energy[i], batch.rtol, batch.atol, chunk_map.out,
                      chunk_map.buf_t, chunk_map.buf_y)
        count = fixed_points_kernel(m, batch.xtol, samples, table, ws)
        batch.n_found[i] = count
        defined = 0
        for k in range(n_samples):
            if not math.isnan(sp[k]):
                defined += 1
        batch.n_defined[i] = defined
        best = -1
        for k in range(count):
            if best < 0 or abs(table[k, FP_MULTIPLIER]) < abs(table[best, FP_MULTIPLIER]):
                best = k
        for q in range(FP_WIDTH):
            out[i, q] = table[best, q] if best >= 0 else math.nan
