"""Studies of the bounding quadruped: the seed's reduction (the quadruped's pronk against the
one-leg runner carrying half its mass) and a search for its bounds (docs/quadruped.md)."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .._validate import check_integer, check_positive
from .model import Quadruped

__all__ = ["pronk_reduction", "bound_search"]


def pronk_reduction(quadruped: Quadruped, runner_gait, inertias) -> xr.Dataset:
    """The quadruped's pronk against the one-leg runner: for each dimensionless pitch inertia
    J in ``inertias``, the pronk found from the runner's gait (apex height and speed, level
    body), its multipliers beside the runner's, and whether it is stable.

    The seed reduces the quadruped to one leg carrying half its mass.  With equal hips, legs
    and touchdown angles and a level body, the pronk is exactly that runner (the same apexes:
    each leg pair carries half the weight), and the runner's multiplier is among its own; what
    the reduction leaves out is the pitch, whose multiplier decides whether the pronk lasts.
    ``quadruped`` needs equal legs, hips and angles; ``runner_gait`` is a gait of the
    :class:`leglab.SpringMass` on one of its legs with half its mass.

    Returns
    -------
    xarray.Dataset
        Along ``dimensionless_inertia``: ``apex_height``, ``speed`` (of the pronk found),
        ``runner_multiplier``, ``pitch_multiplier`` (the other non-trivial one, real part;
        ``pitch_multiplier_imag``), ``spectral_radius`` and ``stable``; attrs: the runner's
        apex and multiplier, and ``stable_from``/``stable_to`` (the J window where it is
        stable, by bisection between the grid's points; NaN where none).
    """
    from ..stability.gaits import find_gait

    q = quadruped
    if not (q.front_leg == q.hind_leg and q.front_distance == q.hind_distance
            and q.front_angle == q.hind_angle and q.front_touchdown_length == q.hind_touchdown_length):
        raise ValueError("pronk_reduction needs equal legs, hips, angles and touchdown lengths "
                         "(the pronk of a symmetric body)")
    if not getattr(runner_gait, "converged", False):
        raise ValueError(f"runner_gait must be a converged gait of the one-leg runner; got {runner_gait!r}")
    inertias = np.asarray(check_positive("inertias", np.asarray(inertias, float)), float)
    lam = runner_gait.multipliers[~runner_gait.trivial]
    y0, v0 = runner_gait.apex_height, runner_gait.speed

    def pronk(J):
        return find_gait(q.replace(dimensionless_inertia=float(J)), apex_height=y0, speed=v0,
                         pitch=0.0, pitch_rate=0.0)

    rows = []
    for J in inertias:
        g = pronk(J)
        if not g.converged:
            rows.append((math.nan,) * 6 + (0,))
            continue
        mu = g.multipliers[~g.trivial]
        k = int(np.argmin(np.abs(mu - lam[0]))) if lam.size else 0
        other = np.delete(mu, k)
        pitch = other[np.argmax(np.abs(other))] if other.size else complex(math.nan)
        rows.append((g.coordinates[0], g.coordinates[2], mu[k].real, pitch.real, pitch.imag,
                     g.spectral_radius, int(g.stable)))
    data = np.array(rows, float)
    stable = data[:, 6] == 1

    def edge(i, j):
        """Where the spectral radius crosses 1 between grid points i and j (bisection)."""
        a, b = float(inertias[i]), float(inertias[j])
        fa = pronk(a).spectral_radius - 1.0
        for _ in range(40):
            m = 0.5 * (a + b)
            fm = pronk(m).spectral_radius - 1.0
            if not math.isfinite(fm):
                break
            if (fm > 0) == (fa > 0):
                a, fa = m, fm
            else:
                b = m
        return 0.5 * (a + b)

    lo = hi = math.nan
    where = np.flatnonzero(stable)
    if where.size:
        first, last = int(where[0]), int(where[-1])
        lo = edge(first - 1, first) if first > 0 else float(inertias[0])
        hi = edge(last, last + 1) if last + 1 < inertias.size else float(inertias[-1])
    dim = "dimensionless_inertia"
    return xr.Dataset(
        {"apex_height": (dim, data[:, 0], {"units": "m"}), "speed": (dim, data[:, 1], {"units": "m/s"}),
         "runner_multiplier": (dim, data[:, 2], {"long_name": "the runner's multiplier, in the pronk's"}),
         "pitch_multiplier": (dim, data[:, 3], {"long_name": "the pitch's multiplier, real part"}),
         "pitch_multiplier_imag": (dim, data[:, 4]),
         "spectral_radius": (dim, data[:, 5], {"long_name": "largest non-trivial multiplier modulus"}),
         "stable": (dim, data[:, 6].astype(np.int8))},
        coords={dim: (dim, inertias, {"long_name": "J = I / (m d_f d_h)"})},
        attrs={"runner_apex_height": y0, "runner_speed": v0,
               "runner_multiplier": float(lam[0].real) if lam.size else math.nan,
               "stable_from": lo, "stable_to": hi, "model": repr(q)})


def bound_search(quadruped: Quadruped, apex_height, speed, pitch, pitch_rate, *, starts: int = 2000,
                 max_steps: int = 20, tries: int = 12, seed: int = 0) -> list:
    """Periodic gaits of the quadruped near a box of apex states: ``starts`` random apexes in
    the box (ranges of each coordinate) run up to ``max_steps`` apexes (one batch); Newton
    (:func:`leglab.find_gait`, period 1 and 2) from the ``tries`` that last longest; the
    distinct converged gaits, sorted by their largest multiplier."""
    from ..stability.gaits import _same_gait, find_gait

    check_integer("starts", starts, 1)
    check_integer("max_steps", max_steps, 1)
    check_integer("tries", tries, 1)
    rng = np.random.default_rng(seed)
    box = [np.asarray(r, float) for r in (apex_height, pitch, speed, pitch_rate)]
    for name, r in zip(("apex_height", "pitch", "speed", "pitch_rate"), box):
        if r.shape != (2,) or not r[0] < r[1]:
            raise ValueError(f"{name} must be a range (low, high) with low < high; got {r.tolist()}")
    x = np.column_stack([rng.uniform(r[0], r[1], starts) for r in box])
    run = quadruped.section_map(x, steps=max_steps)
    order = np.argsort(-run.steps, kind="stable")[:tries]
    found = []
    for i in order:
        if run.steps[i] < 2:
            continue
        for period in (1, 2):
            g = find_gait(quadruped, apex_height=x[i, 0], pitch=x[i, 1], speed=x[i, 2],
                          pitch_rate=x[i, 3], period=period)
            if g.converged and not any(_same_gait(h, g, 1e-6) for h in found):
                found.append(g)
    return sorted(found, key=lambda g: g.spectral_radius)
