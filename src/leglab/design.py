"""Design comparison and search, for legs (built on stability maps) and for the controlled
hopper (built on its maps and studies).

Designs are compared in the plane of angle of attack against stiffness
normalised as k10% (``F(0.9 L0)/(0.1 L0)``), so that a telescopic spring, a
knee spring and a pantograph spring of equal k10% are equally stiff at 10 %
compression.  A design's score at a speed is the fraction of that plane where
the runner is (potentially) stable; its minimal stable speed is the slowest
speed with any stable point.
"""

from __future__ import annotations

import math
import time

import numpy as np
import xarray as xr

from ._validate import check_interval
from ._version import __version__
from .control import studies
from .legs import Pantograph, TwoSegment
from .model import check_model
from .runner import SpringMass
from .sweep import stability_map

__all__ = ["compare_designs", "design_search", "search_pantograph", "search_two_segment", "CHEETAH",
           "DESIGN_BOUNDS", "DESIGN_CLAIMS"]

#: The Cheetah's scale (seed): leg length 0.16 m, half the robot's mass.
CHEETAH = {"rest_length": 0.16, "mass": 0.5}


def _plane(alpha_deg, k10):
    return {"angle_of_attack": np.radians(np.asarray(alpha_deg, dtype=float)),
            "k10": np.asarray(k10, dtype=float)}


def _stable(ds):
    if "stable" in ds:
        return ds["stable"] == 1
    return ds["steps"] >= ds.attrs["option_max_steps"]


def compare_designs(designs: dict, speeds, *, alpha_deg=None, k10=None, method="steps_to_fall",
                    apex_height=None, progress=None, robustness: bool = False,
                    sigma: float = 0.01, trials: int = 500) -> xr.Dataset:
    """Stable-region size of each design over α0 × k10% at each speed.

    Parameters
    ----------
    designs : dict
        ``{name: SpringMass}``; the stiffness of each is swept as k10%.
    speeds : array_like
        Start apex speeds (m/s), increasing.
    alpha_deg, k10 : array_like, optional
        The plane: angles in degrees (a human edge), k10% in N/m; defaults 40–89.5°
        and 50–2000 N/m in 40 steps each.
    method : {"steps_to_fall", "apex_map"}
    robustness : bool
        Also measure each design's own gait (at its α0 and k10%, the energy of each speed at
        the start apex height): ``basin_extent`` (up + down, m, :func:`leglab.basin_extent`)
        and ``mfpt`` (mean first-passage time over ground of σ = ``sigma`` × L0,
        ``trials`` runs of 100 steps, :func:`leglab.rough_ground`); NaN without a stable gait.

    Returns
    -------
    xarray.Dataset
        ``stable_fraction(design, speed)``, ``stable_alpha_range(design, speed)``
        (width of the widest stable band in α0 at any k10%, deg) and
        ``min_stable_speed(design)``.
    """
    if not designs:
        raise ValueError("designs must name at least one SpringMass")
    alpha_deg = np.linspace(40, 89.5, 40) if alpha_deg is None else alpha_deg
    k10 = np.linspace(50, 2000, 40) if k10 is None else k10
    speeds = np.asarray(speeds, dtype=float)
    check_interval("speeds", speeds, 0.0, math.inf, unit="m/s")
    started = time.perf_counter()
    fraction = np.zeros((len(designs), speeds.size))
    width = np.zeros_like(fraction)
    for d, (name, model) in enumerate(designs.items()):
        check_model(model, f"designs[{name!r}]")
        if not {"angle_of_attack", "k10"} <= set(model.parameters):
            raise ValueError(f"designs[{name!r}] must be a leglab.SpringMass (a model whose "
                             "parameters include angle_of_attack and k10, the plane the designs are "
                             f"compared in); got {model!r}")
        ds = stability_map(model, _plane(alpha_deg, k10) | {"speed": speeds}, method=method,
                           apex_height=apex_height, progress=progress)
        stable = _stable(ds)
        fraction[d] = stable.mean(("angle_of_attack", "k10")).values
        step = float(np.degrees(np.diff(ds["angle_of_attack"].values).mean())) if len(alpha_deg) > 1 else 0.0
        width[d] = (stable.sum("angle_of_attack").max("k10") * step).values
    min_speed = np.array([speeds[np.argmax(row > 0)] if np.any(row > 0) else np.nan for row in fraction])
    extra = {}
    if robustness:
        extent, mfpt = _robustness(designs, speeds, apex_height, sigma, trials)
        extra = {"basin_extent": (("design", "speed"), extent,
                                  {"units": "m", "long_name": "apex-height range from which the "
                                   "design's own gait recovers (up + down)"}),
                 "mfpt": (("design", "speed"), mfpt,
                          {"long_name": f"mean first-passage time on ground of σ = {sigma:g} L0",
                           "units": "steps"})}
    return xr.Dataset(
        {"stable_fraction": (("design", "speed"), fraction,
                             {"long_name": "fraction of the α0 × k10% plane that is stable"}),
         "stable_alpha_range": (("design", "speed"), width,
                                {"long_name": "widest stable band in α0 at one k10%", "units": "deg"}),
         "min_stable_speed": ("design", min_speed, {"units": "m/s"}), **extra},
        coords={"design": list(designs), "speed": ("speed", speeds, {"units": "m/s"})},
        attrs={"method": method, "alpha_deg_range": [float(np.min(alpha_deg)), float(np.max(alpha_deg))],
               "k10_range": [float(np.min(k10)), float(np.max(k10))], "leglab_version": __version__,
               "elapsed_s": time.perf_counter() - started})


def _robustness(designs, speeds, apex_height, sigma, trials):
    """Basin extent and MFPT of each design's stable gait at each speed (NaN if none)."""
    from .robustness import basin_extent, rough_ground
    from .stability import find_gait, fixed_points

    extent = np.full((len(designs), speeds.size), np.nan)
    mfpt = np.full_like(extent, np.nan)
    for d, model in enumerate(designs.values()):
        y0 = model.leg.rest_length if apex_height is None else apex_height
        for s, v in enumerate(speeds):
            if not model.conservative:
                continue
            stable = fixed_points(model, float(model.energy(y0, v))).stable
            if not stable:
                continue
            gait = find_gait(model, stable[0].apex_height, stable[0].speed)
            if not gait.converged:
                continue
            e = basin_extent(model, gait)
            extent[d, s] = e.up + e.down
            mfpt[d, s] = rough_ground(model, gait, sigma=sigma * model.leg.rest_length,
                                      trials=trials, max_steps=100).attrs["mfpt"]
    return extent, mfpt


def _score(model, speed, alpha_deg, k10, method, client=None, tolerances=None, survive=0.9,
           samples=64):
    """The stable fraction of the plane; with ``tolerances``, the fraction where at least
    ``survive`` of the designs sampled within them run stably."""
    if tolerances:
        ds = stability_map(model, _plane(alpha_deg, k10), method="tolerance", speed=speed,
                           tolerances=tolerances, trials=samples, progress=False, client=client)
        return float((ds["robust_fraction"] >= survive).mean())
    ds = stability_map(model, _plane(alpha_deg, k10), method=method, speed=speed, progress=False,
                       client=client)
    return float(_stable(ds).mean())


def search_pantograph(nu2, d14, preload, *, speed=1.25, rest_length=0.16, mass=0.5,
                      alpha_deg=None, k10=None, method="steps_to_fall", client=None,
                      tolerances=None, survive=0.9) -> xr.Dataset:
    """Stable fraction of the α0 × k10% plane over a grid of pantograph designs.

    With ``tolerances`` (as for ``stability_map(method="tolerance")``, e.g.
    ``{"k10": 0.1, "angle_of_attack": numpy.radians(2)}``) the objective is the stable area
    that survives them: the fraction of the plane where at least ``survive`` of 64 designs
    sampled within the tolerances run stably.

    Designs with ``d14 > 1 - ν2`` are impossible (the spring would attach beyond the
    segment) and get NaN.  The Cheetah defaults: L0 = 0.16 m, m = 0.5 kg,
    vx ≈ 1.25 m/s (Froude number 1).  ``client``: a Dask client whose cluster runs
    the maps (see :func:`leglab.stability_map`).
    """
    alpha_deg = np.linspace(40, 89.5, 34) if alpha_deg is None else alpha_deg
    k10 = np.linspace(50, 2000, 34) if k10 is None else k10
    nu2, d14, preload = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (nu2, d14, preload))
    score = np.full((nu2.size, d14.size, preload.size), np.nan)
    for i, n in enumerate(nu2):
        for j, d in enumerate(d14):
            if d > 1 - n:
                continue
            for k, p in enumerate(preload):
                leg = Pantograph.from_k10(500.0, rest_length=rest_length, nu2=n, d14=d, preload=p)
                score[i, j, k] = _score(SpringMass(leg, mass, math.radians(65)), speed, alpha_deg, k10,
                                        method, client, tolerances, survive)
    best = np.unravel_index(np.nanargmax(score), score.shape)
    return xr.Dataset(
        {"stable_fraction": (("nu2", "d14", "preload"), score,
                             {"long_name": "fraction of the α0 × k10% plane that is stable"})},
        coords={"nu2": nu2, "d14": d14, "preload": preload},
        attrs={"speed": speed, "rest_length": rest_length, "mass": mass, "method": method,
               "objective": "stable area surviving " + repr(tolerances) if tolerances else "stable area",
               "best_nu2": float(nu2[best[0]]), "best_d14": float(d14[best[1]]),
               "best_preload": float(preload[best[2]]), "best_stable_fraction": float(score[best]),
               "leglab_version": __version__})


def search_two_segment(rest_angle_deg, *, speed=1.25, rest_length=0.16, mass=0.5, alpha_deg=None,
                       k10=None, method="steps_to_fall", client=None) -> xr.Dataset:
    """Stable fraction of the α0 × k10% plane over knee rest angles (equal segments
    sized to the rest length); ``client`` as in :func:`search_pantograph`."""
    alpha_deg = np.linspace(40, 89.5, 34) if alpha_deg is None else alpha_deg
    k10 = np.linspace(50, 2000, 34) if k10 is None else k10
    angles = np.atleast_1d(np.asarray(rest_angle_deg, dtype=float))
    score = np.array([_score(SpringMass(TwoSegment.from_rest_length(rest_length, math.radians(a), k10=500.0),
                                        mass, math.radians(65)), speed, alpha_deg, k10, method,
                         client)
                      for a in angles])
    best = int(np.argmax(score))
    return xr.Dataset(
        {"stable_fraction": ("rest_angle_deg", score)},
        coords={"rest_angle_deg": ("rest_angle_deg", angles, {"units": "deg"})},
        attrs={"speed": speed, "rest_length": rest_length, "mass": mass, "method": method,
               "best_rest_angle_deg": float(angles[best]), "best_stable_fraction": float(score[best]),
               "leglab_version": __version__})


# --- the controlled hopper's design search (seed chapter 3) ------------------------------

#: the parameters :func:`design_search` varies by default and their ranges (SI units, radians)
DESIGN_BOUNDS = {"angle_of_attack": (math.radians(72.0), math.radians(76.0)),
                 "touchdown_length": (0.92 * 0.16, 0.99 * 0.16),
                 "rotational_stiffness": (0.5, 2.0), "rotational_damping": (0.005, 0.02),
                 "swing_fraction": (0.4, 0.8), "kp": (0.01, 0.1), "ki": (0.0, 0.03), "kd": (0.0, 0.1)}
#: the seed's claims as :func:`design_search` judges them: name, measured quantity, test
DESIGN_CLAIMS = (("energy_held", "energy_spread ≤ 5 mJ over the last 50 of 200 steps"),
                 ("step_sequence", "passes −1.5 cm at 5 m and +1.5 cm at 10 m"),
                 ("step_down", "survives a 3 cm step down"),
                 ("step_up", "survives a 1.5 cm step up"),
                 ("minimal_speed", "runs 40 steps from 0.7 m/s"),
                 ("sensing_error", "runs 60 steps with a ±1 % apex-speed error"))


def _pareto(step, speed):
    """Designs no other design beats in both the largest step down (larger) and the slowest
    start speed (lower), among those with both measured."""
    ok = np.isfinite(step) & np.isfinite(speed)
    front = np.zeros(step.size, bool)
    for i in np.flatnonzero(ok):
        better = ok & (step >= step[i]) & (speed <= speed[i]) & ((step > step[i]) | (speed < speed[i]))
        front[i] = not better.any()
    return front


def design_search(hopper=None, *, designs: int = 64, rounds: int = 2, bounds: dict | None = None,
                  seed: int = 0, start=None):
    """Search the hopper's parameters for configurations that meet the seed's chapter-3 claims
    together (:data:`DESIGN_CLAIMS`: energy held to 5 mJ, the ±1.5 cm step study, a 3 cm step
    down, a 1.5 cm step up, running from 0.7 m/s, a 1 % sensing error; every fall, the leg's
    compression limit included, fails a claim).

    Each round draws ``designs`` points (a scrambled Sobol sequence, ``scipy.stats.qmc``) in
    ``bounds`` (default :data:`DESIGN_BOUNDS`, around ``hopper``, default
    :func:`closest_seed_hopper`); each next round draws in a box half as wide around the best
    so far.  Every design runs all of its studies on the compiled closed loop, each study for
    the whole round in one batch (``leglab.sweep.hopper_maps``).

    Returns
    -------
    xarray.Dataset
        Along ``design``: the parameters, the measured ``energy_spread`` (J), ``steps``
        (of 200), ``step_sequence``, ``step_down``, ``step_up`` (m), ``minimal_speed`` (m/s),
        ``sensing_error`` (1: ran with 1 %), one ``meets_<claim>`` per claim, ``claims_met``,
        ``pareto`` (the trade-off front of the largest step down against the slowest start)
        and ``round``; ``attrs["best"]`` is the index of the best design (most claims met,
        then the largest step down, then the slowest start).
    """
    import json

    from scipy.stats import qmc

    start = studies.START if start is None else start

    from .control.hopper import run_batch, with_values
    from .sweep import hopper_maps as hm

    hopper = studies.closest_seed_hopper() if hopper is None else hopper
    bounds = dict(DESIGN_BOUNDS if bounds is None else bounds)
    for name, (lo, hi) in bounds.items():
        if name not in hm.UNITS or name in ("apex_height", "speed"):
            raise ValueError(f"bounds: {name!r} is not a hopper design parameter; valid names: "
                             f"{', '.join(n for n in hm.UNITS if n not in ('apex_height', 'speed'))}")
        if not lo < hi:
            raise ValueError(f"bounds[{name!r}] must be (low, high) with low < high; got ({lo!r}, {hi!r})")
    for name, value, low in (("designs", designs, 2), ("rounds", rounds, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    names = list(bounds)
    lows = np.array([bounds[n][0] for n in names], float)
    highs = np.array([bounds[n][1] for n in names], float)
    with_values(hopper, dict(zip(names, lows)))  # (both corners validated before any run)
    with_values(hopper, dict(zip(names, highs)))
    o = {m: hm.options(m, 1, None, None, None) for m in ("step_study", "largest_step", "minimal_speed")}
    sampler = qmc.Sobol(len(names), scramble=True, seed=seed)
    rows, measured, best = [], [], None
    for r in range(rounds):
        if best is None:
            lo, hi = lows, highs
        else:
            half = (highs - lows) / 2 ** (r + 1)
            lo, hi = np.maximum(lows, best - half), np.minimum(highs, best + half)
        points = qmc.scale(sampler.random(designs), lo, hi)
        hoppers = [with_values(hopper, dict(zip(names, map(float, p)))) for p in points]
        n = len(hoppers)
        y0, v0 = np.full(n, float(start[0])), np.full(n, float(start[1]))
        steady = run_batch(hoppers, y0, v0, steps=200)
        ran = steady.steps.values == 200
        spread = np.where(ran, np.ptp(steady.energy.values[:, -50:], axis=1), np.nan)
        study = hm.run_block("step_study", hoppers, y0, v0, None, None, o["step_study"])
        largest = hm.run_block("largest_step", hoppers, y0, v0, None, None, o["largest_step"])
        slowest = hm.run_block("minimal_speed", hoppers, y0, v0, None, None, o["minimal_speed"])
        sensing = run_batch(hoppers, y0, v0, steps=60, sensing_error=0.01, seed=seed).steps.values == 60
        m = {"steps": steady.steps.values, "energy_spread": spread, "step_sequence": study["passed"],
             "step_down": largest["step_down"], "step_up": largest["step_up"],
             "minimal_speed": slowest["minimal_speed"], "sensing_error": sensing.astype(np.int8),
             "round": np.full(n, r)}
        rows.append(points)
        measured.append(m)
        all_points = np.concatenate(rows)
        got = {k: np.concatenate([mm[k] for mm in measured]) for k in m}
        meets = _meets(got)
        score = np.stack(list(meets.values())).sum(axis=0)
        order = np.lexsort((np.nan_to_num(got["minimal_speed"], nan=np.inf),
                            np.nan_to_num(got["step_down"], nan=np.inf), -score))
        best = all_points[order[0]]
    units = {"energy_spread": "J", "step_down": "m", "step_up": "m", "minimal_speed": "m/s"}
    data = {n: ("design", all_points[:, i], {"units": hm.UNITS[n]}) for i, n in enumerate(names)}
    data |= {k: ("design", v, {"units": units.get(k, "")}) for k, v in got.items()}
    data |= {f"meets_{k}": ("design", v.astype(np.int8)) for k, v in meets.items()}
    data["claims_met"] = ("design", score.astype(np.int8))
    data["pareto"] = ("design", _pareto(-got["step_down"], got["minimal_speed"]).astype(np.int8))
    return xr.Dataset(data, coords={"design": np.arange(all_points.shape[0])},
                      attrs={"best": int(order[0]), "model": repr(hopper), "seed": seed,
                             "bounds": json.dumps({k: list(map(float, v)) for k, v in bounds.items()}),
                             "claims": json.dumps(dict(DESIGN_CLAIMS))})


def _meets(got):
    """Which of the seed's claims (:data:`DESIGN_CLAIMS`) each design meets."""
    with np.errstate(invalid="ignore"):
        return {"energy_held": (got["steps"] == 200) & (got["energy_spread"] <= studies.SEED_CLAIMS["energy_spread"]),
                "step_sequence": got["step_sequence"] == 1,
                "step_down": got["step_down"] <= studies.SEED_CLAIMS["step_down"],
                "step_up": got["step_up"] >= studies.SEED_CLAIMS["step_up"],
                "minimal_speed": got["minimal_speed"] <= studies.SEED_CLAIMS["minimal_speed"] + 1e-9,
                "sensing_error": got["sensing_error"] == 1}
