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
from .model import check_model, implementation, register, section_states
from .runner import SpringMass, pack_models
from .stability.gaits import Gait, find_gait
from .sweep import robust_blocks as _rb
from .sweep.maps import stability_map
from .stepping import DEFAULT_ATOL, DEFAULT_RTOL

__all__ = ["BasinExtent", "basin", "basin_extent", "gait_sensitivity", "recovery_steps",
           "rough_ground"]

_OPTIONS = {"rtol": DEFAULT_RTOL, "atol": DEFAULT_ATOL}


def basin(model, apex_height=None, speed=None, *, max_steps: int = 50, settle_tol: float = 1e-3,
          start: dict | None = None, axes: dict | None = None, **map_options) -> xr.Dataset:
    """Where each start apex of a grid leads: a fall (after how many steps, and why), a
    period-1 or period-2 gait (and after how many steps it settled), or neither.

    Parameters
    ----------
    model : leglab.Model
        Any passive runner (its compiled map, ``method="basin"``), or any model whose section
        is its state (its section map, one batch per step over the starts still running).
    apex_height, speed : array_like
        The grid's start apex heights (m) and speeds (m/s), increasing.
    start : dict, optional
        The start's other section coordinates by name (a model whose section has more than
        apex height and speed: the quadruped's pitch and pitch rate, say).
    axes : dict, optional
        Instead of ``apex_height`` and ``speed``: the grid's two section coordinates by name,
        ``{name: values}`` (a model whose section has no apex height or speed).
    max_steps : int
        Steps from each start (≥ 4).
    settle_tol : float
        Settled: the last apex within ``settle_tol`` × L_td in height (and × the speed in
        speed) of the apex one period before (another model's coordinates: within
        ``settle_tol`` × max(|x|, 1) each, in its units); ``settle_steps`` counts the steps
        until every later apex stays that close to the final orbit.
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
    own = implementation("basin", model)
    if axes is not None:
        if apex_height is not None or speed is not None:
            raise ValueError("give the grid as apex_height and speed, or as axes, not both")
        if not isinstance(axes, dict) or len(axes) != 2:
            raise ValueError(f"axes must be a dict of two section coordinates and their values; got {axes!r}")
    elif apex_height is None or speed is None:
        raise ValueError("basin needs its grid: apex_height and speed (or axes={name: values, ...})")
    if own is None:
        grid = axes if axes is not None else {"apex_height": apex_height, "speed": speed}
        return _section_basin(model, grid, max_steps, settle_tol, start, map_options)
    if axes is not None:
        apex_height, speed = axes.pop("apex_height", None), axes.pop("speed", None)
        if axes or apex_height is None:
            raise ValueError(f"a {type(model).__name__}'s basin axes are apex_height and speed")
    if start:
        raise ValueError(f"start applies to a model whose section has more coordinates; a "
                         f"{type(model).__name__}'s is (apex_height, speed)")
    return own(model, apex_height, speed, max_steps, settle_tol, map_options)


@register("basin", SpringMass)
def _runner_basin(model, apex_height, speed, max_steps, settle_tol, map_options):
    """:func:`basin` of a passive runner: ``stability_map(method="basin")``, the gaits reached
    identified."""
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


def basin_extent(model, gait: Gait, *, max_steps: int = 100,
                 resolution: float | None = None, samples: int = 64) -> BasinExtent:
    """The largest apex-height perturbations, up and down, from which the runner returns to
    the gait (within 1e-3 × L_td after ``max_steps`` steps), for any model whose section has
    an ``apex_height``.

    A conservative runner's perturbed apex keeps the gait's energy (its speed follows);
    another runner's keeps the gait's speed.  Another model's perturbed state keeps its other
    coordinates (a conservative one's ``speed`` follows its energy level); it returns where
    every coordinate lies within 1e-3 × max(|x|, 1) of the gait's orbit, and the scan runs
    from the apex height's lower bound to twice the gait's.  The perturbations are scanned on ``samples``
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
    check_model(model)
    if not isinstance(gait, Gait) or not gait.converged:
        raise ValueError(f"gait must be a converged leglab.Gait; got {gait!r}")
    if gait.model is not model and gait.model != model:
        raise ValueError("gait belongs to another model: find it with find_gait(model, ...) "
                         "for this model")
    for name, value, low in (("max_steps", max_steps, 1), ("samples", samples, 4)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    own = implementation("basin_extent", model)
    if own is None:
        return _section_extent(model, gait, max_steps, resolution, samples)
    return own(model, gait, max_steps, resolution, samples)


@register("basin_extent", SpringMass)
def _runner_extent(model, gait, max_steps, resolution, samples):
    """:func:`basin_extent` of a passive runner: the apex map's domain bounds the scan (the
    touchdown height below; the energy's height above, for a conservative runner)."""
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
    over all runs), the controlled hopper (:class:`leglab.ControlledHopper`: each run
    over its own random :class:`leglab.Terrain`, flat patches of length ``patch``, default
    the leg's rest length, at heights drawn from N(0, σ²); its runs are driven from Python,
    about a millisecond per step), or any model whose section is its state and has an
    ``apex_height`` (its section map, one batch per section; ``start`` a Gait or a number per
    coordinate).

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
    if runs_of is None:  # any model whose section is its state, through its section map
        check_model(model)
        _needs_state_section(model, "rough_ground")
        names = [q.name for q in model.section]
        if "apex_height" not in names:
            raise ValueError(f"rough ground moves the ground under the apex height; this model's "
                             f"section ({', '.join(names)}) has none")
        x0 = _start_state(model, start)
        runs_of = _section_rough_runs
        y0, v0 = x0, None
    else:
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
    if v0 is None:  # (a model's whole start state)
        start_attrs = {f"start_{q.name}": float(x) for q, x in zip(model.section, y0)}
    else:
        start_attrs = {"start_apex_height": y0, "start_speed": v0}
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
               "interrupted": int(interrupted), "seed": seed, **start_attrs, "model": repr(model)})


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

    With J the Jacobian of the period map (a runner's from the variational equations, any
    other model's from differences of its section map), a disturbance e enters as δz₀ = B e
    (a ground raised by e lowers the apex height above it: B = -1 in the apex height's
    coordinate; a push changes the speed: B = 1 in the speed's), and the deviations from the gait the runner settles on are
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
    if not isinstance(gait, Gait) or not gait.converged:
        raise ValueError(f"gait must be a converged leglab.Gait; got {gait!r}")
    if not gait.stable:
        raise ValueError("the gait sensitivity norm needs a stable gait (its series diverges "
                         "otherwise)")
    model = gait.model
    names = [q.name for q in model.section]
    for needed in ("apex_height", "speed"):
        if needed not in names:
            raise ValueError(f"the gait sensitivity norm disturbs the apex height and speed; this "
                             f"model's section ({', '.join(names)}) has no {needed}")
    exact = implementation("gait_jacobian", model)
    if exact is not None:
        J = exact(gait)
    else:
        from .stability.gaits import _coordinates, _section_jacobian

        J = _section_jacobian(model, _coordinates(gait), gait.period)
    d = J.shape[0]
    w, V = np.linalg.eig(J)
    P = np.zeros((d, d))
    if gait.trivial.any():
        k = int(np.argmin(np.abs(w - 1.0)))
        left = np.linalg.inv(V)[k]
        P = np.real(np.outer(V[:, k], left))
    out = {}
    for name, which, sign in (("ground_height", "apex_height", -1.0), ("push", "speed", 1.0)):
        B = np.zeros(d)
        B[names.index(which)] = sign
        total, Jk = 0.0, np.eye(d)
        for _ in range(steps):
            Jk = J @ Jk
            total += float(np.sum(((Jk - P) @ B) ** 2))
        out[name] = math.sqrt(total)
    return out


@register("gait_jacobian", SpringMass)
def _runner_jacobian(gait):
    """A runner's gait's period-map Jacobian from the variational equations."""
    from .stability.gaits import jacobian

    return jacobian(gait.model, gait.apex_height, gait.speed, gait.period)[0]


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
    own = implementation("recovery_steps", gait.model)
    if own is None:
        return _section_recovery(gait, float(push), float(ground), float(tol), int(max_steps))
    return own(gait, float(push), float(ground), float(tol), int(max_steps))


@register("recovery_steps", SpringMass)
def _runner_recovery(gait, push, ground, tol, max_steps):
    """:func:`recovery_steps` of a passive runner's gait: one compiled basin block."""
    rows, aux = pack_models([gait.model])
    y0, v0 = gait.apex_height - float(ground), gait.speed + float(push)
    if y0 < gait.model.touchdown_height or v0 <= 0:
        return -1
    out = _rb.basin_block(rows, aux, np.array([y0]), np.array([v0]),
                          _OPTIONS | {"max_steps": int(max_steps), "settle_tol": float(tol)})
    return int(out["settle_steps"][0]) if out["outcome"][0] in (_rb.PERIOD_1, _rb.PERIOD_2) else -1


# --- the generic algorithms: any model whose section is its state ---------------------------

def _history(model, starts, max_steps):
    """Each start's section states over ``max_steps`` sections (n × (cap + 1) × d, NaN after a
    fall), the sections before its fall (``max_steps`` if none) and the status of the fall:
    one batch of ``section_map`` per section over the starts still running."""
    starts = np.atleast_2d(np.asarray(starts, float))
    n, d = starts.shape
    history = np.full((n, max_steps + 1, d), np.nan)
    history[:, 0] = starts
    steps = np.full(n, max_steps, _rb.steps_dtype(max_steps))
    status = np.zeros(n, np.int8)
    live = np.arange(n)
    for k in range(max_steps):
        if not live.size:
            break
        out = model.section_map(history[live, k], steps=1)
        ok = np.all(np.isfinite(out.states), axis=1)
        history[live[ok], k + 1] = out.states[ok]
        fell = live[~ok]
        steps[fell], status[fell] = k, np.asarray(out.status)[~ok]
        live = live[ok]
    return history, steps, status


def _settled(history, settle_tol):
    """Outcome (fell, period 1, period 2, unsettled) and settle steps of each history: settled
    where its last state lies within ``settle_tol`` × max(|x|, 1) of the one a period before,
    and settling at the first section from which every later one stays that close to the final
    orbit's state of the same phase."""
    n, cap1, _ = history.shape
    cap = cap1 - 1
    alive = np.all(np.isfinite(history[:, cap]), axis=1)
    outcome = np.where(alive, _rb.UNSETTLED, _rb.FELL).astype(np.int8)
    settle = np.full(n, -1, _rb.steps_dtype(cap))
    last = history[:, cap]
    tol = settle_tol * np.maximum(np.abs(last), 1.0)
    for period in (1, 2):
        if cap < 2 * period:
            continue
        with np.errstate(invalid="ignore"):
            near = (outcome == _rb.UNSETTLED) & np.all(
                np.abs(last - history[:, cap - period]) <= tol, axis=1)
        if not near.any():
            continue
        outcome[near] = _rb.PERIOD_1 if period == 1 else _rb.PERIOD_2
        j = np.arange(cap + 1)
        ref = cap - ((cap - j) % period)
        X = history[near]
        bad = np.any(np.abs(X - X[:, ref]) > tol[near, None], axis=2)
        last_bad = cap - np.argmax(bad[:, ::-1], axis=1)
        settle[near] = np.where(bad.any(axis=1), last_bad + 1, 0)
    return outcome, settle


def _needs_state_section(model, what):
    check_model(model)
    if not model.section_is_state:
        raise ValueError(f"{what} of a {type(model).__name__} needs the implementation its package "
                         "registers (its section is not its whole state), and it registers none")


def _section_basin(model, axes, max_steps, settle_tol, start, map_options):
    """:func:`basin` of any model whose section is its state."""
    _needs_state_section(model, "basin")
    unknown = sorted(set(map_options) - {"progress"})
    if unknown:
        raise ValueError(f"{unknown[0]} applies to a runner's basin (a stability map); a "
                         f"{type(model).__name__}'s runs through its section map")
    check_integer("max_steps", max_steps, 4, 100_000)
    check_interval("settle_tol", settle_tol, 0.0, 0.1, closed="right", scalar=True)
    dims = tuple(axes)
    ys, vs = (np.atleast_1d(np.asarray(axes[n], float)) for n in dims)
    for name in dims:
        if name in (start or {}):
            raise ValueError(f"{name} is both an axis and a fixed start value")
    grid = section_states(model, coordinates={dims[0]: ys[:, None], dims[1]: vs[None, :]} | dict(start or {}),
                          what="basin's start")
    history, steps, status = _history(model, grid.reshape(-1, grid.shape[-1]), int(max_steps))
    outcome, settle = _settled(history, float(settle_tol))
    shape = (ys.size, vs.size)
    final = history[:, -1]
    units = {q.name: q.unit for q in model.section}
    data = {"outcome": (dims, outcome.reshape(shape), {"flag_values": [0, 1, 2, 3],
                        "flag_meanings": "fell period_1 period_2 unsettled"}),
            "steps": (dims, steps.reshape(shape)), "status": (dims, status.reshape(shape)),
            "settle_steps": (dims, settle.reshape(shape))}
    for i, q in enumerate(model.section):
        data[f"final_{q.name}"] = (dims, final[:, i].reshape(shape), {"units": q.unit})
    ds = xr.Dataset(data, coords={dims[0]: (dims[0], ys, {"units": units[dims[0]]}),
                                  dims[1]: (dims[1], vs, {"units": units[dims[1]]})},
                    attrs={"method": "basin", "max_steps": int(max_steps),
                           "settle_tol": float(settle_tol), "model": repr(model)})
    found: list[Gait] = []
    index = np.full(outcome.size, -1, np.int16)
    if not model.conservative:
        from .stability.gaits import _same_gait

        names = [q.name for q in model.section]
        for flat in np.flatnonzero((outcome == _rb.PERIOD_1) | (outcome == _rb.PERIOD_2)):
            g = find_gait(model, period=int(outcome[flat]), **dict(zip(names, map(float, final[flat]))))
            if not g.converged:
                continue
            match = next((k for k, h in enumerate(found) if _same_gait(h, g, 1e-6)), None)
            if match is None:
                found.append(g)
                match = len(found) - 1
            index[flat] = match
    ds["gait_index"] = (dims, index.reshape(shape), {"long_name": "index of the gait reached (-1: none)"})
    for i, q in enumerate(model.section):
        ds[f"gait_{q.name}"] = ("gait", [float(g.coordinates[i]) for g in found], {"units": q.unit})
    ds["gait_period"] = ("gait", np.array([g.period for g in found], np.int8))
    ds["gait_stable"] = ("gait", np.array([int(g.stable) for g in found], np.int8))
    return ds


def _disturbed(model, x, names, push, ground):
    """The gait's state pushed (speed + push) over a raised ground (apex height - ground)."""
    x = np.array(x, float)
    for needed, amount in (("apex_height", ground), ("speed", push)):
        if amount and needed not in names:
            raise ValueError(f"this model's section ({', '.join(names)}) has no {needed} to disturb")
    if "apex_height" in names:
        x[names.index("apex_height")] -= ground
    if "speed" in names:
        x[names.index("speed")] += push
    return x


def _section_recovery(gait, push, ground, tol, max_steps):
    """:func:`recovery_steps` of any model whose section is its state: its section map from
    the disturbed state, settled as in :func:`basin`."""
    from .stability.gaits import _coordinates

    model = gait.model
    _needs_state_section(model, "recovery_steps")
    names = [q.name for q in model.section]
    x0 = _disturbed(model, _coordinates(gait), names, push, ground)
    if not all(q.contains(v) for q, v in zip(model.section, x0)):
        return -1
    history, _, _ = _history(model, x0[None], max_steps)
    outcome, settle = _settled(history, tol)
    return int(settle[0]) if outcome[0] in (_rb.PERIOD_1, _rb.PERIOD_2) else -1


def _on_level(model, x, names, level):
    """``x`` with its speed moved onto the energy level (a conservative model), by the secant
    method on ``energy``; None where the level has no such state."""
    from scipy.optimize import newton

    i = names.index("speed")

    def off(v):
        z = x.copy()
        z[i] = v
        return float(model.energy(*z)) - level

    try:
        v = float(newton(off, x[i], maxiter=50, tol=1e-12))
    except (RuntimeError, ArithmeticError):
        return None
    if not (np.isfinite(v) and model.section[i].contains(v) and abs(off(v)) < 1e-9 * max(1.0, abs(level))):
        return None
    z = x.copy()
    z[i] = v
    return z


def _section_extent(model, gait, max_steps, resolution, samples):
    """:func:`basin_extent` of any model whose section is its state and has an apex height."""
    from .stability.gaits import _coordinates

    _needs_state_section(model, "basin_extent")
    names = [q.name for q in model.section]
    if "apex_height" not in names:
        raise ValueError(f"basin_extent perturbs the apex height; this model's section "
                         f"({', '.join(names)}) has none")
    if model.conservative and "speed" not in names:
        raise ValueError("basin_extent of a conservative model keeps the energy through its speed; "
                         f"this model's section ({', '.join(names)}) has none")
    i = names.index("apex_height")
    x_star = _coordinates(gait)
    y_star = float(x_star[i])
    res = 1e-3 * max(y_star, 1e-9) if resolution is None else float(
        check_positive("resolution", resolution, "m", scalar=True))
    level = float(model.energy(*x_star)) if model.conservative else None
    orbit = [x_star]
    for _ in range(gait.period - 1):
        orbit.append(model.section_map(orbit[-1][None], steps=1).states[0])
    orbit = np.array(orbit)
    low = max(float(model.section[i].low), 0.0)

    def starts(d, direction):
        out = []
        for amount in np.atleast_1d(d):
            x = x_star.copy()
            x[i] = y_star + direction * amount
            if level is not None:
                x = _on_level(model, x, names, level)
            out.append(np.full(x_star.size, np.nan) if x is None else x)
        return np.array(out)

    def returns(d, direction):
        x = starts(d, direction)
        ok = np.all(np.isfinite(x), axis=1)
        back = np.zeros(len(x), bool)
        if ok.any():
            history, steps, _ = _history(model, x[ok], int(max_steps))
            last = history[:, -1]
            tol = 1e-3 * np.maximum(np.abs(orbit), 1.0)
            near = np.zeros(last.shape[0], bool)
            for point, t in zip(orbit, tol):
                near |= np.all(np.abs(last - point) <= t, axis=1)
            back[ok] = (steps == max_steps) & near
        return back

    def extent(direction):
        end = y_star if direction > 0 else y_star - low
        if end <= 0:
            return 0.0
        d = np.linspace(0.0, end, samples + 1)[1:]
        if direction < 0:
            d = d[:-1] if low == 0.0 else d  # (an apex at height 0 is no state)
        ok = returns(d, direction)
        if ok.all():
            return float(d[-1])
        first = int(np.argmin(ok))
        lo, hi = (float(d[first - 1]) if first else 0.0), float(d[first])
        while hi - lo > res:
            mid = 0.5 * (lo + hi)
            if returns(mid, direction)[0]:
                lo = mid
            else:
                hi = mid
        return lo

    up, down = extent(+1), extent(-1)
    return BasinExtent(gait, up, down, y_star + up, y_star - down, res)


def _start_state(model, start):
    """A start's section state: a Gait of the model, or a number per coordinate."""
    if isinstance(start, Gait):
        if start.model is not model and start.model != model:
            raise ValueError("start gait belongs to another model")
        from .stability.gaits import _coordinates

        return _coordinates(start)
    names = [q.name for q in model.section]
    try:
        x = np.asarray(start, float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"start must be a Gait or a number per coordinate ({', '.join(names)}); "
                         f"got {start!r}") from None
    if x.size != len(names):
        raise ValueError(f"start must be a Gait or a number per coordinate ({', '.join(names)}); "
                         f"got {start!r}")
    for q, v in zip(model.section, x):
        q.check(v)
    return x


def _section_rough_runs(model, x0, _unused, sigma, trials, max_steps, seed, patch):
    """:func:`rough_ground`'s runs of any model whose section is its state: each section over
    ground at a height h drawn from N(0, σ²) is the section map from the apex height above h
    (``apex_height - h``), h added back after; one batch per section over the runs still going."""
    if patch is not None:
        raise ValueError("patch applies to the controlled hopper's terrain; another model's ground "
                         "changes under each section")
    i = [q.name for q in model.section].index("apex_height")
    rng = np.random.default_rng(seed)
    X = np.repeat(np.asarray(x0, float)[None], trials, axis=0)
    steps = np.full(trials, max_steps, _rb.steps_dtype(max_steps))
    status = np.zeros(trials, np.int8)
    live = np.arange(trials)
    k = 0
    try:
        for k in range(max_steps):
            if not live.size:
                break
            h = rng.normal(0.0, sigma, trials)[live]
            start = X.copy()
            start[:, i] -= h
            out = model.section_map(start, steps=1)
            ok = np.all(np.isfinite(out.states), axis=1)
            steps[live[~ok]], status[live[~ok]] = k, np.asarray(out.status)[~ok]
            X = out.states[ok]
            X[:, i] += h[ok]
            live = live[ok]
    except KeyboardInterrupt:  # Ctrl-C: every run censored where it got to
        steps[live] = k
        return steps, status, True, k
    return steps, status, False, max_steps
