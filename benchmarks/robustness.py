"""Robustness timings, in one run: a 200 × 200 basin with a 50-step cap and 10,000
rough-ground runs of 100 steps, each as cost per simulated step against the per-step cost of
a SciPy ``solve_ivp`` reference (DOP853, the tests' SLIP step) timed in the same process.

Run: ``.venv/bin/python benchmarks/robustness.py``
"""

from __future__ import annotations

import math
import time

import numpy as np
from _common import ROOT  # noqa: F401  (puts the tests' references on the path)

import leglab
from test_contact import unilateral_step

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))


def scipy_step_cost(n=20):
    t = time.perf_counter()
    for i in range(n):
        unilateral_step(lambda L, dL: 20e3 * (1.0 - L), mass=80.0, angle=math.radians(68),
                        l_td=1.0, l_lo=1.0, apex_height=0.95 + 0.001 * i, speed=5.1)
    return (time.perf_counter() - t) / n


def main():
    leglab.basin(SLIP, np.linspace(0.93, 1.4, 8), np.linspace(4, 6, 8), progress=False)  # compile
    t_ref = scipy_step_cost()
    t = time.perf_counter()
    ds = leglab.basin(SLIP, np.linspace(0.93, 1.5, 200), np.linspace(3.5, 7.0, 200),
                      max_steps=50, progress=False)
    t_basin = time.perf_counter() - t
    steps_basin = int(ds.steps.sum())
    gait = leglab.find_gait(SLIP, 0.94, float(SLIP.speed_at(0.94, SLIP.energy(1.0, 5.0))))
    t = time.perf_counter()
    runs = leglab.rough_ground(SLIP, gait, sigma=0.002, trials=10_000, max_steps=100)
    t_rough = time.perf_counter() - t
    steps_rough = int(runs.steps.sum())
    print(f"SciPy solve_ivp reference: {t_ref * 1e3:.2f} ms per step")
    print(f"basin 200 × 200, 50-step cap: {t_basin:.2f} s, {steps_basin:,} steps, "
          f"{t_basin / steps_basin * 1e6:.2f} µs per step ({t_ref / (t_basin / steps_basin):,.0f}× SciPy)")
    print(f"rough ground 10,000 runs × ≤ 100 steps (σ = 2 mm, MFPT {runs.attrs['mfpt']:.3g}): "
          f"{t_rough:.2f} s, {steps_rough:,} steps, {t_rough / steps_rough * 1e6:.2f} µs per step "
          f"({t_ref / (t_rough / steps_rough):,.0f}× SciPy)")


if __name__ == "__main__":
    main()
