"""The passive stance, as a model of the integrator driver (:mod:`.driver`).

:class:`PassiveStance` ``(row, aux)`` is the stance of a packed model row: the COM
relative to the foot, ``(x, z, vx, vz)``, under the leg force and gravity, with five
events (lift-off length, ground, reversal, leg limit, unloading).  This module gives the
driver its model functions; the loop, the step-size control and the event search are the
driver's.  :func:`integrate_stance` integrates one stance; the batch engine's two-lane path
and the gait analysis's tangent call the driver's ``begin``, ``check`` and ``advance``
themselves.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL
from . import dop853 as rk
from . import driver
from ..legs._laws import leg_force
from . import _layout
from .driver import STEP_FAILED, TIMEOUT, implements
from .dynamics import stance_accel
from ._layout import GRAVITY, L_LO, LEG, MASS, MIN_LENGTH

# stance outcomes: the events' indices, then the driver's
LIFTOFF = 0  # the leg re-extended to its lift-off length
GROUND = 1
REVERSAL = 2
LEG_LIMIT = 3
UNLOADED = 4  # the axial leg force fell to zero: the foot leaves the ground (unilateral contact)
assert TIMEOUT == 5 and STEP_FAILED == 6  # (the outcome codes the step results store)

N_EVENTS = _layout.N_EVENTS
#: the order in which crossed events are located: unloading right after lift-off, since it
#: counts only before the leg reaches its lift-off length (:func:`_locate_event`)
ORDER = (LIFTOFF, UNLOADED, GROUND, REVERSAL, LEG_LIMIT)
#: a leg whose force at its lift-off length is above -TIE times its force at the step's start
#: unloads there to rounding: the stance ends as a lift-off
TIE = 1e-9
STATE_SIZE = rk.STATE_SIZE


class PassiveStance(NamedTuple):
    """The passive stance of the packed model ``row`` (its tables in ``aux``)."""

    row: np.ndarray
    aux: np.ndarray


class Runner(NamedTuple):
    """A passive runner as the scalar kernels take it: its packed model ``row``, the row's
    tables ``aux`` and the integrator's tolerances."""

    row: np.ndarray
    aux: np.ndarray
    rtol: float
    atol: float


@njit(**ALLOCATING)
def workspace():
    """A fresh driver workspace for a passive stance."""
    return driver.workspace(STATE_SIZE, N_EVENTS)


@njit(cache=True, error_model="numpy", inline="always")
def event_values(row, y, ax, az, g):
    """The events' values at the state ``y`` whose acceleration is ``(ax, az)``.

    The unloading event is ``F·L/m = ax·x + (az + g)·z`` (the stance acceleration is
    ``F/(m L)·(x, z) - g ŷ``), positive while the leg pushes: it comes free with the
    acceleration that the Runge–Kutta step computes at its end anyway.
    """
    length = math.sqrt(y[0] * y[0] + y[1] * y[1])
    g[LIFTOFF] = length - row[L_LO]
    g[GROUND] = y[1]
    g[REVERSAL] = y[2]
    g[LEG_LIMIT] = length - row[MIN_LENGTH]
    g[UNLOADED] = ax * y[0] + (az + row[GRAVITY]) * y[1]


@njit(**KERNEL)
def _unloading_at(row, aux, F, y_old, s):
    """The unloading event ``F·L/m`` on the interpolant at ``s``, from the force law
    itself (the interpolant carries no acceleration)."""
    x = rk.dense_component(F, y_old, s, 0)
    z = rk.dense_component(F, y_old, s, 1)
    vx = rk.dense_component(F, y_old, s, 2)
    vz = rk.dense_component(F, y_old, s, 3)
    length = math.sqrt(x * x + z * z)
    rate = (x * vx + z * vz) / length
    return leg_force(row, LEG, aux, length, rate) * length / row[MASS]


@njit(**KERNEL)
def _event_slope_at(row, F, y_old, s, which):
    """Event ``which`` on the interpolant at ``s`` and its derivative in ``s``."""
    if which == LIFTOFF or which == LEG_LIMIT:
        x, dx = rk.dense_component_slope(F, y_old, s, 0)
        z, dz = rk.dense_component_slope(F, y_old, s, 1)
        length = math.sqrt(x * x + z * z)
        return length - row[L_LO if which == LIFTOFF else MIN_LENGTH], (x * dx + z * dz) / length
    return rk.dense_component_slope(F, y_old, s, 1 if which == GROUND else 2)


# ---------------------------------------------------------------------------------------
# The driver's model functions for the passive stance

@implements(driver.derivative, PassiveStance)
def _derivative(model, t, y, K, stage):
    ax, az = stance_accel(model.row, 0, model.aux, y[0], y[1], y[2], y[3])
    K[stage, 0] = y[2]
    K[stage, 1] = y[3]
    K[stage, 2] = ax
    K[stage, 3] = az


@implements(driver.rk_step, PassiveStance, inline="always")
def _rk_step(model, t, y, h, K, y_new):
    rk.rk_step(model.row, model.aux, 0.0, y, h, K, y_new)  # autonomous


@implements(driver.error_norm, PassiveStance, inline="always")
def _error_norm(model, K, h, y, y_new, rtol, atol):
    return rk.error_norm(K, h, y, y_new, rtol, atol)


@implements(driver.dense_coefficients, PassiveStance)
def _dense_coefficients(model, t, h, y, y_new, K, F):
    rk.dense_coefficients(model.row, model.aux, h, y, y_new, K, F)


@implements(driver.n_events, PassiveStance, inline="always")
def _n_events(model):
    return N_EVENTS


@implements(driver.event_order, PassiveStance, inline="always")
def _event_order(model, k):
    return ORDER[k]


@implements(driver.event_values, PassiveStance)
def _event_values(model, t, y, K, stage, g):
    event_values(model.row, y, K[stage, 2], K[stage, 3], g)


@implements(driver.event_at, PassiveStance)
def _event_at(model, step, s, which):
    if which == UNLOADED:
        return _unloading_at(model.row, model.aux, step.F, step.y, s)
    return _event_slope_at(model.row, step.F, step.y, s, which)[0]  # (the slope's arithmetic is dropped)


@implements(driver.event_slope_at, PassiveStance)
def _event_slope(model, step, s, which):
    return _event_slope_at(model.row, step.F, step.y, s, which)


@implements(driver.has_slope, PassiveStance, inline="always")
def _has_slope(model, which):
    return which != UNLOADED  # the force's slope would need the force law's derivative


@implements(driver.zero_is_root, PassiveStance, inline="always")
def _zero_is_root(model, which):
    return which != UNLOADED  # a force may stay zero (a slack table): find where it starts


@implements(driver.rises, PassiveStance, inline="always")
def _rises(model, which):
    return which == LIFTOFF


@implements(driver.arm, PassiveStance, inline="always")
def _arm(model, armed, g0):
    return armed or g0 < 0.0  # lift-off counts once the leg has been shorter than L_lo


@implements(driver.breakpoint_of, PassiveStance, inline="always")
def _breakpoint_of(model):
    return -1.0


@implements(driver.locate_event, PassiveStance)
def _locate_event(model, step, which, g0, g1, first, s_first):
    """Contact is unilateral: the stance also ends where the axial force reaches zero
    first (a damped leg stops pushing while it extends, a table may reach zero force short
    of the rest length).  Where both happen together (an undamped spring unloads at its
    rest length) it is a lift-off."""
    if which != UNLOADED:
        return driver.locate(model, step, which, g0, g1), False
    if first != LIFTOFF:
        return driver.illinois(model, step, UNLOADED, 0.0, 1.0, g0, g1), True
    # does the leg unload before it reaches its lift-off length?  (If its force there is
    # zero to rounding, as for an undamped spring at its rest length, no.)
    g_end = _unloading_at(model.row, model.aux, step.F, step.y, s_first)
    if g_end > -TIE * g0:
        return 2.0, False
    return driver.illinois(model, step, UNLOADED, 0.0, s_first, g0, g_end), True


@njit(inline="always", **KERNEL)
def integrate_stance(runner, y0, t_max, samples, ws):
    """Integrate one stance of ``runner`` (a :class:`Runner`) from touchdown state ``y0``
    (relative to the foot): :func:`leglab.engine.driver.integrate` of the
    :class:`PassiveStance`.

    Returns ``(outcome, t_end, n_samples)``; the state at the end is the
    workspace's ``y_end``.  With ``samples.dt > 0`` the state is also written every
    ``samples.dt`` into ``samples`` (:class:`leglab.engine.driver.Samples`; touchdown and
    the end included), up to their capacity.
    """
    return driver.integrate(PassiveStance(runner.row, runner.aux), y0, t_max, runner.rtol,
                            runner.atol, samples, ws)
