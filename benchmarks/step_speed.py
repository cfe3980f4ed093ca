"""One step in leglab against a plain SciPy ``solve_ivp`` implementation, same process.

Prints, for the SLIP reference set (Seyfarth et al. 2002) and a Cheetah
pantograph case: time per step for SciPy (DOP853, rtol 1e-10, events,
closed-form flight) and for leglab (one call, and per step over a batch of
10,000 start states, single steps and 25-step runs), their ratios, and both
accuracies against a tight SciPy reference (rtol 1e-13).  Also the first-call
compile time with an empty numba cache.

Run: ``.venv/bin/python benchmarks/step_speed.py``
"""

from __future__ import annotations

import math

import numba
import numpy as np
from _common import best_time, cold_compile_seconds

import leglab
from reference import reference_for

CASES = {
    "SLIP reference (m 80 kg, L0 1 m, k 20 kN/m, 68°, y0 1 m, vx 5 m/s)": (
        leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68)), 1.0, 5.0),
    "Cheetah pantograph (ν2 0.5, d14 0.1, k10% 500 N/m, 2 % preload, 70°)": (
        leglab.SpringMass(leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1,
                                                     preload=0.02), 0.5, math.radians(70)),
        0.1531, 1.545),
}


def main():
    compile_s = cold_compile_seconds(
        "import leglab, math; r = leglab.SpringMass(leglab.Telescopic(1.0, 2e4), 80.0, 1.2);"
        "leglab.step(r, 1.0, 5.0); leglab.steps_to_fall(r, 1.0, 5.0)")
    print(f"first calls with an empty numba cache (import + compile + one step and one steps_to_fall): "
          f"{compile_s:.1f} s")
    for name, (runner, y0, v0) in CASES.items():
        tight = reference_for(runner, y0, v0, rtol=1e-13, atol=1e-15)
        base = reference_for(runner, y0, v0, rtol=1e-10, atol=1e-12)
        ours = leglab.step(runner, y0, v0)
        t_scipy = best_time(lambda: reference_for(runner, y0, v0, rtol=1e-10, atol=1e-12), repeat=5, number=3)
        t_one = best_time(lambda: leglab.step(runner, y0, v0), repeat=5, number=2000)
        n = 10_000
        rng = np.random.default_rng(0)
        ys = y0 * (1 + 0.01 * rng.random(n))
        vs = np.full(n, v0)
        runners = [runner]
        threads = numba.get_num_threads()
        t_batch = best_time(lambda: leglab.step(runners, ys, vs), repeat=10) / n
        runs = leglab.steps_to_fall(runners, ys, vs, max_steps=25)
        t_runs = best_time(lambda: leglab.steps_to_fall(runners, ys, vs, max_steps=25),
                           repeat=5) / max(int(np.sum(runs.steps)), 1)
        numba.set_num_threads(1)
        t_batch1 = best_time(lambda: leglab.step(runners, ys, vs), repeat=10) / n
        numba.set_num_threads(threads)
        print(f"\n{name}")
        print(f"  scipy solve_ivp DOP853 rtol 1e-10 : {t_scipy * 1e6:10.1f} µs/step   "
              f"|Δ apex| vs tight = {abs(base['apex_height'] - tight['apex_height']):.1e} m")
        print(f"  leglab.step, one call            : {t_one * 1e6:10.2f} µs/step   "
              f"|Δ apex| vs tight = {abs(ours.apex_height - tight['apex_height']):.1e} m")
        print(f"  leglab.step, batch of {n:,}     : {t_batch * 1e6:10.2f} µs/step   ({threads} threads; "
              f"{t_batch1 * 1e6:.2f} µs/step on 1 thread, {t_scipy / t_batch1:,.0f}×)")
        print(f"  leglab.steps_to_fall, same batch : {t_runs * 1e6:10.2f} µs/step   "
              f"({int(np.sum(runs.steps)):,} steps, as in the maps)")
        print(f"  speed-up: one call {t_scipy / t_one:,.0f}×, batch {t_scipy / t_batch:,.0f}×, "
              f"steps_to_fall batch {t_scipy / t_runs:,.0f}×; "
              f"batch/one-call cost per step {t_batch / t_one:.2f}")


if __name__ == "__main__":
    main()
