"""The apex map's Jacobian from the stance's variational equations, with saltation (compiled).

One step maps the apex state z = (apex height, speed) to the next one.  Its Jacobian is
the chain of four pieces, each exact:

1. **Touchdown** (closed form).  The stance starts from
   ``u0 = (-L cos α, L sin α, v, -g t)`` relative to the foot, ``t`` the fall time from
   apex; ``∂u0/∂z`` follows by differentiating the fall (with a retracting leg,
   ``α = α0 + ω t`` and ``∂t/∂y`` comes from the implicit function theorem on the foot's
   clearance).
2. **Stance.**  The tangent ``Ψ = ∂u/∂z`` (4 × 2) obeys ``Ψ' = Df(u) Ψ``.  It is advanced
   with the same DOP853 steps as the state, on the same mesh (the state's steps, step sizes
   and events are those of :func:`leglab.engine.stance.integrate_stance`, call for call):
   the stages of Ψ are the derivatives of the state's stages, so Ψ is the exact
   derivative of the integrator's own map for its mesh ("internal numerical
   differentiation", Bock 1981).  ``Df`` needs the force's slopes in the length and its
   rate (:func:`leglab.legs._laws.leg_force_slopes`).
3. **Lift-off** (saltation).  The stance ends where an event ``g(u) = 0`` is met (the leg
   back at its lift-off length, or the axial force down to zero); the event time moves
   with z, so ``∂u_lo/∂z = (I - f ∇g / (∇g·f)) Ψ`` at the event.
4. **Flight to apex** (closed form): ``y' = z_lo + vz²/(2g)``, ``v' = vx``.

See docs/model.md §3.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import ALLOCATING, KERNEL
from ..legs._laws import leg_force_slopes
from . import dop853 as rk
from ._dop853_unrolled import tangent_step
from .dynamics import stance_accel
from . import driver
from . import stance as st
from ._layout import GRAVITY, L_TD, LEG, MASS, OUT_APEX, OUT_SPEED, OUT_TD_ANGLE, RETRACTION_SPEED
from .step import (APEX_BELOW_TOUCHDOWN, LEG_PAST_VERTICAL, OK, after_stance, clear,
                   stance_time_limit, touchdown)

N = rk.STATE_SIZE
N_DIR = 2  # the tangent's directions: apex height and speed


class TangentWorkspace(NamedTuple):
    """The tangent's arrays (per call; numba passes it as a struct)."""

    P: np.ndarray  # Ψ at the start of the current step: P[c, k] = ∂u_k / ∂z_c
    P_new: np.ndarray  # and at its end
    K_event: np.ndarray  # stages of the step to the event
    y_event: np.ndarray  # the state that step ends at (unused: the interpolant's is kept)
    J_step: np.ndarray  # one step's Jacobian (2 × 2), in a period map


@njit(**ALLOCATING)
def tangent_workspace():
    """A fresh :class:`TangentWorkspace`."""
    return TangentWorkspace(np.empty((N_DIR, N)), np.empty((N_DIR, N)), np.empty((rk.N_EXT, N)),
                            np.empty(N), np.empty((N_DIR, N_DIR)))


@njit(**KERNEL)
def touchdown_tangent(row, apex_height, t_down, alpha, P):
    """``∂u0/∂z`` of the touchdown state (see the module) into ``P``."""
    g = row[GRAVITY]
    w = row[RETRACTION_SPEED]
    l_td = row[L_TD]
    # the fall time's slope in the apex height: the clearance y - g t²/2 - L sin(α0 + ω t)
    # stays zero, so dt/dy = 1 / (g t + L ω cos α)
    dt = 1.0 / (g * t_down + l_td * w * math.cos(alpha))
    P[0, 0] = l_td * math.sin(alpha) * w * dt
    P[0, 1] = l_td * math.cos(alpha) * w * dt
    P[0, 2] = 0.0
    P[0, 3] = -g * dt
    P[1, 0] = 0.0
    P[1, 1] = 0.0
    P[1, 2] = 1.0
    P[1, 3] = 0.0


@njit(**KERNEL)
def _event_gradient(row, aux, outcome, u):
    """The gradient of the event that ended the stance, at ``u`` (a 4-tuple)."""
    x, z, vx, vz = u
    length = math.sqrt(x * x + z * z)
    lx = x / length
    lz = z / length
    if outcome == st.LIFTOFF:
        return lx, lz, 0.0, 0.0
    # unloading: F·L/m, with F(L, L')
    rate = (x * vx + z * vz) / length
    force, f_length, f_rate = leg_force_slopes(row, LEG, aux, length, rate)
    rx = vx / length - rate * lx / length
    rz = vz / length - rate * lz / length
    m = row[MASS]
    return ((f_length * lx * length + f_rate * rx * length + force * lx) / m,
            (f_length * lz * length + f_rate * rz * length + force * lz) / m,
            f_rate * lx * length / m, f_rate * lz * length / m)


@njit(**KERNEL)
def saltation(row, aux, outcome, u, P):
    """Ψ at the event: ``P - f (∇g·P) / (∇g·f)``, in place (``u`` the event state)."""
    ax, az = stance_accel(row, 0, aux, u[0], u[1], u[2], u[3])
    f0, f1, f2, f3 = u[2], u[3], ax, az
    g0, g1, g2, g3 = _event_gradient(row, aux, outcome, (u[0], u[1], u[2], u[3]))
    rate = g0 * f0 + g1 * f1 + g2 * f2 + g3 * f3
    for c in range(N_DIR):
        shift = (g0 * P[c, 0] + g1 * P[c, 1] + g2 * P[c, 2] + g3 * P[c, 3]) / rate
        P[c, 0] -= f0 * shift
        P[c, 1] -= f1 * shift
        P[c, 2] -= f2 * shift
        P[c, 3] -= f3 * shift


@njit(**KERNEL)
def _copy_tangent(src, dst):
    for c in range(N_DIR):
        for k in range(N):
            dst[c, k] = src[c, k]


@njit(**KERNEL)
def stance_with_tangent(runner, y0, t_max, ws, tw):
    """:func:`leglab.engine.stance.integrate_stance` (the same calls, so the same steps,
    events and end state) with the tangent ``tw.P`` (set to ∂u0/∂z before the call)
    advanced along; at a lift-off or unloading, ``tw.P`` is ∂u_lo/∂z, saltation included.

    Returns ``(outcome, t_end)``; the end state is ``ws.y_end``.
    """
    K, y, y_new, sc = ws.K, ws.y, ws.y_new, ws.scalars
    row, aux, rtol, atol = runner
    model = st.PassiveStance(row, aux)
    driver.begin(model, y0, t_max, rtol, atol, ws)
    while True:
        driver.rk_step(model, sc[driver.S_T], y, sc[driver.S_H], K, y_new)
        code = driver.check(model, rtol, atol, ws)
        if code == driver.REJECTED:
            continue
        if code == st.STEP_FAILED:
            return st.STEP_FAILED, sc[driver.S_T]
        if code >= 0:  # the event's part of the step, taken as a step of its own
            h = sc[driver.S_EVENT] * sc[driver.S_H]
            Ke = tw.K_event
            for k in range(N):
                Ke[0, k] = K[0, k]
            rk.rk_step(row, aux, 0.0, y, h, Ke, tw.y_event)
            tangent_step(row, aux, h, y, Ke, tw.P, tw.P_new)
            _copy_tangent(tw.P_new, tw.P)
            if code == st.LIFTOFF or code == st.UNLOADED:
                saltation(row, aux, code, ws.y_end, tw.P)
            return code, driver.end_time(ws, code)
        tangent_step(row, aux, sc[driver.S_H], y, K, tw.P, tw.P_new)
        _copy_tangent(tw.P_new, tw.P)
        if not driver.advance(model, ws):
            return st.TIMEOUT, sc[driver.S_T]


@njit(**KERNEL)
def step_with_jacobian(runner, apex_height, speed, out, J, ws, tw):
    """One step of ``runner`` (a :class:`~leglab.engine.stance.Runner`) from apex
    (:func:`leglab.engine.step.apex_step`'s result in ``out``) and its 2 × 2 Jacobian
    ``J = ∂(apex height, speed)' / ∂(apex height, speed)``; returns the step's status."""
    row = runner.row
    clear(out)
    y0 = ws.y0
    t_down, alpha = touchdown(row, apex_height, speed, y0)
    out[OUT_TD_ANGLE] = alpha
    if t_down < 0.0:
        return APEX_BELOW_TOUCHDOWN if t_down == -1.0 else LEG_PAST_VERTICAL
    x_td = y0[0]
    touchdown_tangent(row, apex_height, t_down, alpha, tw.P)
    outcome, t_end = stance_with_tangent(runner, y0, stance_time_limit(row), ws, tw)
    status = after_stance(row, outcome, t_end, ws.y_end, t_down, speed, x_td, out)
    if status != OK:
        return status
    vz_over_g = ws.y_end[3] / row[GRAVITY]
    P = tw.P
    for c in range(N_DIR):
        J[0, c] = P[c, 1] + vz_over_g * P[c, 3]
        J[1, c] = P[c, 2]
    return status


@njit(**KERNEL)
def period_map_with_jacobian(runner, apex_height, speed, period, out, J, ws, tw):
    """``period`` steps of ``runner`` from apex and the Jacobian of the period map (the
    product of the steps' Jacobians) into ``J``; returns ``(steps taken, last status)``, the
    last apex in ``out[OUT_APEX]``, ``out[OUT_SPEED]``."""
    J_step = tw.J_step
    J[0, 0], J[0, 1], J[1, 0], J[1, 1] = 1.0, 0.0, 0.0, 1.0
    y, v = apex_height, speed
    for n in range(period):
        status = step_with_jacobian(runner, y, v, out, J_step, ws, tw)
        if status != OK:
            return n, status
        a = J_step[0, 0] * J[0, 0] + J_step[0, 1] * J[1, 0]
        b = J_step[0, 0] * J[0, 1] + J_step[0, 1] * J[1, 1]
        c = J_step[1, 0] * J[0, 0] + J_step[1, 1] * J[1, 0]
        d = J_step[1, 0] * J[0, 1] + J_step[1, 1] * J[1, 1]
        J[0, 0], J[0, 1], J[1, 0], J[1, 1] = a, b, c, d
        y, v = out[OUT_APEX], out[OUT_SPEED]
    return period, OK


class JacobianBatch(NamedTuple):
    """Period maps with their Jacobians at many points: the points' packed model rows and
    their tables, start apexes, the period, each point's relative tolerance and the
    absolute one; the results: each point's last apex (``n × OUT_WIDTH``), its Jacobian
    (``n × 2 × 2``), the steps taken and the last status."""

    rows: np.ndarray
    aux: np.ndarray
    apex_height: np.ndarray
    speed: np.ndarray
    period: int
    rtol: np.ndarray
    atol: float
    out: np.ndarray
    J: np.ndarray
    count: np.ndarray
    status: np.ndarray


@njit(**ALLOCATING)
def apex_jacobians(batch):
    """:func:`period_map_with_jacobian` at every point of the :class:`JacobianBatch`
    ``batch``."""
    ws = st.workspace()
    tw = tangent_workspace()
    for i in range(batch.apex_height.shape[0]):
        runner = st.Runner(batch.rows[i], batch.aux, batch.rtol[i], batch.atol)
        n, code = period_map_with_jacobian(runner, batch.apex_height[i], batch.speed[i],
                                           batch.period, batch.out[i], batch.J[i], ws, tw)
        batch.count[i] = n
        batch.status[i] = code
