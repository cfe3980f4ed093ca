"""Dormand–Prince 8(5,3) Runge–Kutta with 7th-order dense output, compiled.

The Butcher tableau, error estimators and interpolation coefficients are
SciPy's (``scipy.integrate._ivp.dop853_coefficients``); the step-size control
and error norm follow Hairer, Nørsett & Wanner, *Solving Ordinary Differential
Equations I*, §II.10, as SciPy's ``DOP853`` does, so the two agree step for
step at equal tolerances.  The step, its error norm and the interpolant are
written out straight in :mod:`._dop853_unrolled` (generated from the same
tableau by ``tools/generate_dop853.py``), the step-size factors in
:mod:`._stepsize`; this module holds the rest.
"""

from __future__ import annotations

import math

from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _coef

from .._jit import KERNEL
from ._dop853_unrolled import dense_coefficients as dense_coefficients
from ._dop853_unrolled import error_norm as error_norm
from ._dop853_unrolled import rk_step as rk_step
from ._dop853_unrolled import rk_step2 as rk_step2
from ._stepsize import growth, shrink

N_STAGES = 12
N_EXT = 16
N_DENSE = _coef.INTERPOLATOR_POWER  # 7
STATE_SIZE = 4



@njit(cache=True, error_model="numpy", inline="always")
def initial_trial(y0, f0, rtol, atol):
    """First half of Hairer's starting step size (SciPy's ``select_initial_step``):
    the trial step ``h0`` and the scaled slope norm ``d1``, for a state of any size
    (the driver's ``begin`` takes both halves, with the model's derivative between)."""
    n = len(y0)
    d0 = 0.0
    d1 = 0.0
    for k in range(n):
        sc = atol + abs(y0[k]) * rtol
        d0 += (y0[k] / sc) ** 2
        d1 += (f0[k] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    return (1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1), d1


@njit(cache=True, error_model="numpy", inline="always")
def initial_final(y0, f0, f1, h0, d1, rtol, atol):
    """Second half: the starting step from the slope ``f1`` at ``y0 + h0 f0`` (order 7)."""
    n = len(y0)
    d2 = 0.0
    for k in range(n):
        sc = atol + abs(y0[k]) * rtol
        d2 += ((f1[k] - f0[k]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = math.sqrt(math.sqrt(math.sqrt(0.01 / max(d1, d2))))  # (0.01 / max) ** (1 / 8)
    return min(100 * h0, h1)


@njit(**KERNEL)
def dense_component(F, y_old, s, k):
    """One component of the interpolant at ``s``."""
    acc = 0.0
    for r in range(N_DENSE):
        acc += F[N_DENSE - 1 - r, k]
        if r % 2 == 0:
            acc *= s
        else:
            acc *= 1.0 - s
    return acc + y_old[k]


assert N_DENSE == 7, "dense_samples below is written out for SciPy's 7 interpolant coefficients"


@njit(**KERNEL)
def dense_samples(F, y_old, t, h, dt, first, end, buf_t, buf_y, width):
    """The interpolant's first ``width`` components at the times ``j·dt`` for ``first <= j <
    end`` (all in the step from ``t`` of size ``h``), into ``buf_y[j]``, the times into
    ``buf_t[j]``: the arithmetic of :func:`dense_component`, operation for operation.

    One component at a time over the samples, its coefficients read once: that loop has no
    loads that the stores might alias, so LLVM makes it a vector loop without run-time overlap
    checks (a loop over the four components of each sample, :func:`dense_component` called in
    it, checks its overlaps at every sample, and takes about twice as long).
    """
    for k in range(width):
        f0, f1, f2, f3, f4, f5, f6 = F[0, k], F[1, k], F[2, k], F[3, k], F[4, k], F[5, k], F[6, k]
        y_k = y_old[k]
        for j in range(first, end):
            s = (j * dt - t) / h
            u = 1.0 - s
            acc = (0.0 + f6) * s  # (the 0.0 as in dense_component: a -0.0 coefficient adds to +0.0)
            acc = (acc + f5) * u
            acc = (acc + f4) * s
            acc = (acc + f3) * u
            acc = (acc + f2) * s
            acc = (acc + f1) * u
            acc = (acc + f0) * s
            buf_y[j, k] = acc + y_k
    for j in range(first, end):
        buf_t[j] = j * dt


@njit(**KERNEL)
def dense_component_slope(F, y_old, s, k):
    """One component of the interpolant at ``s`` and its derivative in ``s``
    (:func:`dense_component` differentiated along its product chain)."""
    acc = 0.0
    slope = 0.0
    for r in range(N_DENSE):
        acc += F[N_DENSE - 1 - r, k]
        if r % 2 == 0:
            slope = slope * s + acc
            acc *= s
        else:
            slope = slope * (1.0 - s) - acc
            acc *= 1.0 - s
    return acc + y_old[k], slope


@njit(**KERNEL)
def step_factor(err):
    """Growth of the step size after a step accepted with error norm ``err``."""
    return growth(err)


@njit(**KERNEL)
def reject_factor(err):
    """Shrinking of the step size after a step rejected with error norm ``err``."""
    return shrink(err)
