"""Leg-design comparison and search, built on stability maps.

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
from .legs import Pantograph, TwoSegment
from .runner import SpringMass
from .sweep import stability_map

__all__ = ["compare_designs", "search_pantograph", "search_two_segment", "CHEETAH"]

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
        if not isinstance(model, SpringMass):
            raise ValueError(f"designs[{name!r}] must be a leglab.SpringMass; got {model!r}")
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
