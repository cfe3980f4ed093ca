"""Steps per second of the controlled hopper against a plain SciPy implementation.

The same model (the configuration closest to seed Table 3.3: α0 74°, k_rot 1 N·m/rad,
relative damper, the motor replaying the previous stance, PID energy control) written directly with ``solve_ivp`` (DOP853, rtol 1e-10, terminal
events), run in this process for the same number of steps from the same apex;
prints steps per second for both, the ratio and the largest apex difference.

Run: ``.venv/bin/python benchmarks/hopper_speed.py``
"""

from __future__ import annotations

import time

import numpy as np
from _common import ROOT  # noqa: F401  (puts the tests' references on the path)

from leglab.control import closest_seed_hopper, run
from reference_hopper import scipy_hopper

STEPS = 30


def main():
    hopper = closest_seed_hopper()
    run(hopper, 0.155, 1.0, steps=3)  # compile / load
    t = time.perf_counter()
    ours = run(hopper, 0.155, 1.0, steps=STEPS, dt=1.0)
    t_ours = time.perf_counter() - t
    t = time.perf_counter()
    ref = scipy_hopper(hopper, 0.155, 1.0, STEPS)
    t_ref = time.perf_counter() - t
    n = min(ours.steps.sizes["step"], ref.size)
    diff = np.max(np.abs(ours.steps.apex_height.values[:n] - ref[:n]))
    print(f"controlled hopper, {n} steps")
    print(f"  scipy solve_ivp : {n / t_ref:10.0f} steps/s")
    print(f"  leglab          : {n / t_ours:10.0f} steps/s  (per-step Python loop, compiled phases)")
    print(f"  ratio           : {t_ref / t_ours:10.1f}×;  largest apex difference {diff:.1e} m")


if __name__ == "__main__":
    main()
