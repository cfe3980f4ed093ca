"""Compiled force laws: the only place where the engine meets a leg.

A leg is packed once into a row of ``LEG_WIDTH`` floats (``row[0]`` is the law
code, ``row[DAMPING]`` an optional damping coefficient, the rest the law's
parameters) plus, for laws that need more data than fits in a row (measured
force curves), a slice of the shared ``aux`` table.  The engine calls
:func:`leg_force`; adding a leg design means adding a law code and a branch
here, never touching the integrator or the step logic.

Inside the engine the laws are smooth continuations slightly beyond their
valid range (the integrator's trial stages may step a hair past lift-off or a
geometric limit, which the step logic then treats as an event); the public,
NumPy-side methods of the leg classes restrict themselves to the valid range.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import KERNEL

LEG_WIDTH = 10
DAMPING = LEG_WIDTH - 1  # slot of the leg damping coefficient (N·s/m)

TELESCOPIC = 0
PANTOGRAPH = 1
TWO_SEGMENT = 2
POWER_LAW = 3
TABULATED = 4


@njit(cache=True, error_model="numpy", inline="always")
def _tabulated(aux, start, n, length):
    """Piecewise cubic (SciPy PCHIP coefficients) in ``aux[start:]``:
    n knots, then 4 × (n - 1) coefficients, highest power first."""
    lo = 0
    hi = n - 2
    if length <= aux[start]:
        k = 0
    elif length >= aux[start + n - 1]:
        k = n - 2
    else:
        while lo < hi:  # the interval whose left knot is the last one <= length
            mid = (lo + hi + 1) // 2
            if aux[start + mid] <= length:
                lo = mid
            else:
                hi = mid - 1
        k = lo
    d = length - aux[start + k]
    c = start + n + k
    m = n - 1
    return ((aux[c] * d + aux[c + m]) * d + aux[c + 2 * m]) * d + aux[c + 3 * m]


@njit(cache=True, error_model="numpy", inline="always")
def leg_force(p, o, aux, length, length_rate):
    """Axial leg force (N, > 0 pushes the mass away from the foot).

    Parameters
    ----------
    p, o : float64[:], int
        The packed leg is ``p[o:o + LEG_WIDTH]`` (law code first); an offset
        rather than a slice keeps the hot loop free of array views.
    aux : float64[:]
        Shared table for tabulated laws.
    length, length_rate : float
        Leg length (m) and its rate (m/s).

    The telescopic and pantograph laws are written in here, so that they
    inline into every integrator stage; the others sit behind one call to
    :func:`_other_law`, which keeps the inlined stage code (and the compile
    time) small.
    """
    return leg_force_of(p, o, 1, aux, length, length_rate, int(p[o]))


@njit(cache=True, error_model="numpy", inline="always")
def leg_force_of(p, o, s, aux, length, length_rate, kind):
    """:func:`leg_force` for a law code ``kind`` given, with the leg's slot ``q`` at
    ``p[o + q * s]``.

    The batch engine's lane loops hold their lanes' rows interleaved (``s`` the
    number of lanes) and pass ``kind`` as a constant, so the compiler keeps only
    that law's arithmetic, the same operations as in the scalar engine.
    """
    if kind == TELESCOPIC:
        # rest_length, stiffness
        force = p[o + 2 * s] * (p[o + s] - length)
    elif kind == PANTOGRAPH:
        # rest_length, j, h, i, c_spring, d_pre, d0
        j = p[o + 2 * s]
        h = p[o + 3 * s]
        i = p[o + 4 * s]
        ratio = i / j
        d2 = i * i + h * h - ratio * (j * j + h * h - length * length)
        d = math.sqrt(d2)
        force = (length / d) * ratio * p[o + 5 * s] * (p[o + 7 * s] - d + p[o + 6 * s])
    else:
        force = _other_law(p, o, aux, length, kind)  # scalar rows only (s = 1)
    damping = p[o + DAMPING * s]
    if damping != 0.0:  # the rate's arithmetic sinks into this branch: undamped legs skip it
        force -= damping * length_rate
    return force


@njit(**KERNEL)
def _other_law(p, o, aux, length, kind):
    """The force of the laws that do not inline into the stages (N, no damping)."""
    if kind == TWO_SEGMENT:
        # rest_length, thigh, shank, knee stiffness, rest angle
        a = p[o + 2]
        b = p[o + 3]
        cos_phi = (a * a + b * b - length * length) / (2.0 * a * b)
        # past full extension or flexion (trial stages only): stay finite
        cos_phi = min(max(cos_phi, -1.0 + 1e-12), 1.0 - 1e-12)
        moment = p[o + 4] * (p[o + 5] - math.acos(cos_phi))
        sin_phi = math.sqrt(1.0 - cos_phi * cos_phi)  # φ in (0, π)
        return moment * length / (a * b * sin_phi)  # M / (dL/dφ)
    if kind == POWER_LAW:
        # rest_length, stiffness, exponent; odd continuation beyond the rest length
        dl = p[o + 1] - length
        return p[o + 2] * math.copysign(abs(dl) ** p[o + 3], dl)
    if kind == TABULATED:
        # rest_length, aux start, knots
        return _tabulated(aux, int(p[o + 2]), int(p[o + 3]), length)
    return math.nan


@njit(cache=True, error_model="numpy", nogil=True)
def leg_forces(leg_row, aux, length, length_rate, out):
    """:func:`leg_force` of the packed leg ``leg_row`` at many states into ``out``:
    the force the engine integrates, for trajectories, the hopper and plots."""
    for k in range(length.shape[0]):
        out[k] = leg_force(leg_row, 0, aux, length[k], length_rate[k])


def axial_force(leg_row, aux, length, length_rate):
    """NumPy front of :func:`leg_forces` (arrays broadcast, float64)."""
    length, length_rate = np.broadcast_arrays(np.asarray(length, float), np.asarray(length_rate, float))
    out = np.empty(length.size)
    leg_forces(np.ascontiguousarray(leg_row, dtype=float), aux, np.ascontiguousarray(length.ravel()),
               np.ascontiguousarray(length_rate.ravel()), out)
    return out.reshape(length.shape)
