"""Continuation of periodic gaits along a parameter, and their bifurcations.

A gait family is the solution set of G(x, p) = 0, where x is the gait's unknown apex
state and p one model parameter: for a runner that does not conserve energy x = (y, v)
and G = P^k(x) - x; for a conservative runner the gait is sought on one energy level
(x = y, v following it, G = P^k_y - y), unless the parameter is the energy or the speed
itself.  Pseudo-arclength continuation (Keller 1977) follows the curve through folds:
from a point u = (x, p) and its unit tangent t (the null vector of DG), a predictor
u + Δs·t is corrected by Newton's method on [G(u); t·(u - u_pred)] = 0, with the step
Δs adapted to the corrector's work.  Along the branch, test functions that change sign
mark bifurcations, which are then located by the Illinois method along the arc:

* fold: the tangent's parameter component (a real multiplier through +1);
* period doubling: Π(1 + μ) over the non-trivial multipliers μ (one through -1);
* Neimark-Sacker: det J - 1 while the two multipliers are a complex pair.

At a period doubling the period-2 branch leaves along the -1 eigenvector with the
parameter stationary; it is found by a corrector across the period-1 branch and followed
in turn.  All variables are scaled (lengths by the rest length, speeds by the gait's,
the parameter by the span to ``stop``) so that the arclength weighs them alike.
See docs/model.md §3 and docs/gaits.md.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from .._validate import check_finite, check_positive
from ..runner import SpringMass, pack_models
from .._warnings import InterruptedSweepWarning
from ..model import implementation
from ..parameters import PARAMETERS, build_leg, check_names, current_value
from ._gait_kernel import LOOSER
from .fixed_points import FIXED_POINT_RTOL
from .gaits import RESIDUAL_TOL, Gait, find_gait, period_map_jacobians, period_map_rows

__all__ = ["Bifurcation", "Branch", "continue_gait", "stability_boundary", "with_parameter"]

#: relative step of the central differences in the parameter
PARAMETER_STEP = 1e-6
#: Newton iterations of the corrector before the step is halved
CORRECTOR_ITERATIONS = 8
#: bifurcations are located to this fraction of the parameter's scale
LOCATE_TOL = 1e-11
KINDS = ("fold", "period_doubling", "neimark_sacker")
#: a branch ends where an apex of its orbit comes this close to the touchdown height (times
#: the rest length): the flight vanishes there and the apex map stops being smooth
GRAZE = 1e-5


def with_parameter(model: SpringMass, name: str, value: float) -> SpringMass:
    """The runner with one model parameter changed (``k10`` converted for its leg)."""
    kind = PARAMETERS[name].kind
    if kind == "leg":
        return model.replace(leg=build_leg(model.leg, {name: float(value)}))
    if kind == "runner":
        return model.replace(**{name: float(value)})
    raise ValueError(f"{name!r} is a start value, not a model parameter")


def _apex_ok(model, y, v):
    """Whether (y, v) is an apex the period map (and its Jacobian) is defined at."""
    return math.isfinite(y) and math.isfinite(v) and v > 0 and y > model.touchdown_height


def _cached(cache: dict, key, build, limit: int = 256):
    """``build()`` memoised in ``cache`` (emptied when full); None where it raises a
    ValueError (a parameter value outside its range)."""
    if key not in cache:
        if len(cache) > limit:
            cache.clear()
        try:
            cache[key] = build()
        except ValueError:
            cache[key] = None
    return cache[key]


@dataclass(frozen=True)
class Bifurcation:
    """A located bifurcation of a gait branch.

    Attributes
    ----------
    kind : str
        ``"fold"`` (a multiplier through +1), ``"period_doubling"`` (through -1) or
        ``"neimark_sacker"`` (a complex pair through the unit circle).
    parameter : str
        The continued parameter's name.
    value : float
        Its value at the bifurcation (SI units, radians).
    gait : Gait
        The gait there (its runner has ``parameter = value``).
    """

    kind: str
    parameter: str
    value: float
    gait: Gait = field(repr=False)


@dataclass(frozen=True)
class Branch:
    """A continued gait branch: ``points`` (an ``xarray.Dataset`` along ``point``) and its
    located ``bifurcations``.  Save it with ``leglab.save(branch.points, path)``."""

    points: xr.Dataset
    bifurcations: tuple[Bifurcation, ...]

    @property
    def parameter(self) -> str:
        return self.points.attrs["parameter"]

    def __len__(self) -> int:
        return self.points.sizes["point"]

    def __repr__(self):
        from .. import _repr as R

        p = self.points
        values = p[self.parameter].values if self.parameter in p else np.array([])
        lines = [f"{self.parameter} {R.values(values)}"]
        if "stable" in p:
            lines.append(f"stable at {int(np.count_nonzero(p['stable'].values))} of {len(self)} points")
        lines += [f"{b.kind} at {self.parameter} = {b.value:.6g}" for b in self.bifurcations]
        if not self.bifurcations:
            lines.append("no bifurcation located")
        lines.append("(.points: the xarray.Dataset; .plot(): the bifurcation diagram)")
        return R.block(f"Branch: {len(self)} gaits along {self.parameter}", lines)

    def plot(self, ax=None, **kwargs):
        """The bifurcation diagram (:func:`leglab.plot.bifurcation_diagram`)."""
        from ..plot import bifurcation_diagram

        return bifurcation_diagram(self, ax=ax, **kwargs)


class _Family:
    """G(x, p) = 0 for one runner family, in unscaled variables u = (x..., p)."""

    def __init__(self, model, parameter, period, energy, scale_p, speed_scale):
        self.base, self.parameter, self.period = model, parameter, period
        self.scale_p = scale_p  # the parameter's scale: the continuation's span
        self.speed_scale = speed_scale
        self.conservative = model.conservative
        self.mode = parameter if parameter in ("energy", "speed") else "model"
        self.energy = energy  # held fixed (conservative, parameter not energy/speed)
        self.n = 1 if self.conservative else 2
        _, self.aux = pack_models([model])
        self._models = {}

    def model_at(self, p):
        """The runner at parameter value p; None where that value is not valid."""
        if self.mode != "model":
            return self.base
        key = float(p)
        return _cached(self._models, key, lambda: with_parameter(self.base, self.parameter, key))

    def state(self, model, x, p):
        """The full apex state (y, v) of unknowns x at parameter p."""
        if not self.conservative:
            return float(x[0]), float(x[1])
        y = float(x[0])
        if self.mode == "speed":
            return y, float(p)
        energy = float(p) if self.mode == "energy" else self.energy
        return y, float(model.speed_at(y, energy))

    def u_of(self, y, v, p):
        return np.array([y, p] if self.conservative else [y, v, p], dtype=float)

    def evaluate(self, u):
        """(G, DG, J, J error, y, v) at u, or None where the map is not defined there.

        DG's state columns come from the apex map's Jacobian J (the variational equations,
        with J's error estimate from a 100× looser tolerance), its parameter column from
        central differences in the parameter, all in one batch.
        """
        x, p = u[:-1], float(u[-1])
        model = self.model_at(p)
        if model is None:
            return None
        y, v = self.state(model, x, p)
        if not _apex_ok(model, y, v):
            return None
        row = model._engine_row()
        rows, ys, vs = [row, row], [y, y], [v, v]
        rtols = [FIXED_POINT_RTOL, LOOSER * FIXED_POINT_RTOL]
        hp = None
        if self.mode == "model":  # central differences, one-sided at a range's end
            hp = PARAMETER_STEP * max(abs(p), self.scale_p)
            sides = [(p + hp, self.model_at(p + hp)), (p - hp, self.model_at(p - hp))]
            if sides[0][1] is None and sides[1][1] is None:
                return None
            if sides[1][1] is None:
                sides[1] = (p, model)
            elif sides[0][1] is None:
                sides[0] = (p, model)
            hp = sides[0][0] - sides[1][0]
            for q, m in sides:
                yy, vv = self.state(m, x, q)
                if not _apex_ok(m, yy, vv):
                    return None
                ys.append(yy)
                vs.append(vv)
                rows.append(m._engine_row())
                rtols.append(FIXED_POINT_RTOL)
        py, pv, Js = period_map_jacobians(np.stack(rows), self.aux, ys, vs, self.period, rtols)
        if not (np.all(np.isfinite(py)) and np.all(np.isfinite(Js[:2]))):
            return None
        J, err = Js[0], float(np.max(np.abs(Js[1] - Js[0])))
        n = self.n
        DG = np.empty((n, n + 1))
        if self.conservative:
            G = np.array([py[0] - y])
            if self.mode == "speed":
                DG[0, 0] = J[0, 0] - 1.0
                DG[0, 1] = J[0, 1]
            else:
                dv_dy = -model.gravity / v
                DG[0, 0] = J[0, 0] + J[0, 1] * dv_dy - 1.0
                if self.mode == "energy":
                    DG[0, 1] = J[0, 1] / (model.mass * v)
                else:
                    DG[0, 1] = (py[2] - py[3]) / hp
        else:
            G = np.array([py[0] - y, pv[0] - v])
            DG[:, :2] = J - np.eye(2)
            DG[:, 2] = [(py[2] - py[3]) / hp, (pv[2] - pv[3]) / hp]
        return G, DG, J, err, y, v


class _Arc:
    """Pseudo-arclength continuation of H(u) = 0 for a :class:`_Family`-like problem
    with ``evaluate(u) -> (H, DH, ...)`` and scales for u and H."""

    def __init__(self, problem, u_scale, h_scale, tol):
        self.problem, self.s, self.hs, self.tol = problem, np.asarray(u_scale, float), \
            np.asarray(h_scale, float), tol

    def tangent(self, DH, previous=None):
        """Unit tangent (scaled) from the null space of DH, oriented along ``previous``."""
        A = DH * self.s / self.hs[:, None]
        _, _, vt = np.linalg.svd(A)
        t = vt[-1]
        if previous is not None and t @ previous < 0:
            t = -t
        return t / np.linalg.norm(t)

    def correct(self, u_pred, t):
        """Newton on [H(u); t·(ũ - ũ_pred)] = 0; (u, evaluation, iterations) or None."""
        u = u_pred.copy()
        last = np.inf
        for it in range(1, CORRECTOR_ITERATIONS + 1):
            ev = self.problem.evaluate(u)
            if ev is None:
                return None
            H, DH = ev[0], ev[1]
            c = t @ ((u - u_pred) / self.s)
            if it > 1 and abs(c) <= 1e-12 and (np.all(np.abs(H) <= self.tol) or (
                    last <= 1e-11 and np.all(np.abs(H) <= 100 * self.tol))):  # noise floor
                return u, ev, it
            A = np.vstack([DH * self.s / self.hs[:, None], t])
            rhs = -np.concatenate([H / self.hs, [c]])
            try:
                du = np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(du)) or np.max(np.abs(du)) > 0.5:
                return None
            u = u + du * self.s
            last = float(np.max(np.abs(du)))
            if last <= 1e-13 and np.all(np.abs(H) <= self.tol):
                ev = self.problem.evaluate(u)
                return (u, ev, it) if ev is not None else None
        return None


def _tests(J, trivial, tangent_p):
    """The bifurcation test functions at a point: (fold, period doubling, Neimark-Sacker,
    complex pair)."""
    mu = np.linalg.eigvals(J).astype(complex)
    mu = mu[~trivial] if trivial.any() else mu
    pd = float(np.prod(1.0 + mu).real)
    complex_pair = mu.size == 2 and abs(mu[0].imag) > 1e-12
    ns = float(np.prod(np.abs(mu)) - 1.0) if mu.size == 2 else 1.0
    return np.array([tangent_p, pd, ns]), complex_pair


def _is_bifurcation(kind, J, trivial):
    """Whether the located point has the multiplier its kind needs (to 1e-4)."""
    mu = np.linalg.eigvals(J).astype(complex)[~trivial]
    target = {"fold": np.abs(mu - 1.0), "period_doubling": np.abs(mu + 1.0),
              "neimark_sacker": np.abs(np.abs(mu) - 1.0) + (np.abs(mu.imag) < 1e-12)}[kind]
    return bool(np.min(target) < 1e-4 * max(1.0, float(np.max(np.abs(mu)))))


def _multipliers(J, conservative):
    mu = np.linalg.eigvals(J).astype(complex)
    trivial = np.zeros(2, bool)
    if conservative:
        trivial[np.argmin(np.abs(mu - 1.0))] = True
    return mu, trivial


class _Tracer:
    """Follows one branch inside the parameter interval [lo, hi] and records its points."""

    def __init__(self, family, arc, bounds, max_points, step):
        self.family, self.arc, self.bounds = family, arc, bounds
        self.max_points, self.step = max_points, step
        self.points, self.bifurcations = [], []
        self.end = "max_points"

    def record(self, u, ev, t, label=""):
        J, err, y, v = ev[2], ev[3], ev[4], ev[5]
        mu, trivial = _multipliers(J, self.family.conservative)
        self.points.append(dict(p=float(u[-1]), y=y, v=v, mu=mu, trivial=trivial, err=err,
                                label=label, residual=float(np.max(np.abs(ev[0]))),
                                tangent=t.copy(), u=u.copy(), J=J))

    def gait_at(self, u, ev):
        J, err, y, v = ev[2], ev[3], ev[4], ev[5]
        model = self.family.model_at(float(u[-1]))
        mu, trivial = _multipliers(J, self.family.conservative)
        return Gait(model, y, v, self.family.period, mu, trivial, err,
                    float(np.max(np.abs(ev[0]))), 0, "converged")

    def locate(self, ua, ta, s_hi, which, fa, fb):
        """Illinois iteration on the arclength s in (0, s_hi] from ua along ta for the sign
        change of test function ``which``; (u, ev, t) at the bifurcation or None."""
        arc = self.arc
        lo, hi, flo, fhi, side = 0.0, s_hi, fa, fb, 0
        best = None
        for _ in range(80):
            s = (lo * fhi - hi * flo) / (fhi - flo) if fhi != flo else 0.5 * (lo + hi)
            if not lo < s < hi:
                s = 0.5 * (lo + hi)
            res = arc.correct(ua + s * ta * arc.s, ta)
            if res is None:
                return best
            u, ev, _ = res
            t = arc.tangent(ev[1], ta)
            trivial = _multipliers(ev[2], self.family.conservative)[1]
            f = _tests(ev[2], trivial, t[-1])[0][which]
            best = (u, ev, t)
            if f == 0.0:
                return best
            if (f > 0) == (fhi > 0):
                step, hi, fhi = hi - s, s, f
                if side == 1:
                    flo *= 0.5
                side = 1
            else:
                step, lo, flo = s - lo, s, f
                if side == -1:
                    fhi *= 0.5
                side = -1
            if min(step, hi - lo) <= LOCATE_TOL:
                return best
        return best

    def run(self, u, ev, t):
        """Continue from the corrected point u (tangent t) until it leaves the interval,
        reaches ``max_points`` or the corrector fails."""
        arc = self.arc
        ds, ds_min, ds_max = self.step, self.step * 1e-4, self.step * 4
        self.record(u, ev, t, "start")
        tests, cpair = _tests(ev[2], self.points[-1]["trivial"], t[-1])
        lo, hi = self.bounds
        try:
            while len(self.points) < self.max_points:
                res = arc.correct(u + ds * t * arc.s, t)
                if res is None:
                    ds *= 0.5
                    if ds < ds_min:
                        self.end = self._why_ended()
                        break
                    continue
                u_new, ev_new, its = res
                t_new = arc.tangent(ev_new[1], t)
                bound = lo if u_new[-1] < lo else hi if u_new[-1] > hi else None
                if bound is not None:  # left the interval: land on its end and stop there
                    last = self._land(u, t, bound)
                    if last is not None:
                        u_new, ev_new, t_new = last
                        self._check(u, t, tests, cpair, u_new, ev_new, t_new)
                        self.record(u_new, ev_new, t_new, "end")
                        self.end = "interval_end"
                    else:
                        self.end = self._why_ended()
                    break
                tests, cpair = self._check(u, t, tests, cpair, u_new, ev_new, t_new)
                self.record(u_new, ev_new, t_new)
                if self._grazes():
                    self.end = "touchdown_height"
                    break
                u, ev, t = u_new, ev_new, t_new
                if its <= 3:
                    ds = min(ds * 1.5, ds_max)
                elif its >= 6:
                    ds *= 0.5
        except KeyboardInterrupt:
            self.end = "interrupted"
        return self

    def _grazes(self):
        """Whether an apex of the last point's orbit lies within ``GRAZE`` of the touchdown
        height: its flight vanishes there, and the map stops being smooth."""
        last = self.points[-1]
        model = self.family.model_at(last["p"])
        if not isinstance(model, SpringMass):  # (a map of the tests, not a runner)
            return False
        heights = [last["y"]] if self.family.period == 1 else \
            orbit(model, last["y"], last["v"], self.family.period)[0]
        return np.nanmin(heights) - model.touchdown_height < GRAZE * model.leg.rest_length

    def _why_ended(self):
        """Why the corrector found no gait beyond the last point: an apex of the orbit at
        the touchdown height (its flight vanishes) or no gait (it falls, or turns away)."""
        return "touchdown_height" if self._grazes() else "no_gait_beyond"

    def _land(self, u, t, bound):
        """The branch's point at p = bound, from u (Newton at fixed parameter)."""
        guess = u + ((bound - u[-1]) / (t[-1] * self.arc.s[-1])) * t * self.arc.s
        guess[-1] = bound
        e_p = np.zeros_like(t)
        e_p[-1] = 1.0
        res = self.arc.correct(guess, e_p)
        if res is None:
            return None
        u_new, ev_new, _ = res
        return u_new, ev_new, self.arc.tangent(ev_new[1], t)

    def _check(self, u, t, tests, cpair, u_new, ev_new, t_new):
        """Test functions at the new point; locate and record every sign change."""
        trivial = _multipliers(ev_new[2], self.family.conservative)[1]
        new_tests, new_cpair = _tests(ev_new[2], trivial, t_new[-1])
        s_hi = float(t @ ((u_new - u) / self.arc.s))
        for which, kind in enumerate(KINDS):
            if which == 2 and not (cpair and new_cpair):
                continue  # |μ1 μ2| through 1 with real multipliers is no bifurcation
            if (tests[which] > 0) != (new_tests[which] > 0) and s_hi > 0:
                found = self.locate(u, t, s_hi, which, tests[which], new_tests[which])
                if found is None:
                    continue
                ub, evb, tb = found
                if not _is_bifurcation(kind, evb[2], trivial):
                    continue  # e.g. a multiplier through infinity near a grazing gait
                self.record(ub, evb, tb, kind)
                self.bifurcations.append(Bifurcation(kind, self.family.parameter,
                                                     float(ub[-1]), self.gait_at(ub, evb)))
        return new_tests, new_cpair


def orbit(model, y, v, period):
    """The apex heights and speeds of the ``period`` steps from (y, v)."""
    rows, aux = pack_models([model])
    ys, vs = [y], [v]
    for _ in range(period - 1):
        py, pv = period_map_rows(rows, aux, [ys[-1]], [vs[-1]], 1)
        ys.append(float(py[0]))
        vs.append(float(pv[0]))
    return np.array(ys), np.array(vs)


def _check_start(gait, model, parameter, stop):
    if not isinstance(gait, Gait):
        raise ValueError(f"gait must be a leglab.Gait (from find_gait); got {gait!r}")
    if not gait.converged:
        raise ValueError(f"gait must be converged to continue it; its status is {gait.status!r}")
    if not isinstance(model, SpringMass):
        raise ValueError(f"model must be a leglab.SpringMass; got {model!r}")
    if gait.model != model:
        raise ValueError("gait belongs to another model: find it with find_gait(model, ...) for this "
                         f"runner, or continue it on its own (gait.model = {gait.model!r})")
    if not isinstance(parameter, str):
        raise ValueError(f"parameter must be a parameter name (str); got {parameter!r}")
    names = [n for n in PARAMETERS if n != "apex_height"]
    if parameter not in names or parameter in ("energy", "speed") and not model.conservative:
        if parameter in ("energy", "speed"):
            raise ValueError(f"parameter {parameter!r} applies to conservative runners only: the "
                             f"gaits of this runner have their own energy ({model.nonconservative_reason})")
        check_names([parameter], model, "continuation parameter")
        raise ValueError(f"unknown continuation parameter {parameter!r}")
    check_names([parameter], model, "continuation parameter")
    if parameter in ("damping", "liftoff_length") and model.conservative:
        raise ValueError(f"a conservative runner leaves its family of gaits when {parameter} "
                         "moves off its conservative value; start from a non-conservative gait "
                         "(find_gait of the damped or pre-compressed runner)")
    stop = float(check_finite("stop", stop, scalar=True))
    start = (float(model.energy(gait.apex_height, gait.speed)) if parameter == "energy"
             else gait.speed if parameter == "speed" else float(current_value(model, parameter)))
    if stop == start:
        raise ValueError(f"stop must differ from the gait's {parameter} = {start:.6g}")
    if parameter in ("energy", "speed"):
        if stop <= 0:
            raise ValueError(f"stop must be > 0 for {parameter}; got {stop:.6g}")
    else:
        try:
            with_parameter(model, parameter, stop)
        except ValueError as err:
            raise ValueError(f"stop = {stop:.6g} is outside the valid range of {parameter}: "
                             f"{err}") from None
    return start, stop


def continue_gait(gait: Gait, model: SpringMass, parameter: str, stop: float, *,
                  step: float = 0.02, max_points: int = 200,
                  switch_period_doubling: bool = True, turn_folds: bool | None = None) -> Branch:
    """Follow a gait along one model parameter by pseudo-arclength continuation.

    Parameters
    ----------
    gait : Gait
        A converged gait of ``model`` (from :func:`leglab.find_gait`).  A controlled
        hopper's gait (:class:`~leglab.control.HopperGait`) is followed by
        :func:`leglab.control.gait.continue_hopper_gait`, which this calls, and ``model``
        is not used (the gait holds its hopper).
    model : SpringMass
        The runner the gait belongs to.
    parameter : str
        Any model parameter (``angle_of_attack``, ``k10``, ``stiffness``,
        ``spring_stiffness``, ``preload``, ``nu2``, ``d14``, ``damping``,
        ``touchdown_length``, ``liftoff_length``, ``retraction_speed``, ``mass``, ...), or
        for a conservative runner ``energy`` or ``speed``.  A conservative runner's gaits
        keep the start gait's energy while another parameter moves.
    stop : float
        The parameter value to continue to (SI units, radians).  The branch ends there,
        after ``max_points`` points, or where the gait ceases to exist (the runner falls,
        or the parameter leaves its valid range); through a fold it turns back.
    step : float
        First arclength step, as a fraction of |stop - start| (adapted as it goes).
    max_points : int
        Points per branch (the period-2 branch has its own).
    switch_period_doubling : bool
        At the first period doubling, also follow the period-2 branch born there.
    turn_folds : bool, optional
        For a controlled hopper's gait: follow its branch through folds (pseudo-arclength;
        by default a fold ends a hopper's branch).  A runner's branch always turns its
        folds (``turn_folds=False`` is refused for it).

    Returns
    -------
    Branch
        ``branch.points``: a Dataset along ``point`` with the parameter, ``apex_height``,
        ``speed``, ``energy``, ``period``, ``segment``, multipliers, ``stable`` and
        ``label``; ``branch.bifurcations``: the located folds, period doublings and
        Neimark-Sacker points.  Stopped with Ctrl-C, it returns what it has (with an
        :class:`~leglab.InterruptedSweepWarning`).

    Examples
    --------
    >>> import numpy as np, leglab
    >>> slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> energy = float(slip.energy(1.0, 5.0))
    >>> gait = leglab.find_gait(slip, 0.97, float(slip.speed_at(0.97, energy)))
    >>> branch = leglab.continue_gait(gait, slip, "angle_of_attack", np.radians(75),
    ...                               switch_period_doubling=False)
    >>> [(b.kind, round(float(np.degrees(b.value)), 3)) for b in branch.bifurcations]
    [('period_doubling', 68.854)]
    """
    follow = implementation("continue_gait", gait)  # (a controlled hopper's gait, say)
    if follow is not None:
        return follow(gait, model, parameter, stop, step=step, max_points=max_points,
                      turn_folds=turn_folds)
    if turn_folds is not None and not turn_folds:
        raise ValueError("turn_folds=False applies to a controlled hopper's gait; a runner's "
                         "branch is followed by pseudo-arclength and always turns its folds")
    start, stop = _check_start(gait, model, parameter, stop)
    for name, value, low in (("max_points", max_points, 2),):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    step = float(check_positive("step", step, scalar=True))
    if not 0 < step <= 0.5:
        raise ValueError(f"step must be in (0, 0.5] (a fraction of |stop - start|); got {step:.6g}")
    energy = float(model.energy(gait.apex_height, gait.speed))
    bounds = (min(start, stop), max(start, stop))
    fam = _Family(model, parameter, gait.period, energy, abs(stop - start), gait.speed)
    u0 = fam.u_of(gait.apex_height, gait.speed, start)
    ev0 = fam.evaluate(u0)
    if ev0 is None:
        raise ValueError(f"the gait's period map at {parameter} = {start:.6g} is not defined "
                         "at its differences (too close to the touchdown height or a fall)")
    arc = _arc(fam)
    t0 = arc.tangent(ev0[1])
    if t0[-1] * (stop - start) < 0:
        t0 = -t0
    tracers = [_Tracer(fam, arc, bounds, max_points, step).run(u0, ev0, t0)]
    interrupted = tracers[0].end == "interrupted"
    pd = next((b for b in tracers[0].bifurcations if b.kind == "period_doubling"), None)
    if switch_period_doubling and pd is not None and not interrupted:
        try:
            second = _switch(tracers[0], pd, bounds, step, max_points)
        except KeyboardInterrupt:
            second, interrupted = None, True
        if second is not None:
            tracers.append(second)
            interrupted = interrupted or second.end == "interrupted"
    if interrupted:
        warnings.warn(f"continuation interrupted after {sum(len(t.points) for t in tracers)} "
                      "points: returning the branch so far", InterruptedSweepWarning, stacklevel=2)
    return _branch(model, parameter, energy, tracers)


def _arc(fam):
    """The arclength's scales: lengths by the rest length, speeds by the start speed, the
    parameter by the continuation's span."""
    L0 = fam.base.leg.rest_length
    if fam.conservative:
        return _Arc(fam, [L0, fam.scale_p], [L0], RESIDUAL_TOL)
    return _Arc(fam, [L0, fam.speed_scale, fam.scale_p], [L0, fam.speed_scale], RESIDUAL_TOL)


def _switch(parent, pd, bounds, step, max_points):
    """The period-2 branch born at a period doubling: from the doubling point, a corrector
    across the period-1 branch along the -1 eigenvector (the parameter held), then followed
    away from the doubling point."""
    fam1 = parent.family
    point = next(p for p in parent.points if p["label"] == "period_doubling")
    u_pd = point["u"]
    fam = _Family(fam1.base, fam1.parameter, 2 * fam1.period, fam1.energy, fam1.scale_p,
                  fam1.speed_scale)
    arc = _arc(fam)
    if fam.conservative:  # one unknown: the apex height along the energy level
        e = np.array([1.0, 0.0])
    else:
        w, vecs = np.linalg.eig(point["J"])
        e = np.append(np.real(vecs[:, int(np.argmin(np.abs(w + 1.0)))]), 0.0)
    e = e / arc.s
    e /= np.linalg.norm(e)
    for eps in (1e-3, 3e-3, 1e-2, 3e-2):
        res = arc.correct(u_pd + eps * e * arc.s, e)
        if res is None:
            continue
        u, ev, _ = res
        one = fam1.evaluate(u)
        if one is not None and np.max(np.abs(one[0])) < 1e-8:
            continue  # fell back onto the period-1 branch
        t = arc.tangent(ev[1])
        if t @ ((u - u_pd) / arc.s) < 0:
            t = -t
        return _Tracer(fam, arc, bounds, max_points, step).run(u, ev, t)
    return None


def _branch(model, parameter, energy, tracers) -> Branch:
    rows = []
    for seg, tr in enumerate(tracers):
        order = sorted(range(len(tr.points)), key=lambda i: i)  # in arclength order
        for i in order:
            rows.append((seg, tr.family.period, tr.points[i], tr.end))
    n = len(rows)
    mu = np.array([r[2]["mu"] for r in rows]).reshape(n, 2)
    triv = np.array([r[2]["trivial"] for r in rows]).reshape(n, 2)
    nontriv = np.where(triv, 0.0, np.abs(mu))
    p = PARAMETERS[parameter]
    width = max(tr.family.period for tr in tracers)
    orbits = np.full((n, width), np.nan)
    for i, (seg, period, point, _) in enumerate(rows):
        if period == 1:
            orbits[i, 0] = point["y"]
        else:
            orbits[i, :period] = orbit(tracers[seg].family.model_at(point["p"]), point["y"],
                                       point["v"], period)[0]
    ds = xr.Dataset(
        {parameter: ("point", [r[2]["p"] for r in rows], {"units": p.units, "long_name": p.long_name}),
         "apex_height": ("point", [r[2]["y"] for r in rows], {"units": "m", "long_name": "apex height y*"}),
         "speed": ("point", [r[2]["v"] for r in rows], {"units": "m/s", "long_name": "apex speed vx*"}),
         "energy": ("point", [float(_energy(tracers[r[0]].family, r[2])) for r in rows],
                    {"units": "J", "long_name": "system energy E"}),
         "period": ("point", np.array([r[1] for r in rows], np.int16), {"long_name": "steps per period"}),
         "segment": ("point", np.array([r[0] for r in rows], np.int16),
                     {"long_name": "branch segment (0: the start gait's; 1: the period-2 branch)"}),
         "orbit_apex_height": (("point", "step"), orbits,
                               {"units": "m", "long_name": "apex heights of the period's steps"}),
         "multiplier_real": (("point", "multiplier"), mu.real,
                             {"units": "1", "long_name": "Floquet multiplier, real part"}),
         "multiplier_imag": (("point", "multiplier"), mu.imag,
                             {"units": "1", "long_name": "Floquet multiplier, imaginary part"}),
         "trivial": (("point", "multiplier"), triv.astype(np.int8),
                     {"long_name": "1 where the multiplier is the energy direction's trivial 1"}),
         "multiplier_error": ("point", [r[2]["err"] for r in rows],
                              {"units": "1", "long_name": "estimated error of the multipliers"}),
         "residual": ("point", [r[2]["residual"] for r in rows], {"units": "m"}),
         "stable": ("point", np.all(nontriv < 1.0, axis=1).astype(np.int8),
                    {"long_name": "1: all non-trivial multipliers inside the unit circle"}),
         "label": ("point", np.array([r[2]["label"] for r in rows], dtype=str))},
        coords={"point": np.arange(n)},
        attrs={"parameter": parameter, "parameter_units": p.units, "kind": "gait branch",
               "conservative": int(model.conservative),
               "held_energy": energy if model.conservative and parameter not in ("energy", "speed")
               else np.nan,
               "ends": ", ".join(f"segment {i}: {tr.end}" for i, tr in enumerate(tracers)),
               "model": repr(model)})
    bifs = tuple(b for tr in tracers for b in tr.bifurcations)
    return Branch(ds, bifs)


def _energy(fam, point):
    m = fam.model_at(point["p"])
    return m.energy(point["y"], point["v"]) if m is not None else np.nan


# --- two-parameter continuation: stability boundaries ----------------------------------

#: relative step of the differences of the bifurcation test function
TEST_STEP = 1e-4
#: the test function is converged below this (its Richardson noise is ~1e-9)
TEST_TOL = 1e-8


class _Codim1:
    """A bifurcation curve in two parameters (a, b): unknowns u = (x..., a, b), equations
    H = (G(x; a, b), φ(x; a, b)) with φ the bifurcation's test function: the fold's
    det(G_x), the period doubling's det(J + I) (1 + λ for a conservative runner), the
    Neimark-Sacker point's det J - 1."""

    def __init__(self, model, names, kind, period, energy, scales, speed_scale):
        self.base, self.names, self.kind, self.period = model, names, kind, period
        self.energy, self.scales, self.speed_scale = energy, scales, speed_scale
        self.conservative = model.conservative
        self.n = 1 if self.conservative else 2
        _, self.aux = pack_models([model])
        self._models = {}

    def model_at(self, a, b):
        key = (float(a), float(b))
        return _cached(self._models, key, lambda: with_parameter(
            with_parameter(self.base, self.names[0], key[0]), self.names[1], key[1]))

    def _state(self, model, x):
        if self.conservative:
            return float(x[0]), float(model.speed_at(float(x[0]), self.energy))
        return float(x[0]), float(x[1])

    def _phi(self, J, model, v):
        if self.conservative:
            lam = J[0, 0] - J[0, 1] * model.gravity / v
            return lam - 1.0 if self.kind == "fold" else lam + 1.0
        if self.kind == "fold":
            return float(np.linalg.det(J - np.eye(2)))
        if self.kind == "period_doubling":
            return float(np.linalg.det(J + np.eye(2)))
        return float(np.linalg.det(J)) - 1.0

    def evaluate(self, u):
        n = self.n
        steps = np.empty(n + 2)
        steps[:n] = TEST_STEP * np.array([self.base.leg.rest_length, self.speed_scale][:n])
        steps[n:] = TEST_STEP * np.asarray(self.scales)
        points = [u] + [u + s * h * e for i, h in enumerate(steps)
                        for s, e in ((1.0, np.eye(n + 2)[i]), (-1.0, np.eye(n + 2)[i]))]
        rows, ys, vs, meta = [], [], [], []
        for w in points:
            m = self.model_at(w[n], w[n + 1])
            if m is None:
                return None
            y, v = self._state(m, w[:n])
            if not _apex_ok(m, y, v):
                return None
            rows.append(m._engine_row())
            ys.append(y)
            vs.append(v)
            meta.append((m, y, v))
        rtols = [FIXED_POINT_RTOL] * len(points) + [LOOSER * FIXED_POINT_RTOL]  # + J's error
        py, pv, Js = period_map_jacobians(np.stack(rows + rows[:1]), self.aux, ys + ys[:1],
                                          vs + vs[:1], self.period, rtols)
        if not (np.all(np.isfinite(py)) and np.all(np.isfinite(Js))):
            return None
        G = np.empty((len(points), n))
        phi = np.empty(len(points))
        for k, (m, y, v) in enumerate(meta):
            G[k] = [py[k] - y] if self.conservative else [py[k] - y, pv[k] - v]
            phi[k] = self._phi(Js[k], m, v)
        J0, err0, y0, v0 = Js[0], float(np.max(np.abs(Js[-1] - Js[0]))), meta[0][1], meta[0][2]
        DH = np.empty((n + 1, n + 2))
        for i, h in enumerate(steps):
            DH[:n, i] = (G[1 + 2 * i] - G[2 + 2 * i]) / (2 * h)
            DH[n, i] = (phi[1 + 2 * i] - phi[2 + 2 * i]) / (2 * h)
        return np.append(G[0], phi[0]), DH, J0, err0, y0, v0


def _trace_curve(problem, u0, bounds, step, max_points):
    """Pseudo-arclength continuation of a bifurcation curve both ways from u0, inside the
    parameter box; the points in order along the curve."""
    n = problem.n
    L0 = problem.base.leg.rest_length
    arc = _Arc(problem, [L0, problem.speed_scale][:n] + list(problem.scales),
               [L0, problem.speed_scale][:n] + [1.0], np.array([RESIDUAL_TOL] * n + [TEST_TOL]))
    res = arc.correct(u0, _seed_direction(problem, u0, arc))
    if res is None:
        return None
    u0, ev0, _ = res
    t0 = arc.tangent(ev0[1])
    halves = []
    for sign in (1.0, -1.0):
        u, t, ds = u0, sign * t0, step
        pts = []
        while len(pts) < max_points // 2:
            res = arc.correct(u + ds * t * arc.s, t)
            if res is None:
                ds *= 0.5
                if ds < step * 1e-3:
                    break
                continue
            u_new, ev_new, its = res
            out = [(u_new[n + j] - lo) / (hi - lo) for j, (lo, hi) in enumerate(bounds)]
            if min(out) < 0 or max(out) > 1:  # left the box: clip the last segment to it
                f = 1.0
                for j, (lo, hi) in enumerate(bounds):
                    for edge in (lo, hi):
                        d = u_new[n + j] - u[n + j]
                        if d != 0 and 0 <= (edge - u[n + j]) / d < f:
                            f = (edge - u[n + j]) / d
                pts.append((u + f * (u_new - u), ev_new))
                break
            t = arc.tangent(ev_new[1], t)
            pts.append((u_new, ev_new))
            u = u_new
            ds = min(ds * 1.5, 4 * step) if its <= 3 else ds * 0.5 if its >= 6 else ds
        halves.append(pts)
    return halves[1][::-1] + [(u0, ev0)] + halves[0]


def _seed_direction(problem, u0, arc):
    """A corrector direction for the seed: along the second parameter."""
    t = np.zeros(problem.n + 2)
    t[-1] = 1.0
    return t


def stability_boundary(model: SpringMass, sweep: dict, *, apex_height: float | None = None,
                       speed: float | None = None, energy: float | None = None,
                       step: float = 0.02, max_points: int = 400) -> xr.Dataset:
    """The fold, period-doubling (and Neimark-Sacker) curves of a runner's gaits in a
    two-parameter plane, by two-parameter continuation of the bifurcation points.

    The runner's own gait (found from ``apex_height``/``speed``, or for a conservative
    runner at ``energy``) is continued along both parameters across the box; every
    bifurcation on those branches seeds a curve, which is then followed by pseudo-
    arclength continuation of (G, φ) = 0 until it leaves the box.  For a conservative
    runner the curves are at fixed energy, like ``stability_map(method="apex_map")``.

    Parameters
    ----------
    model : SpringMass
        The runner; its values of the two parameters must lie inside the box.
    sweep : dict
        ``{x_name: (low, high), y_name: (low, high)}``: two model parameters (SI, radians).
    apex_height, speed, energy : float, optional
        The start gait's guess: for a conservative runner its energy (``energy``, or from
        ``apex_height`` (default: the rest length) and ``speed``), where the stable gait of
        :func:`leglab.fixed_points` is taken; otherwise a guess for :func:`leglab.find_gait`.
    step : float
        Arclength step as a fraction of the box.
    max_points : int
        Points per curve.

    Returns
    -------
    xarray.Dataset
        Dims ``curve`` and ``point`` (curves padded with NaN): the two parameters,
        ``apex_height``, ``speed`` and each curve's ``kind``; attrs ``x``, ``y``.
        Overlay on a map with :func:`leglab.plot.boundary_overlay`.
    """
    import time

    from .fixed_points import fixed_points

    t_start = time.perf_counter()
    if not isinstance(model, SpringMass):
        raise ValueError(f"model must be a leglab.SpringMass; got {model!r}")
    if not isinstance(sweep, dict) or len(sweep) != 2:
        raise ValueError(f"sweep must be a dict of two parameter ranges; got {sweep!r}")
    names = list(sweep)
    check_names(names, model, "boundary parameter")
    bounds = []
    for name in names:
        if PARAMETERS[name].kind == "start":
            raise ValueError(f"boundary parameters must be model parameters; {name!r} is a start "
                             "value (a conservative runner's curves are at fixed energy)")
        if name in ("damping", "liftoff_length") and model.conservative:
            raise ValueError(f"{name} moves a conservative runner off its family of gaits; start "
                             "from a non-conservative runner")
        lo, hi = (float(v) for v in check_finite(name, np.asarray(sweep[name], dtype=float)))
        if not lo < hi:
            raise ValueError(f"{name} must be a range (low, high) with low < high; got {sweep[name]!r}")
        for edge in (lo, hi):
            try:
                with_parameter(model, name, edge)
            except ValueError as err:
                raise ValueError(f"{name} = {edge:.6g} is outside its valid range: {err}") from None
        here = float(current_value(model, name))
        if not lo <= here <= hi:
            raise ValueError(f"the runner's {name} = {here:.6g} must lie inside the range "
                             f"[{lo:.6g}, {hi:.6g}]: its gait starts the curves")
        bounds.append((lo, hi))
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) or max_points < 4:
        raise ValueError(f"max_points must be an integer >= 4; got {max_points!r}")
    check_positive("step", step, scalar=True)
    for name, value, unit in (("apex_height", apex_height, "m"), ("speed", speed, "m/s"),
                              ("energy", energy, "J")):
        if value is not None:
            check_positive(name, value, unit, scalar=True)
    # the start gaits
    if model.conservative:
        if energy is None:
            if speed is None:
                raise ValueError("give energy (J), or speed (m/s) with apex_height (default: L0)")
            energy = float(model.energy(model.leg.rest_length if apex_height is None
                                        else apex_height, speed))
        starts = [find_gait(model, p.apex_height, p.speed) for p in fixed_points(model, energy)]
    else:
        if apex_height is None or speed is None:
            raise ValueError("a non-conservative runner needs apex_height and speed: a guess "
                             "for its gait")
        starts = [find_gait(model, apex_height, speed)]
        energy = float(model.energy(apex_height, speed))
    starts = [g for g in starts if g.converged]
    if not starts:
        raise ValueError("no gait of the runner was found to start the curves from")
    seeds = []
    for gait in starts:
        for name, (lo, hi) in zip(names, bounds):
            here = float(current_value(model, name))
            for stop in (lo, hi):
                if stop == here:
                    continue
                branch = continue_gait(gait, model, name, stop, step=step, max_points=max_points,
                                       switch_period_doubling=False)
                seeds += [(b, name) for b in branch.bifurcations]
    scales = [hi - lo for lo, hi in bounds]
    curves = []
    for bif, name in seeds:
        values = [float(current_value(model, n)) for n in names]
        values[names.index(name)] = bif.value
        u0 = np.array(([bif.gait.apex_height] if model.conservative
                       else [bif.gait.apex_height, bif.gait.speed]) + values)
        if any(c[0] == bif.kind and _near(c[1], u0, scales) for c in curves):
            continue  # already traced from another seed
        problem = _Codim1(model, names, bif.kind, 1, energy, scales, bif.gait.speed)
        pts = _trace_curve(problem, u0, bounds, step, max_points)
        if pts:
            curves.append((bif.kind, np.array([p[0] for p in pts]),
                           np.array([[p[1][4], p[1][5]] for p in pts])))
    width = max((len(c[1]) for c in curves), default=0)
    n = 1 if model.conservative else 2
    data = {name: np.full((len(curves), width), np.nan) for name in names}
    data["apex_height"] = np.full((len(curves), width), np.nan)
    data["speed"] = np.full((len(curves), width), np.nan)
    for c, (kind, u, yv) in enumerate(curves):
        for j, name in enumerate(names):
            data[name][c, :len(u)] = u[:, n + j]
        data["apex_height"][c, :len(u)] = yv[:, 0]
        data["speed"][c, :len(u)] = yv[:, 1]
    ds = xr.Dataset(
        {k: (("curve", "point"), v, {"units": PARAMETERS[k].units, "long_name": PARAMETERS[k].long_name})
         for k, v in data.items()},
        coords={"curve": np.arange(len(curves)), "point": np.arange(width)},
        attrs={"x": names[0], "y": names[1], "kind_of_result": "stability boundary",
               "held_energy": energy if model.conservative else np.nan,
               "seconds": time.perf_counter() - t_start, "model": repr(model)})
    ds["kind"] = ("curve", np.array([c[0] for c in curves], dtype=str))
    return ds


def _near(points, u, scales):
    d = (points[:, -2:] - u[-2:]) / np.asarray(scales)
    return bool(np.min(np.max(np.abs(d), axis=1)) < 0.02)
