"""Periodic gaits of any passive runner: the full apex map, its fixed points and all multipliers.

The apex map takes the apex state z = (apex height, speed) to the next one, P(z).  A
period-k gait is a fixed point of P^k; its Floquet multipliers are the eigenvalues of
the Jacobian of P^k there, and it is stable when all non-trivial ones lie inside the unit
circle.  A conservative runner keeps its energy, so one multiplier is 1 (the direction
along which the energy changes) and is marked trivial; its gaits are sought at the
guess's energy, where the map is one-dimensional (the other multiplier is then
:func:`leglab.fixed_points`' λ).  Runners that do not conserve energy (damped legs,
lift-off lengths other than the touchdown length) are solved in both coordinates.

The Jacobian comes from the stance's variational equations, integrated on the compiled
engine's own steps, with the saltation at lift-off (:mod:`leglab.engine.tangent`); central
differences of the compiled apex map, extrapolated by Richardson (two step sizes), remain as
the cross-check (``jacobian="differences"``).  The engine integrates at tight tolerances
(rtol 1e-12).  See docs/model.md §3.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field

import numpy as np

from .._jit import compile_notice
from .._validate import check_integer, check_positive
from ..engine._layout import ANGLE, L_TD, OUT_APEX, OUT_SPEED, OUT_WIDTH
from ..engine.batch import LANE_LAW_TYPES, lane_law, run_batch
from ..engine.status import StepStatus
from ..engine.tangent import JacobianBatch, apex_jacobians
from ..model import check_model, implementation, register, section_states
from ..runner import SpringMass, pack_models
from ..stepping import steps_to_fall
from . import _gait_kernel as gk
from .fixed_points import FIXED_POINT_ATOL, FIXED_POINT_RTOL

__all__ = ["Gait", "find_gait", "gaits", "section_gait"]

#: relative step of the central differences (times the rest length, or the speed)
DIFFERENCE_STEP = 1e-5
#: a residual below this (m and m/s) is a converged gait
RESIDUAL_TOL = 1e-12
#: a residual that no Newton step reduces, below this, is the engine's noise floor (rtol
#: 1e-12 of the step's state): also converged, with its residual reported
NOISE_TOL = 1e-10


@dataclass(frozen=True)
class Gait:
    """A periodic gait (or the reason none was found from the guess).

    Attributes
    ----------
    apex_height, speed : float
        The gait's apex state (m, m/s).
    period : int
        Steps per period.
    multipliers : ndarray of complex
        Eigenvalues of the Jacobian of the period map at the gait.
    trivial : ndarray of bool
        Which multipliers belong to the energy direction of a conservative runner (= 1).
    multiplier_error : float
        Estimated error of the Jacobian's entries, which bounds the multipliers' for a
        well-conditioned eigenproblem (variational: the change at a 100× looser tolerance;
        differences: the Richardson estimate).
    residual : float
        |P^k(z) - z| at the result (m and m/s together, max norm).
    iterations : int
        Newton iterations taken.
    status : str
        ``"converged"``, ``"not_converged"`` (no gait within the iteration limit) or
        ``"fell"`` (the period map is not defined near the guess: the runner falls).
    """

    model: SpringMass = field(repr=False)
    apex_height: float
    speed: float
    period: int
    multipliers: np.ndarray
    trivial: np.ndarray
    multiplier_error: float
    residual: float
    iterations: int
    status: str
    #: the section state along ``model.section`` (for any model; None: (apex_height, speed))
    coordinates: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def state(self) -> dict:
        """The gait's section state by coordinate name (``{"apex_height": ..., "speed": ...}``
        for a runner)."""
        if self.coordinates is None:
            return {"apex_height": self.apex_height, "speed": self.speed}
        return {q.name: float(x) for q, x in zip(self.model.section, self.coordinates)}

    @property
    def froude(self) -> float:
        """The gait's Froude number vx² / (g L0) at its apex (:func:`leglab.froude`; NaN for a
        model without legs)."""
        from ..model import froude, froude_length

        L = froude_length(self.model)
        speed = self.state.get("speed", math.nan)
        if L is None or not math.isfinite(speed):
            return math.nan
        return froude(speed, L, getattr(self.model, "gravity", 9.81))

    @property
    def contact_sequence(self) -> str | None:
        """The phases of one period where the model names them (a quadruped's: "flight, H,
        HF, F, flight"), else None."""
        sequence = getattr(self.model, "contact_sequence", None)
        if sequence is None or not self.converged or self.coordinates is None:
            return None
        return sequence(self.coordinates, self.period)

    @property
    def spectral_radius(self) -> float:
        """The largest non-trivial multiplier's modulus (NaN if not converged; 0 where every
        multiplier is trivial)."""
        if not self.converged:
            return math.nan
        nontrivial = np.abs(self.multipliers[~self.trivial])
        return float(nontrivial.max()) if nontrivial.size else 0.0

    @property
    def stable(self) -> bool:
        """All non-trivial multipliers inside the unit circle (False if not converged)."""
        nontrivial = np.abs(self.multipliers[~self.trivial])
        return self.converged and bool(np.all(nontrivial < 1.0))

    def simulate(self, periods: int = 1, **kwargs):
        """The gait's trajectory over ``periods`` periods (:func:`leglab.simulate`)."""
        from ..trajectory import simulate

        return simulate(self.model, self.apex_height, self.speed, steps=periods * self.period,
                        **kwargs)


def _period_map(model, y, v, period):
    """P^period at many apex states: (next heights, next speeds), NaN where the runner falls.

    Calls the batch engine directly: the runner was validated once by :func:`find_gait`,
    and the public functions' checks would cost more than the steps of a small batch.
    """
    y = np.ascontiguousarray(y, dtype=float)
    rows, aux = pack_models([model])
    return period_map_rows(np.repeat(rows, y.size, axis=0), aux, y, v, period)


def period_map_rows(rows, aux, y, v, period):
    """P^period for one packed runner row per apex state (rows may differ)."""
    y = np.ascontiguousarray(y, dtype=float)
    v = np.ascontiguousarray(v, dtype=float)
    out_y = np.full(y.shape, np.nan)
    out_v = np.full(y.shape, np.nan)
    with np.errstate(invalid="ignore"):
        ok = (y >= rows[:, L_TD] * np.sin(rows[:, ANGLE])) & (v > 0)
    if ok.any():
        n = int(ok.sum())
        out = np.empty((n, OUT_WIDTH))
        count = np.empty(n, np.int32)
        status = np.empty(n, np.int8)
        run_batch(np.ascontiguousarray(rows[ok]), aux, y[ok], v[ok], int(period),
                  FIXED_POINT_RTOL, FIXED_POINT_ATOL, out, count, status, True)
        done = count == period
        idx = np.flatnonzero(ok)[done]
        out_y[idx] = out[done, OUT_APEX]
        out_v[idx] = out[done, OUT_SPEED]
    return out_y, out_v


def period_map_jacobians(rows, aux, y, v, period, rtol=FIXED_POINT_RTOL):
    """P^period and its Jacobian from the variational equations at many apex states, one
    packed runner row (and optionally one relative tolerance) each: (next heights, next
    speeds, Jacobians n × 2 × 2), NaN where the runner falls within the period."""
    y = np.ascontiguousarray(y, dtype=float)
    v = np.ascontiguousarray(v, dtype=float)
    rtol = np.ascontiguousarray(np.broadcast_to(rtol, y.shape), dtype=float)
    n = y.size
    out = np.full((n, OUT_WIDTH), np.nan)
    J = np.full((n, 2, 2), np.nan)
    count = np.zeros(n, np.int32)
    status = np.zeros(n, np.int8)
    with np.errstate(invalid="ignore"):
        ok = (y >= rows[:, L_TD] * np.sin(rows[:, ANGLE])) & (v > 0)
    if ok.any():
        sel = np.flatnonzero(ok)
        o, Jk = out[sel], J[sel]
        c, s = count[sel], status[sel]
        with compile_notice(apex_jacobians, "periodic gaits"):
            apex_jacobians(JacobianBatch(np.ascontiguousarray(rows[sel]), aux, y[sel], v[sel],
                                         int(period), rtol[sel], float(FIXED_POINT_ATOL), o, Jk, c, s))
        out[sel], J[sel], count[sel] = o, Jk, c
    done = count == period
    py = np.where(done, out[:, OUT_APEX], np.nan)
    pv = np.where(done, out[:, OUT_SPEED], np.nan)
    J[~done] = np.nan
    return py, pv, J


def jacobian(model, y, v, period):
    """The Jacobian of P^period at (y, v) from the variational equations and its error
    estimate (its change at a 100× looser tolerance); NaN where the runner falls."""
    rows = np.repeat(model._engine_row()[None], 2, axis=0)
    _, _, J = period_map_jacobians(rows, model.aux, [y, y], [v, v], period,
                                   [FIXED_POINT_RTOL, gk.LOOSER * FIXED_POINT_RTOL])
    return J[0], float(np.max(np.abs(J[1] - J[0])))


def difference_points(model, y, v):
    """The eight apex states of the Richardson central differences at (y, v) and the two
    steps (hy, hv); None at the touchdown height itself (no room for a difference)."""
    hy = DIFFERENCE_STEP * model.leg.rest_length
    hv = DIFFERENCE_STEP * v
    room = y - model.touchdown_height  # stay above the touchdown height
    if room < 2 * hy:
        hy = 0.5 * room
    if not hy > 0.0:
        return None
    ys, vs = [], []
    for h in (1.0, 0.5):
        ys += [y + h * hy, y - h * hy, y, y]
        vs += [v, v, v + h * hv, v - h * hv]
    return ys, vs, hy, hv


def richardson(py, pv, hy, hv):
    """Jacobian and error estimate from the period map at :func:`difference_points`."""
    P = np.stack([np.asarray(py), np.asarray(pv)])  # (2, 8)

    def central(k):
        c = P[:, 4 * k:4 * k + 4]
        scale = 0.5 if k else 1.0
        return np.column_stack([(c[:, 0] - c[:, 1]) / (2 * scale * hy),
                                (c[:, 2] - c[:, 3]) / (2 * scale * hv)])

    d0, d1 = central(0), central(1)
    return (4.0 * d1 - d0) / 3.0, float(np.max(np.abs(d1 - d0)) / 3.0)


def _difference_jacobian(model, y, v, period):
    """Jacobian of P^period at (y, v) by Richardson-extrapolated central differences;
    (J, error estimate), NaN where a perturbed step falls."""
    points = difference_points(model, y, v)
    if points is None:
        return np.full((2, 2), np.nan), np.inf
    ys, vs, hy, hv = points
    py, pv = _period_map(model, ys, vs, period)
    return richardson(py, pv, hy, hv)


def _damped_step(model, y, v, step, r, period, energy):
    """The Newton step, halved until the period map is defined there and the residual
    shrinks (at most 30 halvings); None if no such point.  At fixed ``energy`` the speed
    follows the apex height."""
    norm = np.max(np.abs(r))
    scale = 1.0
    for _ in range(30):
        y_new = y + scale * step[0]
        v_new = float(model.speed_at(y_new, energy)) if energy is not None else v + scale * step[1]
        if np.isfinite(y_new) and np.isfinite(v_new) and y_new >= model.touchdown_height and v_new > 0:
            py, pv = _period_map(model, [y_new], [v_new], period)
            if np.isfinite(py[0]) and max(abs(py[0] - y_new), abs(pv[0] - v_new)) < norm:
                return float(y_new), float(v_new)
        scale *= 0.5
    return None


JACOBIANS = ("variational", "differences")


def find_gait(model, apex_height: float | None = None, speed: float | None = None, *,
              period: int = 1, max_iterations: int = 20, jacobian: str = "variational",
              **coordinates) -> Gait:
    """A periodic gait near the section state ``(apex_height, speed, ...)``, by Newton's method.

    Parameters
    ----------
    model : leglab.Model
        Any model (:class:`leglab.model.Model`).  A passive runner (:class:`~leglab.SpringMass`:
        conservative or not, damped legs, pre-compressed landing with any lift-off length,
        retraction, every leg law) is solved in compiled code with the Jacobian from the
        variational equations.  A controlled hopper's gaits are those of its closed loop
        (:func:`leglab.control.gait.find_hopper_gait`, which returns a
        :class:`~leglab.control.HopperGait`).  Any other model is solved by Newton's method on
        its section map with central differences (:func:`section_gait`).
    apex_height, speed : float
        The guess (m, m/s).  For a conservative runner the gait is sought at the guess's
        energy.
    **coordinates : float
        The guess's other section coordinates, by name, for a model whose section has more
        than apex height and speed.
    period : int
        Steps per period (1: a period-1 gait).
    max_iterations : int
        Newton iterations before giving up (status ``"not_converged"``).
    jacobian : {"variational", "differences"}
        Where the period map's Jacobian comes from: the stance's variational equations with
        the saltation at lift-off (exact for the integrator's own steps; one period map per
        Newton iteration), or Richardson-extrapolated central differences (eight more period
        maps per iteration; the cross-check).  ``multiplier_error`` estimates the error of
        the Jacobian's entries: its change at a 100× looser tolerance, or the Richardson
        estimate.

    Returns
    -------
    Gait
        A guess from which Newton does not converge returns a Gait whose status says so.

    Examples
    --------
    >>> import numpy as np, leglab
    >>> leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    >>> runner = leglab.SpringMass(leg, 0.5, np.radians(65))
    >>> energy = runner.energy(0.16, 1.5)  # seed Fig. 2.14: y0 = L0, vx0 = 1.5 m/s
    >>> gait = leglab.find_gait(runner, 0.147, float(runner.speed_at(0.147, energy)))
    >>> round(gait.apex_height, 4), gait.status, gait.stable
    (0.1473, 'converged', True)
    """
    solve = implementation("find_gait", model)
    if solve is not None:
        return solve(model, apex_height, speed, period=period, max_iterations=max_iterations,
                     jacobian=jacobian, **coordinates)
    check_model(model)
    if jacobian != "variational":
        raise ValueError(f"jacobian={jacobian!r} applies to a SpringMass; another model's gait takes "
                         "its Jacobian from differences of its section map")
    guess = section_states(model, apex_height, speed, coordinates)
    if guess.ndim != 1:
        raise ValueError(f"the guess must be one state, a number per coordinate; got coordinates of "
                         f"shape {guess.shape[:-1]}")
    _check_counts(period=period, max_iterations=max_iterations)
    return section_gait(model, guess, period=period, max_iterations=max_iterations)


def _check_counts(**counts):
    for name, value in counts.items():
        check_integer(name, value, 1)


@register("find_gait", SpringMass)
def _runner_gait(model, apex_height, speed, *, period=1, max_iterations=20, jacobian="variational",
                 **coordinates):
    """:func:`find_gait` of a passive runner: Newton in compiled code."""
    if coordinates:
        raise ValueError(f"{sorted(coordinates)[0]} is not a coordinate of a runner's section "
                         "(apex_height, speed)")
    if apex_height is None or speed is None:
        raise ValueError("find_gait needs a guess: apex_height and speed")
    y = float(check_positive("apex_height", apex_height, "m", scalar=True))
    v = float(check_positive("speed", speed, "m/s", scalar=True))
    if y < model.touchdown_height:
        raise ValueError(f"apex_height must be >= the touchdown height L_td·sin(angle_of_attack) = "
                         f"{model.touchdown_height:.6g} m; got {y:.6g} m")
    if jacobian not in JACOBIANS:
        raise ValueError(f"jacobian must be one of {', '.join(map(repr, JACOBIANS))}; got {jacobian!r}")
    _check_counts(period=period, max_iterations=max_iterations)
    conservative = model.conservative
    if jacobian == "variational":
        first, solved = _solve_tangent(model._engine_row(), model.aux, y, v, period,
                                       conservative, max_iterations)
    else:
        first, solved = steps_to_fall(model, y, v, max_steps=1).status, None
    if first is not StepStatus.OK:
        raise ValueError(f"the runner's first step from apex_height = {y:.6g} m, speed = "
                         f"{v:.6g} m/s falls ({first.name}): no gait can start there")
    if solved is None:
        rows, aux = pack_models([model])
        kind = lane_law(rows)
        solved = (_solve_compiled(rows[0], aux, y, v, period, conservative, kind, max_iterations)
                  if kind >= 0 else _solve_python(model, y, v, period, conservative, max_iterations))
    y, v, J, err, residual, iterations, status = solved
    multipliers = eigenvalues(J)
    trivial = np.zeros(2, bool)
    if conservative and np.all(np.isfinite(multipliers)):
        trivial[np.argmin(np.abs(multipliers - 1.0))] = True
    return Gait(model, y, v, int(period), multipliers.astype(complex), trivial, err, residual,
                iterations, status)


_STATUS = {0: "converged", 1: "not_converged", 2: "fell"}
_FIRST = {int(s): s for s in StepStatus}  # (the enum's own lookup costs microseconds)


def _newton(period, conservative, max_iterations):
    """Newton's settings for the compiled loops (:class:`._gait_kernel.Newton`)."""
    return gk.Newton(int(period), bool(conservative), float(FIXED_POINT_RTOL),
                     float(FIXED_POINT_ATOL), int(max_iterations), float(RESIDUAL_TOL),
                     float(NOISE_TOL))


def _solve_tangent(row, aux, y, v, period, conservative, max_iterations):
    """Newton's loop in one kernel, the Jacobian from the variational equations."""
    result = np.empty(gk.R_WIDTH)
    with compile_notice(gk.newton_gait_tangent, "periodic gaits"):
        gk.newton_gait_tangent(row, aux, float(y), float(v),
                               _newton(period, conservative, max_iterations), result)
    return _FIRST[int(result[gk.R_FIRST])], _unpack(result)


def eigenvalues(J):
    """The two eigenvalues of a 2 × 2 matrix (complex; NaN if it is not finite), in closed
    form: the larger root of the characteristic polynomial without cancellation, the
    other from the determinant."""
    (a, b), (c, d) = J.tolist()
    if not math.isfinite(a + b + c + d):
        return np.full(2, complex(math.nan, math.nan))
    half = 0.5 * (a + d)
    root = cmath.sqrt(half * half - (a * d - b * c))
    big = half + root if half.real >= 0.0 else half - root
    det = a * d - b * c
    small = det / big if big != 0.0 else half - root
    return np.array([small, big], dtype=complex)


def _unpack(result):
    r = result.tolist()
    J = np.array([r[gk.R_J:gk.R_J + 2], r[gk.R_J + 2:gk.R_J + 4]])
    return (r[gk.R_Y], r[gk.R_V], J, r[gk.R_ERROR], r[gk.R_RESIDUAL], int(r[gk.R_ITERATIONS]),
            _STATUS[int(r[gk.R_STATUS])])


def _solve_compiled(row, aux, y, v, period, conservative, kind, max_iterations):
    """Newton's loop in one kernel on the batch engine's lanes (:mod:`._gait_kernel`)."""
    result = np.empty(gk.R_WIDTH)
    with compile_notice(gk.newton_gait, "periodic gaits"):
        gk.newton_gait(row, aux, float(y), float(v), _newton(period, conservative, max_iterations),
                       LANE_LAW_TYPES[int(kind)], DIFFERENCE_STEP, result)
    return _unpack(result)


def _solve_python(model, y, v, period, conservative, max_iterations):
    """Newton's loop in Python, one batch call per evaluation (legs without a lane
    kernel; the compiled loop's reference)."""
    energy = float(model.energy(y, v))
    iterations, status = 0, "not_converged"
    for iterations in range(1, max_iterations + 1):
        py, pv = _period_map(model, [y], [v], period)
        if not np.isfinite(py[0]):
            status = "fell"
            break
        r = np.array([py[0] - y, pv[0] - v])
        if np.max(np.abs(r)) <= RESIDUAL_TOL:
            status = "converged"
            break
        J, _ = _difference_jacobian(model, y, v, period)
        if not np.all(np.isfinite(J)):
            status = "fell"
            break
        if conservative:  # along the energy level: v follows y, dv/dy = -g / v
            dv = -model.gravity / v
            slope = J[0, 0] + J[0, 1] * dv - 1.0
            dy = -r[0] / slope
            step = np.array([dy, dv * dy])
        else:
            step = np.linalg.solve(J - np.eye(2), -r)
        moved = _damped_step(model, y, v, step, r, period, energy if conservative else None)
        if moved is None:  # no smaller residual near: the engine's noise floor, or no gait
            status = "converged" if np.max(np.abs(r)) <= NOISE_TOL else "fell"
            break
        y, v = moved
    py, pv = _period_map(model, [y], [v], period)
    residual = float(np.max(np.abs([py[0] - y, pv[0] - v]))) if np.isfinite(py[0]) else np.inf
    if status == "not_converged" and residual <= RESIDUAL_TOL:
        status = "converged"
    J, err = _difference_jacobian(model, y, v, period) if np.isfinite(residual) else (np.full((2, 2), np.nan), np.inf)
    return y, v, J, err, residual, iterations, status


#: a model with more section coordinates than this has its Jacobian applied (central
#: differences along each direction: Newton-Krylov, ARPACK) rather than formed
DENSE_LIMIT = 32
#: the largest multipliers an applied gait computes
APPLIED_MULTIPLIERS = 12

#: relative step of the generic section map's central differences (of each coordinate's size,
#: at least 1 in its unit)
SECTION_DIFFERENCE_STEP = 1e-6
#: a generic gait's residual (max norm, in the coordinates' units) below this is converged;
#: one that no Newton step reduces, below GENERIC_NOISE_TOL, is the map's noise floor
GENERIC_RESIDUAL_TOL = 1e-10
GENERIC_NOISE_TOL = 1e-7


def _section_period(model, states, period):
    """P^period of many section states: an array of next states, NaN rows where it falls."""
    return model.section_map(np.atleast_2d(states), steps=period).states


def _section_jacobian(model, u, period, scale=1.0):
    """Central differences of P^period at u (each coordinate's step SECTION_DIFFERENCE_STEP ×
    max(|u_i|, 1) × scale), in one batch of 2d section maps; NaN where a perturbed state falls."""
    return _section_jacobians(model, u, period, (scale,))[0]


def _section_jacobians(model, u, period, scales):
    """:func:`_section_jacobian` at each of ``scales``, all in one batch of section maps."""
    d = u.size
    blocks, steps = [], []
    for scale in scales:
        h = scale * SECTION_DIFFERENCE_STEP * np.maximum(np.abs(u), 1.0)
        points = np.repeat(u[None], 2 * d, axis=0)
        points[np.arange(d), np.arange(d)] += h
        points[d + np.arange(d), np.arange(d)] -= h
        blocks.append(points)
        steps.append(h)
    P = _section_period(model, np.vstack(blocks), period)
    out = []
    for k, h in enumerate(steps):
        Pk = P[2 * d * k:2 * d * (k + 1)]
        out.append(((Pk[:d] - Pk[d:]) / (2.0 * h[:, None])).T)
    return out


def _energy_gradient(model, u):
    """The gradient of a conservative model's ``energy(*coordinates)`` at u (central
    differences)."""
    h = SECTION_DIFFERENCE_STEP * np.maximum(np.abs(u), 1.0)
    grad = np.empty(u.size)
    for i in range(u.size):
        up, down = u.copy(), u.copy()
        up[i] += h[i]
        down[i] -= h[i]
        grad[i] = (float(model.energy(*up)) - float(model.energy(*down))) / (2.0 * h[i])
    return grad


def section_gait(model, guess, *, period: int = 1, max_iterations: int = 20) -> Gait:
    """A period-``period`` gait of any :class:`leglab.model.Model` near the section state
    ``guess``, by Newton's method on its section map with the Jacobian from central
    differences.

    For a conservative model the energy of the guess is kept: its level, ``energy(u) =
    energy(guess)``, joins ``P(u) - u = 0`` as one more equation (the system is then
    overdetermined by the trivial direction and solved by least squares), and the
    multiplier nearest 1 is marked trivial.  Each Newton step is halved until the map is
    defined there and the residual shrinks.  The multipliers are the eigenvalues of the
    difference Jacobian; ``multiplier_error`` is their change at twice the difference step.
    """
    u = np.asarray(guess, dtype=float).copy()
    d = u.size
    if d > DENSE_LIMIT:
        return _applied_gait(model, u, period, max_iterations)
    names = [q.name for q in model.section]
    conservative = bool(model.conservative)
    level = float(model.energy(*u)) if conservative else None
    run = model.section_map(u[None, :], steps=period)
    first = run.states[0]
    if not np.all(np.isfinite(first)):
        from ..engine.status import StepStatus

        state = ", ".join(f"{n} = {x:.6g}" for n, x in zip(names, u))
        try:
            why = StepStatus(int(run.status[0])).name
        except ValueError:
            why = f"status {int(run.status[0])}"
        raise ValueError(f"the model's first period from {state} falls ({why} after "
                         f"{int(run.steps[0])} of {period} sections): no gait can start there")
    status, iterations = "not_converged", 0
    Pu = first  # (P^period at u, kept from where it was computed)
    for iterations in range(1, max_iterations + 1):
        if not np.all(np.isfinite(Pu)):
            status = "fell"
            break
        r = Pu - u
        norm = float(np.max(np.abs(r)))
        if norm <= GENERIC_RESIDUAL_TOL:
            status = "converged"
            break
        J = _section_jacobian(model, u, period)
        if not np.all(np.isfinite(J)):
            status = "fell"
            break
        A, b = J - np.eye(d), -r
        if conservative:
            A = np.vstack([A, _energy_gradient(model, u)])
            b = np.append(b, level - float(model.energy(*u)))
        step = np.linalg.lstsq(A, b, rcond=None)[0]
        moved = None
        for halving in range(30):
            trial = u + 0.5 ** halving * step
            Pt = _section_period(model, trial, period)[0]
            if np.all(np.isfinite(Pt)) and np.max(np.abs(Pt - trial)) < norm:
                moved = trial
                break
        if moved is None:  # no smaller residual near: the map's noise floor, or no gait
            status = "converged" if norm <= GENERIC_NOISE_TOL else "not_converged"
            break
        u, Pu = moved, Pt
    residual = float(np.max(np.abs(Pu - u))) if np.all(np.isfinite(Pu)) else math.inf
    if status == "not_converged" and residual <= GENERIC_RESIDUAL_TOL:
        status = "converged"
    multipliers = np.full(d, complex(math.nan, math.nan))
    error = math.inf
    trivial = np.zeros(d, bool)
    if status == "converged":
        J, J2 = _section_jacobians(model, u, period, (1.0, 2.0))  # (one batch)
        if np.all(np.isfinite(J)):
            multipliers = np.linalg.eigvals(J).astype(complex)
            multipliers = multipliers[np.lexsort((-multipliers.imag, -np.abs(multipliers)))]
            if np.all(np.isfinite(J2)):
                other = np.linalg.eigvals(J2)
                error = float(max(np.min(np.abs(other - m)) for m in multipliers))
            if conservative:
                trivial[np.argmin(np.abs(multipliers - 1.0))] = True
    by_name = dict(zip(names, u))
    return Gait(model, float(by_name.get("apex_height", math.nan)), float(by_name.get("speed", math.nan)),
                int(period), multipliers, trivial, error, residual, iterations, status,
                coordinates=u.copy())


def gaits(model, apex_height=None, speed=None, *, period: int = 1, points: int = 5,
          max_iterations: int = 20, energy: float | None = None, **ranges) -> tuple[Gait, ...]:
    """All periodic gaits that Newton reaches from a grid of guesses over a region of section
    states, each once (sorted by apex height, or by the first coordinate), for any
    :class:`leglab.Model`.

    A conservative model has its gaits in families along the energy: give ``energy`` (J), and
    the grid spans the other coordinates, each guess's speed set to lie on that energy
    (guesses where no speed reaches it are skipped); the gaits found are those at that energy
    (a quadruped's bounds and pronks; a runner's are :func:`leglab.fixed_points`).

    Parameters
    ----------
    apex_height, speed : (float, float)
        The region's ranges (m, m/s); no speed range at a given ``energy``.
    energy : float, optional
        A conservative model's energy (J) of the gaits looked for.
    **ranges
        The ranges of the section's other coordinates, by name (a single number holds one
        fixed); every coordinate needs one.
    points : int
        Guesses per axis (``points`` to the power of the ranges in all); guesses whose first
        period falls are skipped.

    Examples
    --------
    >>> import numpy as np, leglab
    >>> slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(70))
    >>> damped = slip.replace(leg=leglab.Damped(slip.leg, 20.0), touchdown_length=0.97,
    ...                       liftoff_length=1.0)
    >>> [round(g.apex_height, 4) for g in leglab.gaits(damped, (0.93, 1.0), (4.5, 5.5))]
    [0.9565]
    """
    check_model(model)
    names = [q.name for q in model.section]
    if model.conservative and energy is None:
        raise ValueError("gaits of a conservative model needs energy=: its gaits come in families "
                         "along the energy, one of each at every energy (or use leglab.find_gait "
                         "from a guess)")
    if energy is not None:
        if not model.conservative:
            raise ValueError(f"energy= applies to a conservative model; this {type(model).__name__} "
                             f"does not keep its energy ({getattr(model, 'nonconservative_reason', '')})")
        if speed is not None or "speed" in ranges:
            raise ValueError("give the speed's range or the energy, not both: at a given energy each "
                             "guess's speed follows from it")
        if "speed" not in names:
            raise ValueError("energy= needs a section with a speed coordinate, set from the energy")
        from .._validate import check_finite

        energy = float(check_finite("energy", energy, scalar=True))
        speed = 1.0  # (a placeholder axis: each guess's speed is set from the energy)
    given = dict(ranges)
    for name, value in (("apex_height", apex_height), ("speed", speed)):
        if value is not None:
            given[name] = value
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise ValueError(f"{unknown[0]} is not a coordinate of this model's section ({', '.join(names)})")
    missing = [n for n in names if n not in given]
    if missing:
        raise ValueError(f"gaits needs a range of every coordinate of the section; missing: "
                         f"{', '.join(missing)}")
    axes = []
    for q in model.section:
        value = np.asarray(given[q.name], dtype=float)
        if value.ndim == 0:
            axes.append(np.array([float(q.check(value))]))
            continue
        if value.shape != (2,) or not np.all(np.isfinite(value)) or not value[0] < value[1]:
            raise ValueError(f"{q.name} must be a range (low, high) with low < high; got {given[q.name]!r}")
        q.check(value)
        axes.append(value)
    _check_counts(points=points, period=period, max_iterations=max_iterations)
    grids = [np.linspace(a[0], a[1], points) if a.size == 2 else a for a in axes]
    guesses = np.stack([g.ravel() for g in np.meshgrid(*grids, indexing="ij")], axis=1)
    if energy is not None:
        guesses = _on_energy(model, guesses, names.index("speed"), energy)
    first = model.section_map(guesses, steps=period).states
    found: list[Gait] = []
    for guess in guesses[np.all(np.isfinite(first), axis=1)]:
        gait = find_gait(model, period=period, max_iterations=max_iterations,
                         **dict(zip(names, map(float, guess))))
        if gait.converged and not any(_same_gait(g, gait) for g in found):
            found.append(gait)
    return tuple(sorted(found, key=lambda g: _coordinates(g)[0]))


def _on_energy(model, guesses, k, energy):
    """The guesses with their coordinate ``k`` (the speed, > 0) set so that the model's energy
    is ``energy``; those where no speed reaches it left out (the energy grows with the
    speed)."""
    from scipy.optimize import brentq

    def excess(v, u):
        u = u.copy()
        u[k] = v
        return float(model.energy(*u)) - energy

    out = []
    for u in guesses:
        if excess(0.0, u) >= 0.0:  # (the energy is already reached at rest)
            continue
        high = 1.0
        while excess(high, u) < 0.0 and high < 1e6:
            high *= 2.0
        if excess(high, u) < 0.0:
            continue
        u = u.copy()
        u[k] = brentq(excess, 0.0, high, args=(u,), xtol=1e-14, rtol=1e-15)
        out.append(u)
    return np.array(out).reshape(-1, guesses.shape[1])


def _coordinates(gait) -> np.ndarray:
    """A gait's section state (apex height and speed for a runner's)."""
    return np.asarray(gait.coordinates if gait.coordinates is not None
                      else [gait.apex_height, gait.speed], float)


def _same_gait(a, b, tol=1e-7) -> bool:
    """Whether two gaits are one (of the same period; their states within ``tol``, relative to
    max(|x|, 1), of each other, or of a state of the other's orbit where the period is longer)."""
    if a.period != b.period:
        return False
    x, y = _coordinates(a), _coordinates(b)
    states = [y]
    for _ in range(b.period - 1):
        states.append(b.model.section_map(states[-1][None], steps=1).states[0])
    scale = np.maximum(np.abs(x), 1.0)
    return any(np.all(np.abs(s - x) <= tol * scale) for s in states)


# --- Newton and the multipliers of large section states (the Jacobian applied, never formed) --

class MapFell(Exception):
    """A map falls on both sides of a difference: its Jacobian cannot be applied there."""


def difference_operator(P, u, base, h):
    """The Jacobian of a map ``P`` at ``u`` (``base`` = P(u)) as a SciPy ``LinearOperator``:
    central differences of step ``h`` along each direction it is applied to, one-sided next to
    a fall (where ``P`` returns None), :class:`MapFell` where both sides fall."""
    from scipy.sparse.linalg import LinearOperator

    def matvec(v):
        v = np.ravel(v)
        size = float(np.linalg.norm(v))
        if size == 0.0:
            return np.zeros_like(v)
        plus, minus = P(u + (h / size) * v), P(u - (h / size) * v)
        if plus is None and minus is None:
            raise MapFell
        if plus is None or minus is None:  # (one-sided next to a fall)
            return (plus - base if minus is None else base - minus) * (size / h)
        return (plus - minus) * (size / (2 * h))

    return LinearOperator((u.size, u.size), matvec=matvec, dtype=float)


def newton_krylov_solve(residual, u, max_iterations, tol, noise_tol, fall_residual):
    """Newton-Krylov on ``residual(u) = P(u) - u`` (None where the model falls): (u, residual,
    iterations, status), the residual's max norm.

    First SciPy's ``newton_krylov`` (GMRES inside, its line search), which converges from
    most guesses; where it does not (its line search, finding no decrease, takes the full step,
    which may land where the model falls), a damped Newton from the same guess: SciPy's
    ``KrylovJacobian`` for the linear solves (GMRES on differences of the map along each Krylov
    direction) and the step halved until the residual's norm falls (at most 14 times), a
    trial step from which the model falls counting as no decrease.  Converged below ``tol``,
    or below ``noise_tol`` where no step reduces the residual further (the map's noise).
    """
    from scipy.optimize import KrylovJacobian, NoConvergence, newton_krylov

    def or_fall(F, size):
        # where a perturbed state falls, a large residual: the direction's products are then
        # meaningless, and the line search backs off
        return np.full(size, fall_residual) if F is None else F

    first = residual(u)
    if first is None:
        return u, math.inf, 0, "fell"
    r0 = float(np.max(np.abs(first)))
    if r0 < tol:
        return u, r0, 0, "converged"
    counter = {"n": 0}

    def count(x, f):
        counter["n"] += 1

    try:
        x = newton_krylov(lambda v: or_fall(residual(v), v.size), u, f_tol=tol, maxiter=max_iterations,
                          rdiff=1e-7, method="gmres", inner_maxiter=100, callback=count)
    except NoConvergence as e:
        x = np.asarray(e.args[0], float)
    except ValueError:  # (a Krylov solve that returned nothing)
        x = None
    last = None if x is None else residual(x)
    if last is not None and float(np.max(np.abs(last))) < noise_tol:
        return x, float(np.max(np.abs(last))), counter["n"], "converged"
    F = first
    it = 0
    for it in range(max_iterations + 1):
        r = float(np.max(np.abs(F)))
        if r < tol:
            return u, r, it, "converged"
        if it == max_iterations:
            break
        J = KrylovJacobian(rdiff=1e-7, method="gmres", inner_maxiter=100)
        J.setup(u, F, lambda v: or_fall(residual(v), v.size))
        try:
            delta = -J.solve(F, tol=0.1 * float(np.linalg.norm(F)))
        except (ValueError, np.linalg.LinAlgError):
            break
        norm = float(np.linalg.norm(F))
        lam = 1.0
        while lam > 1e-4:
            trial = u + lam * delta
            Ft = residual(trial)
            if Ft is not None and float(np.linalg.norm(Ft)) < (1 - 1e-4 * lam) * norm:
                break
            lam *= 0.5
        else:
            break
        u, F = trial, Ft
    r = float(np.max(np.abs(F)))
    return u, r, it, "converged" if r < noise_tol else "not_converged"


def leading_multipliers(operator, k: int) -> np.ndarray:
    """The ``k`` largest eigenvalues (ARPACK, ``scipy.sparse.linalg.eigs``) of the map's
    Jacobian as a linear ``operator`` (its products: differences along each direction),
    largest modulus first."""
    from scipy.sparse.linalg import ArpackNoConvergence, eigs

    d = operator.shape[0]
    k = min(k, d - 2)
    try:
        lam = eigs(operator, k=k, which="LM", tol=1e-8, maxiter=50 * d, v0=np.ones(d),
                   return_eigenvectors=False)
    except ArpackNoConvergence as e:
        lam = e.eigenvalues
    lam = np.asarray(lam, complex)
    return lam[np.lexsort((-lam.imag, -np.abs(lam)))]


def _applied_gait(model, u, period, max_iterations) -> Gait:
    """:func:`section_gait` of a model with more than ``DENSE_LIMIT`` coordinates: Newton-Krylov
    (:func:`newton_krylov_solve`) and the ``APPLIED_MULTIPLIERS`` largest multipliers
    (:func:`leading_multipliers`, their error the change at twice the difference step)."""
    if model.conservative:
        raise ValueError(f"a conservative model with {u.size} section coordinates: its gaits need the "
                         f"dense Newton (at most {DENSE_LIMIT} coordinates), which keeps its energy level")

    def P(x):
        out = _section_period(model, x, period)[0]
        return out if np.all(np.isfinite(out)) else None

    def residual(x):
        Px = P(x)
        return None if Px is None else Px - x

    if residual(u) is None:
        names = [q.name for q in model.section]
        raise ValueError(f"the model's first period from {names[0]} = {u[0]:.6g}, ... falls: no gait "
                         "can start there")
    u, residual_norm, iterations, status = newton_krylov_solve(
        residual, u, max_iterations, GENERIC_RESIDUAL_TOL, GENERIC_NOISE_TOL, 1e3)
    multipliers, error = np.full(APPLIED_MULTIPLIERS, complex(math.nan, math.nan)), math.inf
    if status == "converged":
        base = P(u)
        try:
            multipliers = leading_multipliers(difference_operator(P, u, base, SECTION_DIFFERENCE_STEP),
                                              APPLIED_MULTIPLIERS)
            other = leading_multipliers(difference_operator(P, u, base, 2 * SECTION_DIFFERENCE_STEP),
                                        APPLIED_MULTIPLIERS)
            error = float(max(np.min(np.abs(other - m)) for m in multipliers[:max(1, multipliers.size // 2)]))
        except MapFell:  # (the map falls on both sides of a difference: no multipliers there)
            multipliers, error, status = np.full(APPLIED_MULTIPLIERS, complex(math.nan, math.nan)), math.inf, "fell"
    by_name = {q.name: x for q, x in zip(model.section, u)}
    return Gait(model, float(by_name.get("apex_height", math.nan)), float(by_name.get("speed", math.nan)),
                int(period), multipliers, np.zeros(multipliers.size, bool), error, residual_norm,
                iterations, status, coordinates=u.copy())
