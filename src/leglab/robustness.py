"""Robustness of a runner's gaits: basins of attraction, basin extent, rough ground and the
gait sensitivity norm.  All of it runs on the compiled batch engine (one batch call per
step over every start or trial still running); the equations are in docs/model.md §3 and
the method in docs/robustness.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ._validate import check_finite, check_integer, check_interval, check_positive
from .model import implementation, register
from .runner import SpringMass, pack_models
from .stability.gaits import Gait, find_gait
from .sweep import robust_blocks as _rb
from .sweep.maps import stability_map
from .stepping import DEFAULT_ATOL, DEFAULT_RTOL

__all__ = ["BasinExtent", "basin", "basin_extent", "gait_sensitivity", "recovery_steps",
           "rough_ground"]

_OPTIONS = {"rtol": DEFAULT_RTOL, "atol": DEFAULT_ATOL}


def basin(model: SpringMass, apex_height, speed, *, max_steps: int = 50,
          settle_tol: float = 1e-3, **map_options) -> xr.Dataset:
    """Where each start apex of a grid leads: a fall (after how many steps, and why), a
    period-1 or period-2 gait (and after how many steps it settled), or neither.

    Parameters
    ----------
    model : SpringMass
        Any passive runner.
    apex_height, speed : array_like
        The grid's start apex heights (m) and speeds (m/s), increasing.
    max_steps : int
        Steps from each start (≥ 4).
    settle_tol : float
        Settled: the last apex within ``settle_tol`` × L_td in height (and × the speed in
        speed) of the apex one period before; ``settle_steps`` counts the steps until every
        later apex stays that close to the final orbit.
    **map_options
        ``progress``, ``checkpoint``, ``client``, ``block_size``, ``memory_limit``, ``rtol``,
        ``atol``: as for :func:`leglab.stability_map`, whose ``method="basin"`` this is.

    Returns
    -------
    xarray.Dataset
        Dims ``apex_height`` and ``speed``: ``outcome`` (0 fell, 1 period-1 gait, 2
        period-2 gait, 3 running but not settled), ``steps``, ``status`` (why it fell),
        ``settle_steps``, ``final_apex_height``, ``final_speed`` and ``gait_index`` (index into
        the ``gait_*`` variables along ``gait``: the distinct gaits reached, each refined by
        :func:`leglab.find_gait`; -1 where none).  A conservative runner's starts each keep
        their own energy, so each settles on the gait of its energy: there ``gait_index`` is -1
        and ``final_apex_height`` says where.

    Examples
    --------
    >>> import numpy as np, leglab
    >>> slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> ds = leglab.basin(slip, np.linspace(0.95, 1.45, 6), [5.0], progress=False)
    >>> ds.outcome.values.ravel().tolist()   # settles from low starts, falls from high ones
    [1, 1, 1, 0, 0, 0]
    """
    ds = stability_map(model, {"apex_height": np.asarray(apex_height, float),
                               "speed": np.asarray(speed, float)}, method="basin",
                       max_steps=max_steps, settle_tol=settle_tol, **map_options)
    return _identify_gaits(model, ds, settle_tol)


def _identify_gaits(model, ds, settle_tol):
    """The distinct gaits that settled starts reached (non-conservative runners)."""
    index = np.full(ds.outcome.shape, -1, np.int16)
    found: list[Gait] = []
    orbits = []  # each found gait's orbit, computed once
    if not model.conservative:
        outcome = ds.outcome.values
        fy, fv = ds.final_apex_height.values, ds.final_speed.values
        tol = settle_tol * model.touchdown_length
        for flat in np.flatnonzero((outcome == _rb.PERIOD_1) | (outcome == _rb.PERIOD_2)):
            i = np.unravel_index(flat, outcome.shape)
            period = int(outcome[i])
            match = next((k for k, g in enumerate(found) if g.period == period
                          and _on_orbit(model, orbits[k], fy[i], fv[i], 10 * tol)), None)
            if match is None:
                g = find_gait(model, float(fy[i]), float(fv[i]), period=period)
                if g.converged and not any(_same(g, h) for h in found):
                    found.append(g)
                    orbits.append(_orbit(model, g))
                    match = len(found) - 1
            index[i] = -1 if match is None else match
    ds["gait_index"] = (ds.outcome.dims, index, {"long_name": "index of the gait reached (-1: none "
                                                        "or a conservative runner's own energy)"})
    ds["gait_apex_height"] = ("gait", [g.apex_height for g in found], {"units": "m"})
    ds["gait_speed"] = ("gait", [g.speed for g in found], {"units": "m/s"})
    ds["gait_period"] = ("gait", np.array([g.period for g in found], np.int8))
    ds["gait_stable"] = ("gait", np.array([int(g.stable) for g in found], np.int8))
    return ds


def _orbit(model, gait):
    from .stability.continuation import orbit

    return orbit(model, gait.apex_height, gait.speed, gait.period)


def _on_orbit(model, orbit, y, v, tol):
    """Whether the apex (y, v) lies within ``tol`` of a point of the orbit (heights, speeds)."""
    ys, vs = orbit
    return bool(np.any((np.abs(ys - y) <= tol) & (np.abs(vs - v) <= tol / model.touchdown_length
                                                  * max(abs(v), 1e-9))))


def _same(a, b):
    return a.period == b.period and abs(a.apex_height - b.apex_height) < 1e-7 and \
        abs(a.speed - b.speed) < 1e-7


@dataclass(frozen=True)
class BasinExtent:
    """How far the gait's apex height can be pushed, up and down, and still return.

    Attributes
    ----------
    up, down : float
        The largest perturbations (m, ≥ 0) from which the runner returns to the gait.
    highest, lowest : float
        The apex heights ``gait.apex_height + up`` and ``- down``.
    resolution : float
        The bisection's resolution (m).
    """

    gait: Gait
    up: float
    down: float
    highest: float
    lowest: float
    resolution: float


def _returns(model, gait, ys, vs, max_steps, tol):
    """Which starts come back to within ``tol`` of the gait's orbit after ``max_steps``
    (one batch of ``max_steps``-step runs)."""
    from .engine._layout import OUT_APEX, OUT_SPEED, OUT_WIDTH
    from .engine.batch import run_batch

    y, v = np.asarray(ys, float), np.asarray(vs, float)
    valid = np.flatnonzero(np.isfinite(y) & np.isfinite(v) & (v > 0))
    back = np.zeros(y.size, bool)
    if not valid.size:
        return back
    rows, aux = pack_models([model])
    n = valid.size
    out = np.empty((n, OUT_WIDTH))
    count = np.empty(n, np.int32)
    status = np.empty(n, np.int8)
    run_batch(np.ascontiguousarray(np.repeat(rows, n, axis=0)), aux, np.ascontiguousarray(y[valid]),
              np.ascontiguousarray(v[valid]), int(max_steps), _OPTIONS["rtol"], _OPTIONS["atol"],
              out, count, status, True)
    fy, fv = out[:, OUT_APEX], out[:, OUT_SPEED]
    near = np.zeros(n, bool)
    for a, b in zip(*_orbit(model, gait)):
        near |= (np.abs(fy - a) <= tol) & (np.abs(fv - b) <= tol / model.touchdown_length * b)
    back[valid] = (count == max_steps) & near
    return back


def basin_extent(model: SpringMass, gait: Gait, *, max_steps: int = 100,
                 resolution: float | None = None, samples: int = 64) -> BasinExtent:
    """The largest apex-height perturbations, up and down, from which the runner returns to
    the gait (within 1e-3 × L_td after ``max_steps`` steps).

    A conservative runner's perturbed apex keeps the gait's energy (its speed follows);
    another runner's keeps the gait's speed.  The perturbations are scanned on ``samples``
    points to the end of the apex map's domain, and the first failure is bisected to
    ``resolution`` (default 1e-3 × L0: 1 mm at human scale).

    Examples
    --------
    >>> import numpy as np, leglab
    >>> slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> gait = leglab.find_gait(slip, 0.94, float(slip.speed_at(0.94, slip.energy(1.0, 5.0))))
    >>> extent = leglab.basin_extent(slip, gait)
    >>> extent.lowest == slip.touchdown_height, 0.3 < extent.up < 0.5
    (True, True)
    """
    if not isinstance(model, SpringMass):
        raise ValueError(f"model must be a leglab.SpringMass; got {model!r}")
    if not isinstance(gait, Gait) or not gait.converged:
        raise ValueError(f"gait must be a converged leglab.Gait; got {gait!r}")
    if gait.model != model:
        raise ValueError("gait belongs to another model: find it with find_gait(model, ...) "
                         "for this runner")
    for name, value, low in (("max_steps", max_steps, 1), ("samples", samples, 4)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    L0 = model.leg.rest_length
    res = 1e-3 * L0 if resolution is None else float(check_positive("resolution", resolution, "m", scalar=True))
    tol = 1e-3 * model.touchdown_length
    energy = float(model.energy(gait.apex_height, gait.speed))
    y_star = gait.apex_height

    def speed(y):
        if model.conservative:
            return model.speed_at(y, energy)
        return np.full(np.shape(y), gait.speed)

    lowest_possible = model.touchdown_height
    highest_possible = (energy / (model.mass * model.gravity) if model.conservative
                        else y_star + 2.0 * L0)

    def extent(direction):
        end = (highest_possible - y_star) if direction > 0 else (y_star - lowest_possible)
        if end <= 0:
            return 0.0
        d = np.linspace(0.0, end, samples + 1)[1:]
        if direction > 0 and model.conservative:
            d = d[:-1]  # the top of the domain has no speed left
        ok = _returns(model, gait, y_star + direction * d, speed(y_star + direction * d),
                      max_steps, tol)
        if ok.all():
            return float(d[-1])
        first = int(np.argmin(ok))
        lo, hi = (float(d[first - 1]) if first else 0.0), float(d[first])
        while hi - lo > res:
            mid = 0.5 * (lo + hi)
            y = np.array([y_star + direction * mid])
            if _returns(model, gait, y, speed(y), max_steps, tol)[0]:
                lo = mid
            else:
                hi = mid
        return lo

    up, down = extent(+1), extent(-1)
    lowest = max(y_star - down, lowest_possible)
    if down >= y_star - lowest_possible - 1e-15:
        lowest = lowest_possible
    return BasinExtent(gait, up, down, y_star + up, lowest, res)


def rough_ground(model, start, *, sigma: float, trials: int = 1000,
                 max_steps: int = 100, seed: int = 0, level: float = 0.95,
                 patch: float | None = None) -> xr.Dataset:
    """Runs over random ground: the distribution of steps before a fall and the mean
    first-passage time (expected steps before the fall; Byl & Tedrake 2009).

    ``model`` is a passive runner (:class:`SpringMass`: one compiled batch call per step
    over all runs) or the controlled hopper (:class:`leglab.ControlledHopper`: each run
    over its own random :class:`leglab.Terrain`, flat patches of length ``patch``, default
    the leg's rest length, at heights drawn from N(0, σ²); its runs are driven from Python,
    about a millisecond per step).

    The ground height under each touchdown is drawn independently from N(0, σ²) about
    level 0; a step over ground at h is the level-ground step from the apex height above
    h.  MFPT = 1/p̂ - 1 with p̂ = falls / steps attempted (a constant fall probability per
    step), and Garwood's exact Poisson interval on the falls at ``level``.

    Parameters
    ----------
    start : Gait or (apex_height, speed)
        Where every run starts (m, m/s; above level 0).
    sigma : float
        The ground heights' standard deviation (m).
    trials, max_steps, seed : int
        Runs, the step cap of each, and the terrain's seed.

    Returns
    -------
    xarray.Dataset
        Along ``trial``: ``steps`` (before the fall; ``max_steps`` if none) and ``status``
        (why it fell); attrs ``mfpt``, ``mfpt_low``, ``mfpt_high``, ``fall_fraction``.

    Examples
    --------
    >>> import numpy as np, leglab
    >>> slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> runs = leglab.rough_ground(slip, (1.0, 5.0), sigma=0.02, trials=200, max_steps=50)
    >>> 2 < runs.attrs["mfpt"] < 50
    True
    """
    runs_of = implementation("rough_ground", model)  # (the runner's, the controlled hopper's)
    if runs_of is None:
        raise ValueError(f"model must be a leglab.SpringMass, or a model that registers its runs "
                         f"on rough ground (a leglab.ControlledHopper); got {model!r}")
    if isinstance(start, Gait):
        if start.model != model:
            raise ValueError("start gait belongs to another model")
        y0, v0 = start.apex_height, start.speed
    else:
        try:
            y0, v0 = (float(x) for x in start)
        except (TypeError, ValueError):
            raise ValueError(f"start must be a Gait or (apex_height, speed); got {start!r}") from None
    check_positive("apex_height", y0, "m")
    check_positive("speed", v0, "m/s")
    check_interval("sigma", sigma, 0.0, 1.0, closed="right", unit="m", scalar=True)
    check_interval("level", level, 0.0, 1.0, scalar=True)
    if patch is not None:  # (the controlled hopper's patch length; checked for any model)
        check_positive("patch", patch, "m", scalar=True)
    for name, value, low, high in (("trials", trials, 1, 10_000_000), ("max_steps", max_steps, 1, 100_000),
                                   ("seed", seed, 0, 2**63 - 1)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
            raise ValueError(f"{name} must be an integer in [{low}, {high}]; got {value!r}")
    from .sweep.maps import _memory_budget

    # the runs' rows and states with their copies, bounded generously by the step cap too
    needed = trials * (max_steps + 40) * 8 * 3
    if needed > _memory_budget():
        raise ValueError(f"trials × max_steps = {trials:,} × {max_steps:,} would need "
                         f"{needed / 2**30:.1f} GiB, over half the memory "
                         f"({_memory_budget() / 2**30:.1f} GiB); use fewer runs or steps")
    steps, status, interrupted, cap = runs_of(model, y0, v0, float(sigma), int(trials),
                                              int(max_steps), int(seed), patch)
    trials = len(steps)
    if interrupted:
        import warnings

        from ._warnings import InterruptedSweepWarning

        warnings.warn(f"rough-ground runs interrupted: returning {trials} runs censored at "
                      f"{cap} steps", InterruptedSweepWarning, stacklevel=2)
    fell = (steps < cap) | (status != 0)
    mfpt, low, high = (float(x) for x in _rb.first_passage(steps, fell, level))
    return xr.Dataset(
        {"steps": ("trial", steps, {"long_name": "steps before the fall (max_steps: none)"}),
         "status": ("trial", status, {"long_name": "StepStatus of the fall (0: none)"})},
        coords={"trial": np.arange(trials)},
        attrs={"mfpt": mfpt, "mfpt_low": low, "mfpt_high": high, "level": level,
               "fall_fraction": float(fell.mean()), "sigma": float(sigma), "max_steps": cap,
               "interrupted": int(interrupted),
               "seed": seed, "start_apex_height": y0, "start_speed": v0, "model": repr(model)})


@register("rough_ground", SpringMass)
def _runner_rough_runs(model, y0, v0, sigma, trials, max_steps, seed, patch):
    """:func:`rough_ground`'s runs of a passive runner: one compiled batch, a new ground height
    under each touchdown (``patch`` is the hopper's; a runner has none).  Returns the steps,
    the statuses of the falls, whether Ctrl-C stopped them, and the cap they ran to."""
    rows, aux = pack_models([model])
    try:
        steps, status = _rb.rough_runs(rows, aux, np.array([y0]), np.array([v0]), sigma, trials,
                                       max_steps, seed, _OPTIONS, interruptible=True)
    except _rb.RunsInterrupted as stop:  # Ctrl-C: every run censored where it got to
        return stop.steps[0], stop.status[0], True, stop.reached
    return steps[0], status[0], False, max_steps


def gait_sensitivity(gait: Gait, *, steps: int = 200) -> dict:
    """The gait sensitivity norm (Hobbelen & Wisse 2007) for a ground-height step and a
    horizontal push, from the gait's linearised apex map.

    With J the Jacobian of the period map, a disturbance e enters as δz₀ = B e (a ground
    raised by e lowers the apex height above it: B = (-1, 0); a push changes the speed:
    B = (0, 1)), and the deviations from the gait the runner settles on are
    δz_k = (J^k - Π) B e, with Π the projector on the trivial multiplier's eigenvector (a
    conservative runner keeps the disturbed energy: it settles on a neighbouring gait;
    Π = 0 otherwise).  The norm is sqrt(Σ_k |δz_k|²) per unit disturbance, over ``steps``
    periods (the series converges for a stable gait), with heights in m and speeds in m/s.

    Returns
    -------
    dict
        ``{"ground_height": norm, "push": norm}``.
    """
    check_integer("steps", steps, 1)
    from .stability.gaits import jacobian

    if not isinstance(gait, Gait) or not gait.converged:
        raise ValueError(f"gait must be a converged leglab.Gait; got {gait!r}")
    if not gait.stable:
        raise ValueError("the gait sensitivity norm needs a stable gait (its series diverges "
                         "otherwise)")
    J, _ = jacobian(gait.model, gait.apex_height, gait.speed, gait.period)
    w, V = np.linalg.eig(J)
    P = np.zeros((2, 2))
    if gait.trivial.any():
        k = int(np.argmin(np.abs(w - 1.0)))
        left = np.linalg.inv(V)[k]
        P = np.real(np.outer(V[:, k], left))
    out = {}
    for name, B in (("ground_height", np.array([-1.0, 0.0])), ("push", np.array([0.0, 1.0]))):
        total, Jk = 0.0, np.eye(2)
        for _ in range(steps):
            Jk = J @ Jk
            total += float(np.sum(((Jk - P) @ B) ** 2))
        out[name] = math.sqrt(total)
    return out


def recovery_steps(gait: Gait, *, push: float = 0.0, ground: float = 0.0, tol: float = 1e-3,
                   max_steps: int = 100) -> int:
    """Steps until the runner is back on a gait after a disturbance at the gait's apex: a
    horizontal push (a change of the apex speed, m/s) and/or a ground raised by ``ground``
    (m) under the next touchdown.  Counted as in :func:`basin`: the first step from which
    every later apex stays within ``tol`` (× L_td in height, × the speed in speed) of the
    final gait (for a conservative runner, the gait of its new energy).  -1 if the runner
    falls or has not settled within ``max_steps``.

    Examples
    --------
    >>> import numpy as np, leglab
    >>> slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> gait = leglab.find_gait(slip, 0.94, float(slip.speed_at(0.94, slip.energy(1.0, 5.0))))
    >>> leglab.recovery_steps(gait, push=0.05) > 0
    True
    """
    if not isinstance(gait, Gait) or not gait.converged:
        raise ValueError(f"gait must be a converged leglab.Gait; got {gait!r}")
    check_interval("tol", tol, 0.0, 0.1, closed="right")
    for name, value in (("push", push), ("ground", ground)):
        check_finite(name, value, scalar=True)
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 4:
        raise ValueError(f"max_steps must be an integer >= 4; got {max_steps!r}")
    rows, aux = pack_models([gait.model])
    y0, v0 = gait.apex_height - float(ground), gait.speed + float(push)
    if y0 < gait.model.touchdown_height or v0 <= 0:
        return -1
    out = _rb.basin_block(rows, aux, np.array([y0]), np.array([v0]),
                          _OPTIONS | {"max_steps": int(max_steps), "settle_tol": float(tol)})
    return int(out["settle_steps"][0]) if out["outcome"][0] in (_rb.PERIOD_1, _rb.PERIOD_2) else -1
