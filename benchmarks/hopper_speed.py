"""Steps per second of the controlled hopper against a plain SciPy implementation.

The same model (the configuration closest to seed Table 3.3: α0 74°, k_rot 1 N·m/rad,
relative damper, the motor replaying the previous stance, PID energy control) written directly
with ``solve_ivp`` (DOP853, rtol 1e-10, terminal events; ``tests/reference_hopper.py``), run in
this process for the same number of steps from the same apex. Prints steps per second of:
SciPy; leglab's Python step loop (pluggable controllers, sampled trajectory); the compiled
closed loop (``run(..., trajectory=False)``) on one thread; and a batch of 64 hoppers on all
threads (``run_batch``), with the ratios and the largest apex difference. Best of several runs
on each side (the machine's other tenants only add time).

Run: ``.venv/bin/python benchmarks/hopper_speed.py``
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np
from _common import ROOT  # noqa: F401  (puts the tests' references on the path)

from leglab.control import closest_seed_hopper, run, run_batch
from reference_hopper import scipy_hopper

STEPS = 30


def best(f, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def main():
    hopper = closest_seed_hopper()
    run(hopper, 0.155, 1.0, steps=3)  # compile / load
    run(hopper, 0.155, 1.0, steps=3, trajectory=False)
    batch = [hopper.replace(angle_of_attack=math.radians(a)) for a in np.linspace(73.9, 74.1, 64)]
    run_batch(batch[:2], 0.155, 1.0, steps=3)
    t_py, ours = best(lambda: run(hopper, 0.155, 1.0, steps=STEPS, dt=1.0), 5)
    t_loop, loop = best(lambda: run(hopper, 0.155, 1.0, steps=STEPS, trajectory=False), 7)
    t_batch, ds = best(lambda: run_batch(batch, 0.155, 1.0, steps=STEPS), 3)
    t_ref, ref = best(lambda: scipy_hopper(hopper, 0.155, 1.0, STEPS), 2)
    n = min(ours.steps.sizes["step"], ref.size)
    diff = np.max(np.abs(ours.steps.apex_height.values[:n] - ref[:n]))
    same = np.array_equal(loop.steps.apex_height.values, ours.steps.apex_height.values)
    n_batch = int(np.isfinite(ds.apex_height.values).sum())
    per_ref = t_ref / n
    print(f"controlled hopper, {n} steps; {numba.get_num_threads()} threads for the batch")
    print(f"  scipy solve_ivp             : {1 / per_ref:10.0f} steps/s")
    print(f"  leglab, Python step loop    : {n / t_py:10.0f} steps/s  {t_ref / t_py:7.0f}×")
    print(f"  leglab, compiled loop       : {n / t_loop:10.0f} steps/s  {t_ref / t_loop:7.0f}×  "
          f"(same apexes as the Python loop: {same})")
    print(f"  leglab, batch of {len(batch)} hoppers : {n_batch / t_batch:10.0f} steps/s  "
          f"{per_ref * n_batch / t_batch:7.0f}×")
    print(f"  largest apex difference to SciPy: {diff:.1e} m")


if __name__ == "__main__":
    main()
