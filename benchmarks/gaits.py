"""Gait analysis timings, in one run: time per periodic gait with its multipliers (leglab.find_gait
against SciPy), time per continuation point (leglab.continue_gait, 200-point branch), and the
boundary curves' cost (leglab.stability_boundary) against the grid map of the same plane.

The SciPy side is written from the model directly: ``solve_ivp`` (DOP853, rtol 1e-12, unilateral
contact, the reference of ``tests/test_contact.py``) for the apex map, ``scipy.optimize.fsolve``
for P(z) = z and a central-difference Jacobian for the multipliers.  Both start from the same
guess, 3 % off the gait of a damped SLIP kept running by a pre-compressed landing.

Run: ``.venv/bin/python benchmarks/gaits.py``
"""

from __future__ import annotations

import math
import time

import numpy as np
from _common import ROOT  # noqa: F401  (puts the tests' references on the path)
from scipy.optimize import fsolve

import leglab
from test_contact import unilateral_step

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(70))
DAMPED = SLIP.replace(leg=leglab.Damped(SLIP.leg, 20.0), touchdown_length=0.97, liftoff_length=1.0)
GUESS = (1.03 * 0.9565304, 0.97 * 5.0185290)


def scipy_map(z):
    r = unilateral_step(lambda L, dL: 20e3 * (1.0 - L) - 20.0 * dL, mass=80.0, angle=math.radians(70),
                        l_td=0.97, l_lo=1.0, apex_height=z[0], speed=z[1])
    return np.array([r["apex_height"], r["speed"]])


def scipy_gait():
    z = fsolve(lambda z: scipy_map(z) - z, GUESS, xtol=1e-12)
    h = 1e-5
    J = np.column_stack([(scipy_map(z + [h, 0]) - scipy_map(z - [h, 0])) / (2 * h),
                         (scipy_map(z + [0, h]) - scipy_map(z - [0, h])) / (2 * h)])
    return z, np.linalg.eigvals(J)


def best_of(f, repeats, number=1):
    """The best time per call of ``f`` over ``repeats`` runs of ``number`` calls (the
    machine's other tenants only ever add time)."""
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(number):
            out = f()
        best = min(best, (time.perf_counter() - t) / number)
    return best, out


def main():
    leglab.find_gait(DAMPED, *GUESS)  # compile / load
    t_ours, ours = best_of(lambda: leglab.find_gait(DAMPED, *GUESS), repeats=7, number=50)
    t_diff, _ = best_of(lambda: leglab.find_gait(DAMPED, *GUESS, jacobian="differences"),
                        repeats=7, number=50)
    t_ref, (z, mult) = best_of(scipy_gait, repeats=3)
    print("damped SLIP (20 kN/m, 20 N·s/m, 70°, lands at 0.97 m), gait with multipliers")
    print(f"  scipy (solve_ivp + fsolve + differences): {t_ref * 1e3:9.1f} ms")
    print(f"  leglab.find_gait                        : {t_ours * 1e3:9.3f} ms "
          f"({ours.iterations} Newton iterations, variational Jacobian)")
    print(f"  leglab.find_gait(jacobian='differences'): {t_diff * 1e3:9.3f} ms")
    print(f"  ratio: {t_ref / t_ours:,.0f}×;  |Δ apex| {abs(ours.apex_height - z[0]):.1e} m, "
          f"|Δ multipliers| {np.max(np.abs(np.sort_complex(ours.multipliers) - np.sort_complex(mult))):.1e}")

    # continuation: the Seyfarth et al. (2002) SLIP in α0 at the energy of 5 m/s at y0 = L0
    slip = SLIP.replace(angle_of_attack=math.radians(68))
    energy = float(slip.energy(1.0, 5.0))
    gait = leglab.find_gait(slip, 0.94, float(slip.speed_at(0.94, energy)))
    leglab.continue_gait(gait, slip, "angle_of_attack", math.radians(69), max_points=5)
    t = time.perf_counter()
    branch = leglab.continue_gait(gait, slip, "angle_of_attack", math.radians(60), step=0.002,
                                  max_points=200, switch_period_doubling=False)
    t_branch = time.perf_counter() - t
    print("\ncontinuation of the SLIP gait in α0 (20 kN/m, 5 m/s at y0 = L0), step 0.2 % of the span")
    print(f"  {len(branch)} points in {t_branch:.3f} s: {t_branch / len(branch) * 1e3:.2f} ms per point, "
          f"bifurcations: {', '.join(b.kind for b in branch.bifurcations) or 'none'}")

    # boundary curves against the grid map (Seyfarth 2002 α0 × k plane, fixed energy)
    box = {"angle_of_attack": (math.radians(50), math.radians(80)), "stiffness": (5e3, 50e3)}
    t = time.perf_counter()
    curves = leglab.stability_boundary(slip, box, speed=5.0)
    t_curves = time.perf_counter() - t
    grid = {"angle_of_attack": np.linspace(*box["angle_of_attack"], 200),
            "stiffness": np.linspace(*box["stiffness"], 200)}
    t = time.perf_counter()
    leglab.stability_map(slip, grid, method="apex_map", speed=5.0, apex_height=1.0, samples=400,
                         progress=False)
    t_grid = time.perf_counter() - t
    print("\nstability boundary of the α0 × k plane (50-80°, 5-50 kN/m)")
    print(f"  fold and period-doubling curves ({curves.sizes['curve']}, "
          f"{int(np.isfinite(curves.stiffness).sum())} points): {t_curves:.2f} s")
    print(f"  200 × 200 fixed-energy grid map (400 samples per point): {t_grid:.2f} s")
    print(f"  ratio: the curves cost {t_curves / t_grid:.1%} of the grid map")


if __name__ == "__main__":
    main()
