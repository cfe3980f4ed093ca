"""Apex return map (Poincaré map) and its fixed points with Floquet multipliers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import compile_notice
from .._validate import check_interval, check_positive, check_tolerances
from ..engine.stance import workspace
from ..runner import SpringMass, is_runner, require_conservative
from . import _kernels as k

__all__ = ["ApexMap", "FixedPoint", "FixedPoints", "apex_map", "fixed_points",
           "FIXED_POINT_RTOL", "FIXED_POINT_ATOL"]

#: tolerances for fixed-point work: the multiplier is a difference quotient of P
FIXED_POINT_RTOL = 1e-12
FIXED_POINT_ATOL = 1e-14


@dataclass(frozen=True)
class ApexMap:
    """P(y) sampled at fixed energy: ``next_apex_height`` is NaN where the step fails
    (``status`` says why) or where y lies outside ``domain``."""

    apex_height: np.ndarray
    next_apex_height: np.ndarray
    status: np.ndarray
    energy: float
    domain: tuple[float, float]

    def __repr__(self):
        from .. import _repr as R

        lo, hi = self.domain
        return R.block(f"ApexMap: P(y) at E = {R.number(self.energy, 'J')}, y in [{lo:.6g}, {hi:.6g}] m",
                       [f"apex_height      {R.values(self.apex_height, 'm')}",
                        f"next_apex_height {R.values(self.next_apex_height, 'm')}",
                        f"status           {R.statuses(self.status)}"])


@dataclass(frozen=True)
class FixedPoint:
    """A period-1 running gait: apex height y* (m), apex speed (m/s), Floquet
    multiplier λ = P'(y*) with its estimated error, and stability |λ| < 1."""

    apex_height: float
    speed: float
    multiplier: float
    multiplier_error: float

    @property
    def stable(self) -> bool:
        return abs(self.multiplier) < 1.0

    def _line(self) -> str:
        return (f"y* = {self.apex_height:.6g} m, speed {self.speed:.6g} m/s, λ = {self.multiplier:+.6g} "
                f"(± {self.multiplier_error:.1g}), {'stable' if self.stable else 'unstable'}")


@dataclass(frozen=True)
class FixedPoints:
    """All fixed points found, and the sampled map they were bracketed on.

    ``defined`` is False when P is undefined everywhere in the domain (every
    sampled step fails): "map undefined", as opposed to "no fixed point".
    """

    points: tuple[FixedPoint, ...]
    samples: ApexMap

    @property
    def defined(self) -> bool:
        return bool(np.isfinite(self.samples.next_apex_height).any())

    @property
    def stable(self) -> tuple[FixedPoint, ...]:
        return tuple(p for p in self.points if p.stable)

    def __len__(self):
        return len(self.points)

    def __repr__(self):
        from .. import _repr as R

        s = self.samples
        if not self.defined:
            found = "the map is undefined at every sample (every step fails)"
        else:
            found = f"{len(self.points)} fixed point{'s' if len(self.points) != 1 else ''}"
        lines = [p._line() for p in self.points]
        lines.append(f"(from {s.apex_height.size} samples of P on [{s.domain[0]:.6g}, {s.domain[1]:.6g}] m: "
                     "`.samples`)")
        return R.block(f"FixedPoints at E = {R.number(s.energy, 'J')}: {found}", lines)

    def __getitem__(self, i):
        return self.points[i]


def _check(model, energy, what):
    if not is_runner(model):  # (the apex return map of a conservative runner)
        raise ValueError(f"model must be a leglab.SpringMass; got {model!r}")
    require_conservative(model, what)
    energy = check_positive("energy", energy, "J", scalar=True)
    lo = model.touchdown_height
    e_min = model.mass * model.gravity * lo
    if energy <= e_min:
        raise ValueError(
            f"energy must be > m·g·L_td·sin(angle_of_attack) = {e_min:.6g} J (the apex must clear "
            f"the touchdown height); got {energy:.6g} J"
        )
    return float(energy)


def apex_map(model: SpringMass, apex_height, energy: float, *, rtol=FIXED_POINT_RTOL,
             atol=FIXED_POINT_ATOL) -> ApexMap:
    """The apex return map P(y) at fixed system energy.

    Parameters
    ----------
    model : SpringMass
    apex_height : float or array_like
        Apex heights y (m).  Outside ``[L_td sin α0, E/(m g)]`` the map is undefined.
    energy : float
        System energy ``m vx²/2 + m g y`` (J).

    Examples
    --------
    >>> import numpy as np, leglab
    >>> runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> m = leglab.apex_map(runner, [0.95, 1.0], runner.energy(1.0, 5.0))
    >>> m.status.tolist()
    [0, 0]
    """
    energy = _check(model, energy, "apex_map")
    rtol, atol = check_tolerances(rtol, atol)
    y = np.atleast_1d(np.asarray(apex_height, dtype=float))
    check_interval("apex_height", y, 0.0, np.inf, unit="m")
    row = model._engine_row()
    p = np.empty(y.size)
    s = np.empty(y.size, dtype=np.int8)
    k.apex_returns(k.return_map(row, model.aux, energy, float(rtol), float(atol)), y.ravel(), p, s,
                   workspace())
    lo, hi = k.domain(row, energy)
    return ApexMap(y.reshape(np.shape(apex_height)) if np.ndim(apex_height) else y,
                   p.reshape(y.shape), s.reshape(y.shape), energy, (lo, hi))


def fixed_points(model: SpringMass, energy: float, *, samples: int = 200, xtol: float = 1e-12,
                 rtol=FIXED_POINT_RTOL, atol=FIXED_POINT_ATOL) -> FixedPoints:
    """Find all fixed points y* = P(y*) of the apex return map at fixed energy.

    P is sampled at ``samples`` points across its domain; each sign change of
    ``P(y) - y`` between neighbouring defined samples is refined by Brent's
    method to ``xtol`` (m).  The Floquet multiplier ``λ = P'(y*)`` comes from
    Richardson-extrapolated central differences with an error estimate; the
    gait is stable iff |λ| < 1 (seed §2.3.2, eq. 2.3.8).

    Examples
    --------
    >>> import numpy as np, leglab
    >>> leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    >>> runner = leglab.SpringMass(leg, 0.5, np.radians(65))
    >>> fp = leglab.fixed_points(runner, runner.energy(0.16, 1.5))
    >>> [round(p.apex_height, 4) for p in fp.stable]
    [0.1473]
    """
    energy = _check(model, energy, "fixed_points")
    rtol, atol = check_tolerances(rtol, atol)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 3:
        raise ValueError(f"samples must be an integer >= 3; got {samples!r}")
    check_interval("xtol", xtol, 0.0, 1e-3, closed="right", unit="m")
    sy, sp, ss = np.empty(samples), np.empty(samples), np.empty(samples, dtype=np.int8)
    table = np.empty((k.MAX_FIXED_POINTS, k.FP_WIDTH))
    m = k.return_map(model._engine_row(), model.aux, energy, float(rtol), float(atol))
    with compile_notice(k.fixed_points_kernel, "fixed points"):
        count = k.fixed_points_kernel(m, float(xtol), k.MapSamples(sy, sp, ss), table, workspace())
    points = tuple(FixedPoint(*map(float, table[i])) for i in range(count))
    return FixedPoints(points, ApexMap(sy, sp, ss, energy, k.domain(model._engine_row(), energy)))
