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
LAW = 0  # slot of the law code
DAMPING = LEG_WIDTH - 1  # slot of the leg damping coefficient (N·s/m)

TELESCOPIC = 0
PANTOGRAPH = 1
TWO_SEGMENT = 2
POWER_LAW = 3
TABULATED = 4

#: The packed leg's layout, declared once: each law's parameters by name, in the slots after
#: the law code.  The leg classes pack by these names (:func:`pack_law`) and the force laws
#: read the slot constants below, derived from this table.
LAW_PARAMETERS = {
    TELESCOPIC: ("rest_length", "stiffness"),
    PANTOGRAPH: ("rest_length", "j", "h", "i", "spring_stiffness", "d_pre", "d0"),
    TWO_SEGMENT: ("rest_length", "thigh", "shank", "knee_stiffness", "rest_angle"),
    POWER_LAW: ("rest_length", "stiffness", "exponent"),
    TABULATED: ("rest_length", "aux_start", "knots"),
}


def slot(law: int, name: str) -> int:
    """The packed leg's slot of parameter ``name`` of ``law``."""
    return LAW + 1 + LAW_PARAMETERS[law].index(name)


def pack_law(law: int, **params: float) -> np.ndarray:
    """A packed leg row of ``law`` from its parameters by name (all of them, no others)."""
    names = LAW_PARAMETERS[law]
    if set(params) != set(names):
        raise TypeError(f"law {law} takes the parameters {names}; got {tuple(params)}")
    row = np.zeros(LEG_WIDTH)
    row[LAW] = law
    for name, value in params.items():
        row[slot(law, name)] = value
    return row


#: The laws that run in the batch engine's SIMD lanes, by name: each has its force in
#: :func:`law_force_of` (a closed form in elementary operations), and the generator
#: (``tools/generate_dop853.py``) writes a lane kernel ``rk_lanes_<name>`` for each, which
#: :mod:`leglab.engine.batch` takes by this name.  A name's upper case is its code's constant.
LANE_LAWS = {"telescopic": TELESCOPIC, "pantograph": PANTOGRAPH, "power_law": POWER_LAW}

REST_LENGTH = 1  # every law's first parameter
assert all(slot(law, "rest_length") == REST_LENGTH for law in LAW_PARAMETERS)
assert max(len(p) for p in LAW_PARAMETERS.values()) < DAMPING
TEL_STIFFNESS = slot(TELESCOPIC, "stiffness")
PAN_J, PAN_H, PAN_I = slot(PANTOGRAPH, "j"), slot(PANTOGRAPH, "h"), slot(PANTOGRAPH, "i")
PAN_SPRING, PAN_PRELOAD, PAN_D0 = (slot(PANTOGRAPH, "spring_stiffness"), slot(PANTOGRAPH, "d_pre"),
                                   slot(PANTOGRAPH, "d0"))
TWO_THIGH, TWO_SHANK = slot(TWO_SEGMENT, "thigh"), slot(TWO_SEGMENT, "shank")
TWO_KNEE, TWO_REST_ANGLE = slot(TWO_SEGMENT, "knee_stiffness"), slot(TWO_SEGMENT, "rest_angle")
POW_STIFFNESS, POW_EXPONENT = slot(POWER_LAW, "stiffness"), slot(POWER_LAW, "exponent")
TAB_AUX_START, TAB_KNOTS = slot(TABULATED, "aux_start"), slot(TABULATED, "knots")


@njit(cache=True, error_model="numpy", inline="always")
def _knot_interval(aux, start, n, length):
    """The table's piece at ``length``: the last knot <= length (the end pieces beyond)."""
    if length <= aux[start]:
        return 0
    if length >= aux[start + n - 1]:
        return n - 2
    lo = 0
    hi = n - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if aux[start + mid] <= length:
            lo = mid
        else:
            hi = mid - 1
    return lo


@njit(cache=True, error_model="numpy", inline="always")
def _tabulated(aux, start, n, length):
    """Piecewise cubic (SciPy PCHIP coefficients) in ``aux[start:]``:
    n knots, then 4 × (n - 1) coefficients, highest power first."""
    k = _knot_interval(aux, start, n, length)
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

    The laws that the batch engine runs in SIMD lanes (telescopic, pantograph,
    power law) are written in :func:`leg_force_of`, so that they inline into every
    integrator stage; the others sit behind one call to :func:`_other_law`, which
    keeps the inlined stage code (and the compile time) small.
    """
    return leg_force_of(p, o, 1, aux, length, length_rate, int(p[o + LAW]))


@njit(cache=True, error_model="numpy", inline="always")
def leg_force_of(p, o, s, aux, length, length_rate, kind):
    """:func:`leg_force` for a law code ``kind`` given, with the leg's slot ``q`` at
    ``p[o + q * s]``.

    The batch engine's lane loops hold their lanes' rows interleaved (``s`` the
    number of lanes) and pass ``kind`` as a constant, so the compiler keeps only
    that law's arithmetic, the same operations as in the scalar engine.
    """
    return with_damping(p, o, s, law_force_of(p, o, s, aux, length, kind), length_rate)


@njit(cache=True, error_model="numpy", inline="always")
def with_damping(p, o, s, force, length_rate):
    """The law's ``force`` with the leg's damping, ``F - d·dL/dt``."""
    damping = p[o + DAMPING * s]
    if damping != 0.0:  # the rate's arithmetic sinks into this branch: undamped legs skip it
        force -= damping * length_rate
    return force


@njit(cache=True, error_model="numpy", inline="always")
def _telescopic(p, o, s, length):
    """The telescopic law, ``k (L0 - L)`` (inlined wherever it is written out)."""
    return p[o + TEL_STIFFNESS * s] * (p[o + REST_LENGTH * s] - length)


@njit(cache=True, error_model="numpy", inline="always")
def law_force_of(p, o, s, aux, length, kind):
    """:func:`leg_force_of` without its damping: the law's own force at ``length``."""
    if kind == TELESCOPIC:
        force = _telescopic(p, o, s, length)
    elif kind == PANTOGRAPH:
        j = p[o + PAN_J * s]
        h = p[o + PAN_H * s]
        i = p[o + PAN_I * s]
        ratio = i / j
        d2 = i * i + h * h - ratio * (j * j + h * h - length * length)
        d = math.sqrt(d2)
        force = (length / d) * ratio * p[o + PAN_SPRING * s] * (p[o + PAN_D0 * s] - d
                                                                + p[o + PAN_PRELOAD * s])
    elif kind == POWER_LAW:  # odd continuation beyond the rest length
        dl = p[o + REST_LENGTH * s] - length
        force = p[o + POW_STIFFNESS * s] * math.copysign(abs(dl) ** p[o + POW_EXPONENT * s], dl)
    else:
        force = _other_law(p, o, aux, length, kind)  # scalar rows only (s = 1)
    return force


@njit(**KERNEL)
def _elastic_call(p, o, aux, length, kind):
    """:func:`leg_force_of`'s law (its force without damping) as a function of its own."""
    return law_force_of(p, o, 1, aux, length, kind)


@njit(cache=True, error_model="numpy", inline="always")
def leg_force_pair(p, o, aux, length, length_rate):
    """:func:`leg_force` for the two-lane step (:func:`~leglab.engine.dop853.rk_step2`),
    whose 24 stages would each inline every law: the telescopic law inlined, the others
    one call each (the pairs run mostly legs without a lane kernel, whose law is a call in
    :func:`leg_force_of` too).  The same operations, so the same numbers, bit for bit."""
    kind = int(p[o + LAW])
    if kind == TELESCOPIC:
        force = _telescopic(p, o, 1, length)
    elif kind == TWO_SEGMENT or kind == TABULATED:
        force = _other_law(p, o, aux, length, kind)
    else:  # every law written in law_force_of (and any other: _other_law's, through it)
        force = _elastic_call(p, o, aux, length, kind)
    return with_damping(p, o, 1, force, length_rate)


@njit(**KERNEL)
def _other_law(p, o, aux, length, kind):
    """The force of the laws that do not inline into the stages (N, no damping)."""
    if kind == TWO_SEGMENT:
        a = p[o + TWO_THIGH]
        b = p[o + TWO_SHANK]
        cos_phi = (a * a + b * b - length * length) / (2.0 * a * b)
        # past full extension or flexion (trial stages only): stay finite
        cos_phi = min(max(cos_phi, -1.0 + 1e-12), 1.0 - 1e-12)
        moment = p[o + TWO_KNEE] * (p[o + TWO_REST_ANGLE] - math.acos(cos_phi))
        sin_phi = math.sqrt(1.0 - cos_phi * cos_phi)  # φ in (0, π)
        return moment * length / (a * b * sin_phi)  # M / (dL/dφ)
    if kind == TABULATED:
        return _tabulated(aux, int(p[o + TAB_AUX_START]), int(p[o + TAB_KNOTS]), length)
    return math.nan


@njit(**KERNEL)
def leg_force_slopes(p, o, aux, length, length_rate):
    """:func:`leg_force` and its partial derivatives in the length and in the length's
    rate, ``(F, ∂F/∂L, ∂F/∂L')``, in closed form for every law (scalar rows).

    The variational equations of the stance (:mod:`leglab.engine.tangent`) need the
    force's slopes; a test checks them against differences of :func:`leg_force`.
    """
    kind = int(p[o + LAW])
    force = leg_force(p, o, aux, length, length_rate)
    if kind == TELESCOPIC:
        slope = -p[o + TEL_STIFFNESS]
    elif kind == PANTOGRAPH:
        ratio = p[o + PAN_I] / p[o + PAN_J]
        j, h, i = p[o + PAN_J], p[o + PAN_H], p[o + PAN_I]
        d = math.sqrt(i * i + h * h - ratio * (j * j + h * h - length * length))
        spring = p[o + PAN_SPRING] * (p[o + PAN_D0] - d + p[o + PAN_PRELOAD])  # spring force
        # F = ratio·L·spring/d with dd/dL = ratio·L/d and d(spring)/dL = -k·dd/dL
        dd = ratio * length / d
        slope = ratio * (spring / d - length * p[o + PAN_SPRING] * dd / d - length * spring * dd / (d * d))
    elif kind == POWER_LAW:
        dl = p[o + REST_LENGTH] - length
        n = p[o + POW_EXPONENT]
        slope = -p[o + POW_STIFFNESS] * n * abs(dl) ** (n - 1.0)
    elif kind == TWO_SEGMENT:
        a = p[o + TWO_THIGH]
        b = p[o + TWO_SHANK]
        cos_phi = (a * a + b * b - length * length) / (2.0 * a * b)
        cos_phi = min(max(cos_phi, -1.0 + 1e-12), 1.0 - 1e-12)
        sin_phi = math.sqrt(1.0 - cos_phi * cos_phi)
        moment = p[o + TWO_KNEE] * (p[o + TWO_REST_ANGLE] - math.acos(cos_phi))
        dphi = length / (a * b * sin_phi)  # F = M(φ)·dφ/dL
        d2phi = (1.0 - length * cos_phi * dphi / sin_phi) / (a * b * sin_phi)
        slope = -p[o + TWO_KNEE] * dphi * dphi + moment * d2phi
    elif kind == TABULATED:
        slope = _tabulated_slope(aux, int(p[o + TAB_AUX_START]), int(p[o + TAB_KNOTS]), length)
    else:
        slope = math.nan
    return force, slope, -p[o + DAMPING]


@njit(**KERNEL)
def _tabulated_slope(aux, start, n, length):
    """The derivative of :func:`_tabulated`'s piece at ``length``."""
    k = _knot_interval(aux, start, n, length)
    d = length - aux[start + k]
    c = start + n + k
    m = n - 1
    return (3.0 * aux[c] * d + 2.0 * aux[c + m]) * d + aux[c + 2 * m]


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
