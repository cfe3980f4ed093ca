"""The Seyfarth et al. (2002) three-plane atlas: wall time, cost per step, scaling, SciPy ratio.

Three steps-to-fall maps at 200 × 200 points each, 25-step cap, start at apex
y0 = L0 (seed Fig. 2.9): α0 × k at vx0 = 5 m/s, vx0 × k at α0 = 68°, α0 × vx0
at k = 20 kN/m.  Prints the wall time with compiled kernels cached, µs per
simulated step, the speed-up from 1 to 2 threads, and on a 20 × 20 subset of
each plane the ratio to a plain SciPy ``solve_ivp`` steps-to-fall loop run in
this process (same start states, its own DOP853 at rtol 1e-10 with events).

Run: ``.venv/bin/python benchmarks/maps.py``
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np
from _common import best_time

import leglab
from reference import reference_for

REPEAT = 9
RUNNER = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))


def planes(n):
    alpha = np.radians(np.linspace(50, 80, n))
    k = np.linspace(5e3, 50e3, n)
    v = np.linspace(2.0, 12.0, n)
    return [
        ("alpha × k at vx0 = 5 m/s", {"angle_of_attack": alpha, "stiffness": k}, {"speed": 5.0}, RUNNER),
        ("vx0 × k at alpha = 68°", {"speed": v, "stiffness": k}, {}, RUNNER),
        ("alpha × vx0 at k = 20 kN/m", {"angle_of_attack": alpha, "speed": v}, {}, RUNNER),
    ]


def atlas(n):
    return [leglab.stability_map(runner, sweep, apex_height=1.0, progress=False, **fixed)
            for _, sweep, fixed, runner in planes(n)]


def simulated_steps(ds):
    """Steps integrated: the successful ones plus the failing one where the run fell."""
    return int(ds["steps"].sum() + (ds["status"] != 0).sum())


def scipy_steps_to_fall(runner, y, v, max_steps=25):
    n = 0
    steps = 0
    while n < max_steps:
        r = reference_for(runner, y, v, rtol=1e-10, atol=1e-12) if y >= runner.touchdown_height else {"ok": False}
        steps += 1
        if not r["ok"]:
            break
        y, v = r["apex_height"], r["speed"]
        n += 1
    return n, steps


def main():
    atlas(20)  # compile / load cached kernels
    walls = {1: [], 2: []}
    for _ in range(REPEAT):  # best of REPEAT, alternating, against the machine's noise
        for threads in (1, 2):
            numba.set_num_threads(threads)
            t = time.perf_counter()
            maps = atlas(200)
            walls[threads].append(time.perf_counter() - t)
    wall1, wall2 = min(walls[1]), min(walls[2])
    total = sum(simulated_steps(ds) for ds in maps)
    print("Seyfarth 2002 atlas, 3 × 200 × 200 points, 25-step cap")
    print(f"  simulated steps: {total:,}")
    print(f"  1 thread : {wall1:6.2f} s wall, {wall1 / total * 1e6:6.2f} µs per step")
    print(f"  2 threads: {wall2:6.2f} s wall, {wall2 / total * 1e6:6.2f} µs per step")
    print(f"  speed-up 1 → 2 threads: {wall1 / wall2:.2f}× (best of {REPEAT} each; all runs: "
          f"{', '.join(f'{a / b:.2f}' for a, b in zip(walls[1], walls[2]))})")
    for (name, *_), ds in zip(planes(200), maps):
        print(f"  {name}: {(ds['steps'] == 25).mean().item():.1%} of points reach 25 steps")

    print("\n20 × 20 subset against a plain SciPy solve_ivp loop (same process)")
    n_ours = n_ref = 0
    t_ref = 0.0
    t_ours = 0.0
    for name, sweep, fixed, runner in planes(20):
        ds = leglab.stability_map(runner, sweep, apex_height=1.0, progress=False, **fixed)
        t_ours += best_time(lambda: leglab.stability_map(runner, sweep, apex_height=1.0,
                                                         progress=False, **fixed), repeat=3)
        n_ours += simulated_steps(ds)
        a_name, b_name = sweep
        t = time.perf_counter()
        agree = 0
        for i, a in enumerate(sweep[a_name]):
            for j, b in enumerate(sweep[b_name]):
                point = {a_name: a, b_name: b, **fixed}
                r = runner
                if "angle_of_attack" in point:
                    r = r.replace(angle_of_attack=point["angle_of_attack"])
                if "stiffness" in point:
                    r = r.replace(leg=leglab.Telescopic(1.0, point["stiffness"]))
                count, steps = scipy_steps_to_fall(r, 1.0, point["speed"])
                n_ref += steps
                agree += count == int(ds["steps"].values[i, j])
        t_ref += time.perf_counter() - t
        print(f"  {name}: step counts agree at {agree}/400 points")
    per_ref = t_ref / n_ref
    per_ours = t_ours / n_ours
    print(f"  scipy : {per_ref * 1e6:8.1f} µs per step ({n_ref:,} steps)")
    print(f"  leglab: {per_ours * 1e6:8.2f} µs per step ({n_ours:,} steps, {numba.get_num_threads()} threads)")
    print(f"  ratio : {per_ref / per_ours:,.0f}× (the subset's leglab time includes the per-map set-up)")
    print(f"  ratio against the full atlas' cost per step: {per_ref / (wall2 / total):,.0f}×")


if __name__ == "__main__":
    main()
