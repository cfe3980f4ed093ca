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

from .._validate import check_finite, check_integer, check_positive
from ..runner import SpringMass, pack_models
from .._warnings import InterruptedSweepWarning
from ..model import check_model, implementation, parameter_value, register
from ..parameters import PARAMETERS, build_leg, check_names, current_value
from ._gait_kernel import LOOSER
from .fixed_points import FIXED_POINT_RTOL
from .gaits import (DENSE_LIMIT, GENERIC_RESIDUAL_TOL, RESIDUAL_TOL, SECTION_DIFFERENCE_STEP, Gait,
                    find_gait, leading_multipliers, period_map_jacobians, period_map_rows)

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

    def __getattr__(self, name):
        # the Dataset's variables and attributes read through (``branch.speed``,
        # ``branch.attrs["end"]``), as before branches were objects
        if name.startswith("_") or name in ("points", "bifurcations"):
            raise AttributeError(name)
        try:
            return getattr(self.points, name)
        except AttributeError:
            raise AttributeError(f"'Branch' object has no attribute {name!r} (nor has its "
                                 "points Dataset)") from None

    def __getitem__(self, name):
        return self.points[name]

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


@dataclass(eq=False)
class _Eval:
    """A family's equations at one point u: the residual ``H``, its Jacobian in u (``DH``,
    dense; None where the family gives only its products, ``apply(z) = DH @ z``), the period
    map's Jacobian in the state (``J``; or its products ``jx``), ``J``'s estimated error, and
    the full section state there."""

    H: np.ndarray
    DH: np.ndarray | None
    J: np.ndarray | None
    err: float
    state: np.ndarray
    apply: object = None
    jx: object = None
    spectrum: tuple | None = None
    context: tuple | None = None  # (the model there, x): for the error estimate


class _Undefined(Exception):
    """The section map is not defined at a point a product of the Jacobian needed."""


class _Family:
    """G(x, p) = 0 for one passive runner's family, in unscaled variables u = (x..., p),
    with the apex map's exact Jacobian (variational equations)."""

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
        L0 = model.leg.rest_length
        if self.conservative:
            self.u_scale, self.h_scale = [L0, scale_p], [L0]
        else:
            self.u_scale, self.h_scale = [L0, speed_scale, scale_p], [L0, speed_scale]
        self.tol, self.residual_units = RESIDUAL_TOL, "m"

    def doubled(self):
        return _Family(self.base, self.parameter, 2 * self.period, self.energy, self.scale_p,
                       self.speed_scale)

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

    def start(self, gait, p):
        return self.u_of(gait.apex_height, gait.speed, p)

    def evaluate(self, u):
        """The equations at u, or None where the map is not defined there.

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
        return _Eval(G, DG, J, err, np.array([y, v]))

    def multipliers(self, ev):
        return _dense_spectrum(ev, self.conservative)

    def error(self, ev):
        return ev.err

    def gait(self, u, ev):
        mu, trivial = self.multipliers(ev)
        y, v = ev.state
        return Gait(self.model_at(float(u[-1])), float(y), float(v), self.period, mu, trivial,
                    ev.err, float(np.max(np.abs(ev.H))), 0, "converged")

    def ends(self, point):
        """Why a branch ends at this point: an apex of its orbit within ``GRAZE`` of the
        touchdown height (its flight vanishes there, and the map stops being smooth)."""
        model = self.model_at(point["p"])
        y, v = point["state"]
        heights = [y] if self.period == 1 else orbit(model, y, v, self.period)[0]
        if np.nanmin(heights) - model.touchdown_height < GRAZE * model.leg.rest_length:
            return "touchdown_height"
        return None

    def flip(self, point):
        """The direction in u (the parameter held) along which a period-2 branch leaves a
        period doubling: the -1 eigenvector."""
        if self.conservative:  # one unknown: the apex height along the energy level
            return np.array([1.0, 0.0])
        w, vecs = np.linalg.eig(point["ev"].J)
        return np.append(np.real(vecs[:, int(np.argmin(np.abs(w + 1.0)))]), 0.0)

    def observables(self, point):
        model = self.model_at(point["p"])
        y, v = point["state"]
        energy = model.energy(y, v) if model is not None else np.nan
        return {"apex_height": (y, {"units": "m", "long_name": "apex height y*"}),
                "speed": (v, {"units": "m/s", "long_name": "apex speed vx*"}),
                "energy": (float(energy), {"units": "J", "long_name": "system energy E"})}

    def orbit(self, point):
        y, v = point["state"]
        heights = [y] if self.period == 1 else orbit(self.model_at(point["p"]), y, v, self.period)[0]
        return "orbit_apex_height", np.asarray(heights), \
            {"units": "m", "long_name": "apex heights of the period's steps"}


#: GMRES's relative residual for the applied Jacobian's systems, where the differences' noise
#: lets it get there (a map noise of 1e-12 over a step of 1e-6: about 1e-6 of a product; the
#: hopper's closed loop, 1e-10: about 1e-4, where GMRES stops at its iteration limit); Newton's
#: outer iterations converge on the inexact solves
GMRES_RTOL = 1e-7
#: a section with up to this many coordinates has a variable for each in a branch (more:
#: one ``state`` variable along ``coordinate``)
NAMED_COORDINATES = 8


class _SectionFamily:
    """G = 0 for any :class:`leglab.Model` whose section is its state, through its section map
    alone.

    Unknowns u = (x, p) with x the section state; G = P^k(x) - x.  A conservative model's
    gaits lie on an energy level, which makes the system singular (P - I has the energy's
    left null vector ∇E); it is unfolded (Muñoz-Almaraz et al. 2003): u = (x, β, p) and
    G = (P^k(x) - x + β ∇E(x), E(x) - E₀), square and regular, with β = 0 on the gaits.  The
    state columns of DG are central differences of the section map (formed for up to
    ``DENSE_LIMIT`` coordinates, applied along each direction above that), the parameter
    column central differences in the parameter (``model.replace``).
    """

    def __init__(self, model, parameter, period, level, scale_p, x_scale, count=12):
        self.base, self.parameter, self.period = model, parameter, period
        self.level, self.scale_p, self.count = level, scale_p, count
        self.x_scale = np.asarray(x_scale, float)
        self.conservative = bool(model.conservative)
        self.mode = "energy" if parameter == "energy" else "model"
        self.d = len(model.section)
        self.n = self.d + (1 if self.conservative else 0)
        self.dense = self.d <= DENSE_LIMIT
        #: a located bifurcation's multiplier lies this close to its target: ARPACK's and the
        #: applied differences' noise is larger than a formed Jacobian's
        self.located_tol = 1e-4 if self.dense else 1e-3
        self.h = SECTION_DIFFERENCE_STEP * self.x_scale
        self.u_scale = list(self.x_scale) + ([1.0] if self.conservative else []) + [scale_p]
        self.h_scale = list(self.x_scale) + ([abs(level) or 1.0] if self.conservative else [])
        self.tol = GENERIC_RESIDUAL_TOL
        units = {q.unit for q in model.section}
        self.residual_units = units.pop() if len(units) == 1 else ""
        self._models = {}

    def doubled(self):
        return _SectionFamily(self.base, self.parameter, 2 * self.period, self.level,
                              self.scale_p, self.x_scale, self.count)

    def model_at(self, p):
        if self.mode != "model":
            return self.base
        key = float(p)
        return _cached(self._models, key, lambda: self.base.replace(**{self.parameter: key}))

    def start(self, gait, p):
        x = gait.coordinates if gait.coordinates is not None else [gait.apex_height, gait.speed]
        return np.concatenate([x, [0.0] if self.conservative else [], [p]]).astype(float)

    def _map(self, model, points):
        """P^k of the rows of ``points``; None where any of them falls."""
        P = model.section_map(np.atleast_2d(points), steps=self.period).states
        return P if np.all(np.isfinite(P)) else None

    def _energy(self, model, x):
        return float(model.energy(*x))

    def _gradient(self, model, x):
        grad = np.empty(self.d)
        for i in range(self.d):
            up, down = x.copy(), x.copy()
            up[i] += self.h[i]
            down[i] -= self.h[i]
            grad[i] = (self._energy(model, up) - self._energy(model, down)) / (2.0 * self.h[i])
        return grad

    def evaluate(self, u):
        d = self.d
        x, p = np.array(u[:d], float), float(u[-1])
        beta = float(u[d]) if self.conservative else 0.0
        model = self.model_at(p)
        if model is None or not np.all(np.isfinite(x)):
            return None
        points = [x]
        if self.dense:
            eye = np.diag(self.h)
            points = np.vstack([x, x + eye, x - eye])
        P = self._map(model, points)
        if P is None:
            return None
        Px = P[0]
        if self.mode == "model":  # central differences, one-sided at a range's end
            hp = PARAMETER_STEP * max(abs(p), self.scale_p)
            sides = [(p + hp, self.model_at(p + hp)), (p - hp, self.model_at(p - hp))]
            if sides[0][1] is None and sides[1][1] is None:
                return None
            sides = [s if s[1] is not None else (p, model) for s in sides]
            maps = [self._map(m, x) for _, m in sides]
            if maps[0] is None or maps[1] is None:
                return None
            hp = sides[0][0] - sides[1][0]
            Pp = (maps[0][0] - maps[1][0]) / hp
            Ep = ((self._energy(sides[0][1], x) - self._energy(sides[1][1], x)) / hp
                  if self.conservative else 0.0)
        else:
            Pp, Ep = np.zeros(d), -1.0
        H = Px - x
        g = None
        if self.conservative:
            g = self._gradient(model, x)
            level = p if self.mode == "energy" else self.level
            H = np.append(H + beta * g, self._energy(model, x) - level)
        if self.dense:
            J = ((P[1:d + 1] - P[d + 1:]) / (2.0 * self.h[:, None])).T
            DH = np.zeros((self.n, self.n + 1))
            DH[:d, :d] = J - np.eye(d)
            DH[:d, -1] = Pp
            if self.conservative:
                DH[:d, d], DH[d, :d], DH[d, -1] = g, g, Ep
            return _Eval(H, DH, J, math.nan, x, context=(model, x))

        def jx(z):
            z = np.ravel(z)
            size = float(np.linalg.norm(z / self.x_scale))
            if size == 0.0:
                return np.zeros(d)
            h = SECTION_DIFFERENCE_STEP / size
            both = model.section_map(np.vstack([x + h * z, x - h * z]), steps=self.period).states
            plus, minus = (row if np.all(np.isfinite(row)) else None for row in both)
            if plus is None and minus is None:
                raise _Undefined
            if plus is None or minus is None:  # (one-sided next to a fall)
                return (plus - Px) / h if minus is None else (Px - minus) / h
            return (plus - minus) / (2.0 * h)

        def apply(z):
            z = np.ravel(z)
            out = jx(z[:d]) - z[:d] + Pp * z[-1]
            if not self.conservative:
                return out
            return np.append(out + g * z[d], g @ z[:d] + Ep * z[-1])

        return _Eval(H, None, None, math.nan, x, apply=apply, jx=jx)

    def multipliers(self, ev):
        if self.dense:
            return _dense_spectrum(ev, self.conservative)
        if ev.spectrum is None:
            ev.spectrum = _leading(ev.jx, self.d, self.count, self.conservative)
        return ev.spectrum

    def error(self, ev):
        """The multipliers' change at twice the difference step (dense families; NaN for
        applied ones, whose ARPACK tolerance is 1e-8)."""
        if not self.dense or ev.context is None:
            return math.nan
        if math.isnan(ev.err):
            model, x = ev.context
            d = self.d
            eye = np.diag(2.0 * self.h)
            P = self._map(model, np.vstack([x + eye, x - eye]))
            if P is None:
                ev.err = math.inf
            else:
                other = np.linalg.eigvals(((P[:d] - P[d:]) / (4.0 * self.h[:, None])).T)
                ev.err = float(max(np.min(np.abs(other - m)) for m in self.multipliers(ev)[0]))
        return ev.err

    def gait(self, u, ev):
        mu, trivial = self.multipliers(ev)
        model = self.model_at(float(u[-1]))
        seen = _observed(model, ev.state)
        return Gait(model, seen.get("apex_height", math.nan), seen.get("speed", math.nan),
                    self.period, mu, trivial, self.error(ev), float(np.max(np.abs(ev.H))), 0,
                    "converged", coordinates=ev.state.copy())

    def ends(self, point):
        return None

    def flip(self, point):
        ev = point["ev"]
        if self.dense:
            w, vecs = np.linalg.eig(ev.J)
            e = np.real(vecs[:, int(np.argmin(np.abs(w + 1.0)))])
        else:
            e = _leading(ev.jx, self.d, self.count, False, vectors=True)
        return np.concatenate([e, [0.0] if self.conservative else [], [0.0]])

    def observables(self, point):
        model = self.model_at(point["p"])
        x = point["state"]
        if hasattr(model, "observables"):
            return {name: (value, attrs) for name, (value, attrs) in model.observables(x).items()}
        out = {}
        if self.d <= NAMED_COORDINATES:
            out = {q.name: (float(v), {"units": q.unit, "long_name": q.description})
                   for q, v in zip(model.section, x)}
        if self.conservative:
            out["energy"] = (self._energy(model, x), {"units": "J", "long_name": "energy"})
        return out

    def orbit(self, point):
        if self.d > NAMED_COORDINATES:
            return None
        model = self.model_at(point["p"])
        q = model.section[0]
        states = [np.asarray(point["state"], float)]
        for _ in range(self.period - 1):
            states.append(model.section_map(states[-1][None], steps=1).states[0])
        return f"orbit_{q.name}", np.array([s[0] for s in states]), \
            {"units": q.unit, "long_name": f"{q.description} at each section of the period"}


def _observed(model, x):
    """A section state's observables by name (the model's ``observables``, else its
    coordinates)."""
    if hasattr(model, "observables"):
        return {name: float(value) for name, (value, _) in model.observables(x).items()}
    return {q.name: float(v) for q, v in zip(model.section, x)}


def _dense_spectrum(ev, conservative):
    if ev.spectrum is None:
        mu = np.linalg.eigvals(ev.J).astype(complex)
        trivial = np.zeros(mu.size, bool)
        if conservative:
            trivial[np.argmin(np.abs(mu - 1.0))] = True
        ev.spectrum = (mu, trivial)
    return ev.spectrum


def _leading(jx, d, count, conservative, vectors=False):
    """The ``count`` largest multipliers (:func:`leading_multipliers` on the applied Jacobian),
    largest first, and which is trivial; with ``vectors``, the real eigenvector of the one
    nearest -1."""
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs

    k = max(1, min(count, d - 2))
    op = LinearOperator((d, d), matvec=jx, dtype=float)
    if vectors:
        try:
            w, vecs = eigs(op, k=k, which="LM", tol=1e-8, maxiter=50 * d, v0=np.ones(d))
        except ArpackNoConvergence as e:
            w, vecs = e.eigenvalues, e.eigenvectors
        return np.real(vecs[:, int(np.argmin(np.abs(np.asarray(w) + 1.0)))])
    mu = leading_multipliers(op, k)
    trivial = np.zeros(mu.size, bool)
    if conservative and mu.size:
        trivial[np.argmin(np.abs(mu - 1.0))] = True
    return mu, trivial


class _Arc:
    """Pseudo-arclength continuation of H(u) = 0 for a family with ``evaluate(u) -> _Eval``
    and scales for u and H.  Linear algebra dense where the family forms DH, else by GMRES
    on its products."""

    def __init__(self, problem, u_scale, h_scale, tol):
        self.problem, self.s, self.hs, self.tol = problem, np.asarray(u_scale, float), \
            np.asarray(h_scale, float), tol

    def _bordered(self, ev, row):
        """The scaled bordered matrix [DH·S / h; row] (dense) or its operator."""
        if ev.DH is not None:
            return np.vstack([ev.DH * self.s / self.hs[:, None], row])
        from scipy.sparse.linalg import LinearOperator

        m = self.s.size
        return LinearOperator((m, m), dtype=float,
                              matvec=lambda z: np.append(ev.apply(np.ravel(z) * self.s) / self.hs,
                                                         row @ np.ravel(z)))

    def _solve(self, A, rhs):
        if isinstance(A, np.ndarray):
            return np.linalg.solve(A, rhs)
        from scipy.sparse.linalg import gmres

        x, info = gmres(A, rhs, rtol=GMRES_RTOL, atol=0.0, restart=60, maxiter=2)
        if info < 0:
            raise np.linalg.LinAlgError("gmres failed")
        return x

    def tangent(self, u, ev, previous=None):
        """Unit tangent (scaled) from the null space of DH, oriented along ``previous``."""
        if ev.DH is not None:
            A = ev.DH * self.s / self.hs[:, None]
            _, _, vt = np.linalg.svd(A)
            t = vt[-1]
        else:
            row = previous if previous is not None else np.eye(self.s.size)[-1]
            rhs = np.zeros(self.s.size)
            rhs[-1] = 1.0
            t = self._solve(self._bordered(ev, row), rhs)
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
            H = ev.H
            c = t @ ((u - u_pred) / self.s)
            if it > 1 and abs(c) <= 1e-12 and (np.all(np.abs(H) <= self.tol) or (
                    last <= 1e-11 and np.all(np.abs(H) <= 100 * self.tol))):  # noise floor
                return u, ev, it
            rhs = -np.concatenate([H / self.hs, [c]])
            try:
                du = self._solve(self._bordered(ev, t), rhs)
            except (np.linalg.LinAlgError, _Undefined):
                return None
            if not np.all(np.isfinite(du)) or np.max(np.abs(du)) > 0.5:
                return None
            u = u + du * self.s
            last = float(np.max(np.abs(du)))
            if last <= 1e-13 and np.all(np.abs(H) <= self.tol):
                ev = self.problem.evaluate(u)
                return (u, ev, it) if ev is not None else None
        return None


def _tests(mu, trivial, tangent_p):
    """The bifurcation test functions at a point: (fold, period doubling, Neimark-Sacker),
    and whether a non-trivial multiplier is complex.  The Neimark-Sacker function is
    Π_{i<j} (1 - μ_i μ_j) (the bialternate product's det(I - J⊙J)), |μ|² - 1 for a pair: its
    factors for small multipliers are near 1, so that a leading set that gains or loses one
    keeps its sign."""
    m = mu[~trivial] if trivial.any() else mu
    pd = float(np.prod(1.0 + m).real)
    # (a leading set cut off inside a conjugate pair leaves one of it alone: dropped, so that
    # the products below are real)
    alone = np.array([abs(z.imag) > 1e-12 and np.min(np.abs(m - z.conjugate())) > 1e-8 * max(1.0, abs(z))
                      for z in m], bool)
    m = m[~alone]
    complex_pair = bool(np.any(np.abs(m.imag) > 1e-12))
    if m.size == 2:
        ns = float(np.prod(np.abs(m)) - 1.0)
    elif m.size > 2:
        i, j = np.triu_indices(m.size, 1)
        ns = float(np.prod(1.0 - m[i] * m[j]).real)  # (≈ 1 for the small ones)
    else:
        ns = 1.0
    return np.array([tangent_p, pd, ns]), complex_pair


def _is_bifurcation(kind, mu, trivial, tol=1e-4):
    """Whether the located point has the multiplier its kind needs (to ``tol``)."""
    mu = mu[~trivial]
    target = {"fold": np.abs(mu - 1.0), "period_doubling": np.abs(mu + 1.0),
              "neimark_sacker": np.abs(np.abs(mu) - 1.0) + (np.abs(mu.imag) < 1e-12)}[kind]
    return bool(np.min(target) < tol * max(1.0, float(np.max(np.abs(mu)))))


class _Tracer:
    """Follows one branch inside the parameter interval [lo, hi] and records its points."""

    def __init__(self, family, arc, bounds, max_points, step, turn_folds=True):
        self.family, self.arc, self.bounds = family, arc, bounds
        self.max_points, self.step, self.turn_folds = max_points, step, turn_folds
        self.points, self.bifurcations = [], []
        self.end = "max_points"

    def record(self, u, ev, t, label=""):
        mu, trivial = self.family.multipliers(ev)
        self.points.append(dict(p=float(u[-1]), state=np.array(ev.state, float), mu=mu,
                                trivial=trivial, err=self.family.error(ev), label=label,
                                residual=float(np.max(np.abs(ev.H))), tangent=t.copy(),
                                u=u.copy(), ev=ev))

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
            if res is None and s != 0.5 * (lo + hi):  # (an Illinois point the corrector
                s = 0.5 * (lo + hi)                    # misses: bisect instead)
                res = arc.correct(ua + s * ta * arc.s, ta)
            if res is None:
                return best
            u, ev, _ = res
            try:
                t = arc.tangent(u, ev, ta)
                mu, trivial = self.family.multipliers(ev)
            except (np.linalg.LinAlgError, _Undefined):
                return best
            f = _tests(mu, trivial, t[-1])[0][which]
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
        lo, hi = self.bounds
        try:
            self.record(u, ev, t, "start")
            tests, cpair = _tests(*self.family.multipliers(ev), t[-1])
            while len(self.points) < self.max_points:
                res = arc.correct(u + ds * t * arc.s, t)
                t_new = None
                if res is not None:
                    try:
                        t_new = arc.tangent(res[0], res[1], t)
                    except (np.linalg.LinAlgError, _Undefined):
                        res = None
                if res is None:
                    ds *= 0.5
                    if ds < ds_min:
                        self.end = self.family.ends(self.points[-1]) or "no_gait_beyond"
                        break
                    continue
                u_new, ev_new, its = res
                bound = lo if u_new[-1] < lo else hi if u_new[-1] > hi else None
                if bound is not None:  # left the interval: land on its end and stop there
                    last = self._land(u, t, bound)
                    if last is not None:
                        u_new, ev_new, t_new = last
                        self._check(u, t, tests, cpair, u_new, ev_new, t_new)
                        if self.end != "fold":
                            self.record(u_new, ev_new, t_new, "end")
                            self.end = "interval_end"
                    else:
                        self.end = self.family.ends(self.points[-1]) or "no_gait_beyond"
                    break
                tests, cpair = self._check(u, t, tests, cpair, u_new, ev_new, t_new)
                if self.end == "fold":
                    break
                self.record(u_new, ev_new, t_new)
                reason = self.family.ends(self.points[-1])
                if reason is not None:
                    self.end = reason
                    break
                u, ev, t = u_new, ev_new, t_new
                if its <= 3:
                    ds = min(ds * 1.5, ds_max)
                elif its >= 6:
                    ds *= 0.5
        except KeyboardInterrupt:
            self.end = "interrupted"
        return self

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
        try:
            return u_new, ev_new, self.arc.tangent(u_new, ev_new, t)
        except (np.linalg.LinAlgError, _Undefined):
            return None

    def _check(self, u, t, tests, cpair, u_new, ev_new, t_new):
        """Test functions at the new point; locate and record every sign change (a fold
        ends the branch there unless it turns folds)."""
        mu, trivial = self.family.multipliers(ev_new)
        new_tests, new_cpair = _tests(mu, trivial, t_new[-1])
        s_hi = float(t @ ((u_new - u) / self.arc.s))
        for which, kind in enumerate(KINDS):
            if which == 2 and not (cpair and new_cpair):
                continue  # a pair's product through 1 with real multipliers is no bifurcation
            if (tests[which] > 0) != (new_tests[which] > 0) and s_hi > 0:
                found = self.locate(u, t, s_hi, which, tests[which], new_tests[which])
                if found is None:
                    continue
                ub, evb, tb = found
                mub, trivb = self.family.multipliers(evb)
                if not _is_bifurcation(kind, mub, trivb, getattr(self.family, "located_tol", 1e-4)):
                    continue  # e.g. a multiplier through infinity near a grazing gait
                self.record(ub, evb, tb, kind)
                self.bifurcations.append(Bifurcation(kind, self.family.parameter,
                                                     float(ub[-1]), self.family.gait(ub, evb)))
                if kind == "fold" and not self.turn_folds:
                    self.end = "fold"
                    break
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


@register("gait_family", SpringMass)
def _runner_family(gait, model, parameter, stop, multipliers):
    """A passive runner's family, with the apex map's exact Jacobian: (family, start, stop,
    the energy held, the parameter's attributes)."""
    start, stop = _check_start(gait, model, parameter, stop)
    energy = float(model.energy(gait.apex_height, gait.speed))
    fam = _Family(model, parameter, gait.period, energy, abs(stop - start), gait.speed)
    held = energy if model.conservative and parameter not in ("energy", "speed") else np.nan
    p = PARAMETERS[parameter]
    return fam, start, stop, held, {"units": p.units, "long_name": p.long_name}


def _section_family(gait, model, parameter, stop, multipliers):
    """The family of any model whose section is its state (:class:`_SectionFamily`), its
    arguments checked: (family, start, stop, the energy held, the parameter's attributes)."""
    check_model(model)
    if not model.section_is_state:
        raise ValueError(f"a {type(model).__name__}'s section is not its whole state "
                         "(section_is_state is False): its gaits are continued by the implementation "
                         "its package registers for continue_gait, and it registers none")
    if not isinstance(gait, Gait):
        raise ValueError(f"gait must be a leglab.Gait (from find_gait); got {gait!r}")
    if not gait.converged:
        raise ValueError(f"gait must be converged to continue it; its status is {gait.status!r}")
    if gait.model is not model and gait.model != model:
        raise ValueError("gait belongs to another model: find it with find_gait(model, ...) for this "
                         f"model (gait.model = {gait.model!r})")
    quantities = dict(model.parameters)
    energy_ok = bool(model.conservative) and hasattr(model, "energy")
    if not isinstance(parameter, str) or parameter not in quantities and not (
            parameter == "energy" and energy_ok):
        valid = list(quantities) + (["energy"] if energy_ok else [])
        raise ValueError(f"parameter must be one of {', '.join(valid)} for a {type(model).__name__}; "
                         f"got {parameter!r}")
    check_integer("multipliers", multipliers, 1)
    stop = float(check_finite("stop", stop, scalar=True))
    x = np.asarray(gait.coordinates if gait.coordinates is not None
                   else [gait.apex_height, gait.speed], float)
    level = float(model.energy(*x)) if model.conservative else np.nan
    if parameter == "energy":
        start, attrs = level, {"units": "J", "long_name": "energy"}
        if not stop > 0:
            raise ValueError(f"stop must be > 0 for energy; got {stop:.6g}")
    else:
        q = quantities[parameter]
        start, attrs = float(parameter_value(model, parameter)), {"units": q.unit,
                                                                   "long_name": q.description}
        try:
            q.check(stop)
        except ValueError as err:
            raise ValueError(f"stop = {stop:.6g} is outside the valid range of {parameter}: "
                             f"{err}") from None
    if stop == start:
        raise ValueError(f"stop must differ from the gait's {parameter} = {start:.6g}")
    fam = _SectionFamily(model, parameter, gait.period, level, abs(stop - start),
                         np.maximum(np.abs(x), 1.0), int(multipliers))
    held = level if model.conservative and parameter != "energy" else np.nan
    return fam, start, stop, held, attrs


def continue_gait(gait: Gait, model, parameter: str, stop: float, *,
                  step: float = 0.02, max_points: int = 200,
                  switch_period_doubling: bool = True, turn_folds: bool | None = None,
                  multipliers: int = 12) -> Branch:
    """Follow a gait along one model parameter by pseudo-arclength continuation, locating its
    folds, period doublings and Neimark-Sacker points, for any :class:`leglab.Model`.

    Parameters
    ----------
    gait : Gait
        A converged gait of ``model`` (from :func:`leglab.find_gait`).  A controlled
        hopper's gait (:class:`~leglab.control.HopperGait`) holds its hopper: ``model`` is
        that hopper, or None.
    model : leglab.Model
        The model the gait belongs to: a :class:`~leglab.SpringMass` (its apex map's exact
        Jacobian), a :class:`~leglab.control.ControlledHopper` (its closed loop's whole
        state) or any model whose section is its state (central differences of its section
        map).
    parameter : str
        Any of the model's parameters (``model.parameters``; a runner's ``angle_of_attack``,
        ``k10``, ``stiffness``, ``preload``, ``nu2``, ``damping``, ``liftoff_length``, ``mass``,
        ...; a hopper's ``rotational_damping``, ``kp``, ...), or for a conservative model
        ``energy`` (and a runner's ``speed``).  A conservative model's gaits keep the start
        gait's energy while another parameter moves.
    stop : float
        The parameter value to continue to (SI units, radians).  The branch ends there,
        after ``max_points`` points, or where the gait ceases to exist (the model falls,
        or the parameter leaves its valid range); through a fold it turns back.
    step : float
        First arclength step, as a fraction of |stop - start| (adapted as it goes).
    max_points : int
        Points per branch (the period-2 branch has its own).
    switch_period_doubling : bool
        At the first period doubling, also follow the period-2 branch born there.
    turn_folds : bool, optional
        Follow the branch through folds (the default); False ends it at the first fold.
    multipliers : int
        For a model with more than ``DENSE_LIMIT`` section coordinates (the hopper's closed
        loop): how many of the largest multipliers each point computes (ARPACK); the
        bifurcation tests use these.

    Returns
    -------
    Branch
        ``branch.points``: a Dataset along ``point`` with the parameter, the section's
        coordinates (or the model's observables: a hopper's ``apex_height``, ``speed``,
        ``energy``), ``period``, ``segment``, multipliers, ``spectral_radius``, ``stable`` and
        ``label``; ``branch.bifurcations``: the located folds, period doublings and
        Neimark-Sacker points.  Its variables and attributes read as the Dataset's
        (``branch.speed``, ``branch.attrs["end"]``).  Stopped with Ctrl-C, it returns what it
        has (with an :class:`~leglab.InterruptedSweepWarning`).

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
                      switch_period_doubling=switch_period_doubling, turn_folds=turn_folds,
                      multipliers=multipliers)
    if turn_folds is not None and not isinstance(turn_folds, (bool, np.bool_)):
        raise ValueError(f"turn_folds must be True, False or None; got {turn_folds!r}")
    build = implementation("gait_family", model) or _section_family
    fam, start, stop, held, attrs = build(gait, model, parameter, stop, multipliers)
    return follow_family(fam, gait, start, stop, held, attrs, step=step, max_points=max_points,
                         switch_period_doubling=switch_period_doubling,
                         turn_folds=turn_folds is None or bool(turn_folds))


def follow_family(fam, gait, start, stop, held, attrs, *, step, max_points,
                  switch_period_doubling, turn_folds):
    """:func:`continue_gait` on a built family (``fam.start(gait, start)`` its first point),
    for models that build their own (the controlled hopper's closed loop)."""
    for name, value, low in (("max_points", max_points, 2),):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    step = float(check_positive("step", step, scalar=True))
    if not 0 < step <= 0.5:
        raise ValueError(f"step must be in (0, 0.5] (a fraction of |stop - start|); got {step:.6g}")
    bounds = (min(start, stop), max(start, stop))
    u0 = fam.start(gait, start)
    ev0 = fam.evaluate(u0)
    if ev0 is None:
        raise ValueError(f"the gait's period map at {fam.parameter} = {start:.6g} is not defined "
                         "at its differences (too close to the touchdown height or a fall)")
    arc = _Arc(fam, fam.u_scale, fam.h_scale, fam.tol)
    t0 = arc.tangent(u0, ev0)
    if t0[-1] * (stop - start) < 0:
        t0 = -t0
    tracers = [_Tracer(fam, arc, bounds, max_points, step, turn_folds).run(u0, ev0, t0)]
    interrupted = tracers[0].end == "interrupted"
    pd = next((b for b in tracers[0].bifurcations if b.kind == "period_doubling"), None)
    if switch_period_doubling and pd is not None and not interrupted:
        try:
            second = _switch(tracers[0], bounds, step, max_points, turn_folds)
        except KeyboardInterrupt:
            second, interrupted = None, True
        if second is not None:
            tracers.append(second)
            interrupted = interrupted or second.end == "interrupted"
    if interrupted:
        warnings.warn(f"continuation interrupted after {sum(len(t.points) for t in tracers)} "
                      "points: returning the branch so far", InterruptedSweepWarning, stacklevel=2)
    return _branch(fam.base, fam.parameter, held, attrs, tracers)


def _switch(parent, bounds, step, max_points, turn_folds):
    """The period-2 branch born at a period doubling: from the doubling point, a corrector
    across the period-1 branch along the -1 eigenvector (the parameter held), then followed
    away from the doubling point."""
    fam1 = parent.family
    point = next(p for p in parent.points if p["label"] == "period_doubling")
    u_pd = point["u"]
    fam = fam1.doubled()
    arc = _Arc(fam, fam.u_scale, fam.h_scale, fam.tol)
    try:
        e = fam1.flip(point) / arc.s
    except _Undefined:
        return None
    e /= np.linalg.norm(e)
    for eps in (1e-3, 3e-3, 1e-2, 3e-2):
        res = arc.correct(u_pd + eps * e * arc.s, e)
        if res is None:
            continue
        u, ev, _ = res
        one = fam1.evaluate(u)
        if one is not None and np.max(np.abs(one.H)) < 1e-8:
            continue  # fell back onto the period-1 branch
        try:
            t = arc.tangent(u, ev)
        except (np.linalg.LinAlgError, _Undefined):
            continue
        if t @ ((u - u_pd) / arc.s) < 0:
            t = -t
        return _Tracer(fam, arc, bounds, max_points, step, turn_folds).run(u, ev, t)
    return None


def _branch(model, parameter, held, parameter_attrs, tracers) -> Branch:
    rows = [(seg, tr.family, point) for seg, tr in enumerate(tracers) for point in tr.points]
    n = len(rows)
    width = max([len(r[2]["mu"]) for r in rows] + [1])
    mu = np.full((n, width), complex(np.nan, np.nan))
    triv = np.zeros((n, width), bool)
    for i, (_, _, point) in enumerate(rows):
        k = len(point["mu"])
        mu[i, :k], triv[i, :k] = point["mu"], point["trivial"]
    nontriv = np.where(triv | np.isnan(mu.real), 0.0, np.abs(mu))
    data = {parameter: ("point", [r[2]["p"] for r in rows], dict(parameter_attrs))}
    seen = [fam.observables(point) for _, fam, point in rows]
    for name in (seen[0] if seen else {}):
        data[name] = ("point", [s[name][0] for s in seen], seen[0][name][1])
    data["period"] = ("point", np.array([fam.period for _, fam, _ in rows], np.int16),
                      {"long_name": "steps per period"})
    data["segment"] = ("point", np.array([r[0] for r in rows], np.int16),
                       {"long_name": "branch segment (0: the start gait's; 1: the period-2 branch)"})
    orbits = [fam.orbit(point) for _, fam, point in rows]
    if orbits and all(o is not None for o in orbits):
        period_width = max(tr.family.period for tr in tracers)
        values = np.full((n, period_width), np.nan)
        for i, (_, heights, _) in enumerate(orbits):
            values[i, :heights.size] = heights
        data[orbits[0][0]] = (("point", "step"), values, orbits[0][2])
    names = [q.name for q in model.section]
    if len(names) > NAMED_COORDINATES:
        data["state"] = (("point", "coordinate"), np.array([r[2]["state"] for r in rows]),
                         {"long_name": "section state (the model's coordinates)"})
    data |= {
        "multiplier_real": (("point", "multiplier"), mu.real,
                            {"units": "1", "long_name": "Floquet multiplier, real part"}),
        "multiplier_imag": (("point", "multiplier"), mu.imag,
                            {"units": "1", "long_name": "Floquet multiplier, imaginary part"}),
        "trivial": (("point", "multiplier"), triv.astype(np.int8),
                    {"long_name": "1 where the multiplier is the energy direction's trivial 1"}),
        "multiplier_error": ("point", [r[2]["err"] for r in rows],
                             {"units": "1", "long_name": "estimated error of the multipliers"}),
        "residual": ("point", [r[2]["residual"] for r in rows], {"units": rows[0][1].residual_units}
                     if rows else {}),
        "spectral_radius": ("point", nontriv.max(axis=1),
                            {"units": "1", "long_name": "largest non-trivial multiplier modulus"}),
        "stable": ("point", np.all(nontriv < 1.0, axis=1).astype(np.int8),
                   {"long_name": "1: all non-trivial multipliers inside the unit circle"}),
        "label": ("point", np.array([r[2]["label"] for r in rows], dtype=str))}
    coords = {"point": np.arange(n)}
    if "state" in data:
        coords["coordinate"] = np.array(names, dtype=str)
    ds = xr.Dataset(
        data, coords=coords,
        attrs={"parameter": parameter, "parameter_units": parameter_attrs.get("units", ""),
               "kind": "gait branch", "conservative": int(model.conservative),
               "held_energy": held,
               "end": tracers[0].end,
               "ends": ", ".join(f"segment {i}: {tr.end}" for i, tr in enumerate(tracers)),
               "model": repr(model)})
    bifs = tuple(b for tr in tracers for b in tr.bifurcations)
    return Branch(ds, bifs)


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
        return _Eval(np.append(G[0], phi[0]), DH, J0, err0, np.array([y0, v0]))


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
    t0 = arc.tangent(u0, ev0)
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
            t = arc.tangent(u_new, ev_new, t)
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


def stability_boundary(model, sweep: dict, *, apex_height: float | None = None,
                       speed: float | None = None, energy: float | None = None,
                       step: float = 0.02, max_points: int = 400, **coordinates) -> xr.Dataset:
    """The fold, period-doubling (and Neimark-Sacker) curves of a runner's gaits in a
    two-parameter plane, by two-parameter continuation of the bifurcation points.  For any
    other model whose section is its state, the curves' points are the bifurcations located on
    ``BOUNDARY_LINES`` branches along the first parameter, one per value of the second across
    the box (its gait's guess by its coordinates: ``apex_height``, ``speed`` and the others by
    name).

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
    if implementation("gait_family", model) is None:  # (no exact Jacobian: curves by lines)
        return _section_boundary(model, sweep, apex_height=apex_height, speed=speed, energy=energy,
                                 step=step, max_points=max_points, t_start=t_start, **coordinates)
    if coordinates:
        raise ValueError(f"{sorted(coordinates)[0]} is not a coordinate of a runner's section "
                         "(apex_height, speed)")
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
                           np.array([p[1].state for p in pts])))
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


#: lines across the box along which a model without an exact Jacobian has its gaits continued
BOUNDARY_LINES = 9


def _section_boundary(model, sweep, *, apex_height, speed, energy, step, max_points, t_start,
                      lines=BOUNDARY_LINES, **start):
    """:func:`stability_boundary` of any model whose section is its state: its gait continued
    along the first parameter on ``lines`` values of the second across the box (reached by
    continuing it along the second first), each branch's located bifurcations a point of the
    curve of its kind.  (The runner's curves are followed by two-parameter continuation
    instead, on its exact Jacobians.)"""
    import time

    check_model(model)
    if not isinstance(sweep, dict) or len(sweep) != 2:
        raise ValueError(f"sweep must be a dict of two parameter ranges; got {sweep!r}")
    names = list(sweep)
    quantities = dict(model.parameters)
    bounds = []
    for name in names:
        if name not in quantities:
            raise ValueError(f"{name!r} is not a parameter of this model; its parameters: "
                             f"{', '.join(quantities)}")
        lo, hi = (float(v) for v in check_finite(name, np.asarray(sweep[name], dtype=float)))
        if not lo < hi:
            raise ValueError(f"{name} must be a range (low, high) with low < high; got {sweep[name]!r}")
        quantities[name].check([lo, hi])
        here = float(parameter_value(model, name))
        if not lo <= here <= hi:
            raise ValueError(f"the model's {name} = {here:.6g} must lie inside the range "
                             f"[{lo:.6g}, {hi:.6g}]: its gait starts the curves")
        bounds.append((lo, hi))
    check_integer("max_points", max_points, 4)
    check_positive("step", step, scalar=True)
    guess = dict(start)
    if apex_height is not None:
        guess["apex_height"] = apex_height
    if speed is not None:
        guess["speed"] = speed
    if energy is not None:
        raise ValueError("energy applies to a conservative runner's boundaries; give this model's "
                         "gait guess by its coordinates")
    gait = find_gait(model, **guess)
    if not gait.converged:
        raise ValueError(f"no gait of the model was found from the guess ({gait.status})")
    (a, (a_lo, a_hi)), (b, (b_lo, b_hi)) = zip(names, bounds)
    b_here = float(parameter_value(model, b))
    found = {}  # kind -> [(a value, b value, state)]
    for b_value in np.linspace(b_lo, b_hi, lines):
        start_gait = gait
        if b_value != b_here:  # the gait at this b: continued along b from the model's own
            branch = continue_gait(gait, model, b, float(b_value), step=step, max_points=max_points,
                                   switch_period_doubling=False)
            last = branch.points.isel(point=-1)
            if abs(float(last[b]) - b_value) > 1e-9 * max(1.0, abs(b_value)):
                continue  # (no gait reaches it)
            m = model.replace(**{b: float(b_value)})
            coords = {q.name: float(last[q.name]) for q in m.section} if "state" not in branch.points \
                else dict(zip([q.name for q in m.section], last["state"].values))
            start_gait = find_gait(m, **coords)
            if not start_gait.converged:
                continue
        else:
            m = model
        a_here = float(parameter_value(m, a))
        for stop in (a_lo, a_hi):
            if stop == a_here:
                continue
            branch = continue_gait(start_gait, m, a, stop, step=step, max_points=max_points,
                                   switch_period_doubling=False)
            for bif in branch.bifurcations:
                found.setdefault(bif.kind, []).append((bif.value, float(b_value), bif.gait))
    curves = [(kind, sorted(points, key=lambda p: p[1])) for kind, points in found.items()]
    width = max((len(p) for _, p in curves), default=0)
    data = {n: np.full((len(curves), width), np.nan) for n in names}
    section = [q.name for q in model.section if q.name in ("apex_height", "speed")]
    for n in section:
        data[n] = np.full((len(curves), width), np.nan)
    for c, (kind, points) in enumerate(curves):
        for k, (av, bv, g) in enumerate(points):
            data[a][c, k], data[b][c, k] = av, bv
            for n in section:
                data[n][c, k] = g.state[n]
    units = {q.name: q.unit for q in model.section} | {n: quantities[n].unit for n in names}
    ds = xr.Dataset({k: (("curve", "point"), v, {"units": units.get(k, "")}) for k, v in data.items()},
                    coords={"curve": np.arange(len(curves)), "point": np.arange(width)},
                    attrs={"x": a, "y": b, "kind_of_result": "stability boundary",
                           "method": f"bifurcations located on {lines} lines of {b}",
                           "held_energy": np.nan, "seconds": time.perf_counter() - t_start,
                           "model": repr(model)})
    ds["kind"] = ("curve", np.array([k for k, _ in curves], dtype=str))
    return ds
