"""Steps per second of the controlled hopper against a plain SciPy implementation.

The same model (the configuration closest to seed Table 3.3: α0 74°, k_rot 1 N·m/rad,
relative damper, the motor replaying the previous stance, PID energy control) written directly
with ``solve_ivp`` (DOP853, rtol 1e-10, terminal events; ``tests/reference_hopper.py``), run in
this process for the same number of steps from the same apex. Prints steps per second of:
SciPy; leglab's Python step loop (pluggable controllers, sampled trajectory); the compiled
closed loop (``run(..., trajectory=False)``) on one thread; and a batch of 64 hoppers on all
threads (``run_batch``), with the ratios and the largest apex difference; and the compiled loop
over 200 steps, where ``run()``'s own fixed set-up weighs less. Each is measured once
in each of five rounds, SciPy's too, and the best of each is taken: the machine's other tenants
only add time, and a burst of theirs then slows one round of one measurement, not all of it.
Each batch is of hoppers made anew, so that no hopper's caches are warm from an earlier run.

Then where a step's time goes: the last flight and stance of a steady run, each integrated alone
on the phase kernel (``leglab.control._kernels.integrate_phase``) as the compiled loop does it,
with the steps tried and rejected (the flight's: its swing's Taylor series steps, none
rejected; the stance's: the driver's), the stance sampled for the stance motor's table,
and the table made from the samples (``set_replay``).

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
LONG = 200  # the compiled loop's steps per run, once more


ROUNDS = 5  # every measurement once per round, the rounds one after another


def best(f, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def fresh_batch(hopper):
    """64 hoppers made anew (each run_batch of the benchmark gets its own: none of the caches a
    hopper keeps, its passive runner and rows, is warm from an earlier run)."""
    return [hopper.replace(angle_of_attack=math.radians(a)) for a in np.linspace(73.9, 74.1, 64)]


def main():
    hopper = closest_seed_hopper()
    run(hopper, 0.155, 1.0, steps=3)  # compile / load
    run(hopper, 0.155, 1.0, steps=3, trajectory=False)
    run_batch(fresh_batch(hopper)[:2], 0.155, 1.0, steps=3)
    # the rounds interleave SciPy and leglab: a burst of the machine's other tenants slows one
    # round's measurement of one of them, and the best of each over the rounds leaves it out
    t_py = t_loop = t_batch = t_long = t_ref = math.inf
    for _ in range(ROUNDS):
        t, ref = best(lambda: scipy_hopper(hopper, 0.155, 1.0, STEPS), 1)
        t_ref = min(t_ref, t)
        t, ours = best(lambda: run(hopper, 0.155, 1.0, steps=STEPS, dt=1.0), 1)
        t_py = min(t_py, t)
        t, loop = best(lambda: run(hopper, 0.155, 1.0, steps=STEPS, trajectory=False), 2)
        t_loop = min(t_loop, t)
        batch = fresh_batch(hopper)
        t, ds = best(lambda: run_batch(batch, 0.155, 1.0, steps=STEPS), 1)
        t_batch = min(t_batch, t)
        t, long = best(lambda: run(hopper, 0.155, 1.0, steps=LONG, trajectory=False), 5)
        t_long = min(t_long, t)
    n = min(ours.steps.sizes["step"], ref.size)
    diff = np.max(np.abs(ours.steps.apex_height.values[:n] - ref[:n]))
    same = np.array_equal(loop.steps.apex_height.values, ours.steps.apex_height.values)
    n_batch = int(np.isfinite(ds.apex_height.values).sum())
    per_ref = t_ref / n
    print(f"controlled hopper, {n} steps; {numba.get_num_threads()} threads for the batch; best of "
          f"{ROUNDS} interleaved rounds each")
    print(f"  scipy solve_ivp             : {1 / per_ref:10.0f} steps/s")
    print(f"  leglab, Python step loop    : {n / t_py:10.0f} steps/s  {t_ref / t_py:7.0f}×")
    print(f"  leglab, compiled loop       : {n / t_loop:10.0f} steps/s  {t_ref / t_loop:7.0f}×  "
          f"(same apexes as the Python loop: {same})")
    print(f"  leglab, batch of 64 hoppers : {n_batch / t_batch:10.0f} steps/s  "
          f"{per_ref * n_batch / t_batch:7.0f}×")
    n_long = long.steps.sizes["step"]
    print(f"  leglab, compiled loop, {n_long} steps (run()'s own set-up shared by more steps): "
          f"{n_long / t_long:.0f} steps/s, {per_ref * n_long / t_long:.0f}× SciPy's cost per step")
    print(f"  largest apex difference to SciPy: {diff:.1e} m")
    phases(hopper)


class _Recorder:
    """Stands in for the phase kernel and keeps a copy of each call's arguments."""

    def __init__(self, kernel):
        self.kernel, self.calls = kernel, []

    def __getattr__(self, name):  # (the kernel's own attributes: its compile notice asks them)
        return getattr(self.kernel, name)

    def __call__(self, *args):
        self.calls.append([a.copy() if isinstance(a, np.ndarray) else a for a in args])
        return self.kernel(*args)


def phases(hopper, repeats=2000):
    """Kernel time of the last flight and stance of a 30-step run, each called alone."""
    from leglab.control import _kernels as k
    from leglab.control import _layout as H
    from leglab.control._loop import set_replay
    from leglab.engine import driver

    recorder = _Recorder(k.integrate_phase)
    k.integrate_phase = recorder
    try:
        run(hopper, 0.155, 1.0, steps=STEPS, dt=1.0)
    finally:
        k.integrate_phase = recorder.kernel
    flight = next(c for c in reversed(recorder.calls) if c[0][H.PHASE] == H.FLIGHT)
    stance = next(c for c in reversed(recorder.calls) if c[0][H.PHASE] == H.STANCE)
    ws = k.workspace()

    def timed(call, sample_dt, repeats):
        p, aux, y0, t_max, rtol, atol, _, buf_t, buf_y = call[:9]
        t = time.perf_counter()
        for _ in range(repeats):
            k.integrate_phase(p, aux, y0, t_max, rtol, atol, sample_dt, buf_t, buf_y, ws)
        return (time.perf_counter() - t) / repeats * 1e6

    def counts(call, sample_dt):
        p, aux, y0, t_max, rtol, atol, _, buf_t, buf_y = call[:9]
        out = k.integrate_phase(p, aux, y0, t_max, rtol, atol, sample_dt, buf_t, buf_y, ws)
        return out[2], ws.scalars[driver.S_N_STEPS], ws.scalars[driver.S_N_REJECTED]

    # the stance with and without its samples in alternate rounds, the best of each: their
    # difference is the sampling's cost, not the machine's changes between two measurements
    rounds = 10
    us_flight = us_stance = us_sampled = math.inf
    for _ in range(rounds):
        us_flight = min(us_flight, timed(flight, 0.0, repeats // 4))
        us_stance = min(us_stance, timed(stance, 0.0, repeats // 4))
        us_sampled = min(us_sampled, timed(stance, stance[6], repeats // 4))
    print(f"where a step's time goes (one phase alone, best of {rounds} alternated rounds of "
          f"{repeats // 4:,} calls from Python, about 0.5 µs each):")
    _, tried, rejected = counts(flight, 0.0)
    print(f"  flight                       : {us_flight:6.1f} µs  ({tried:.0f} series steps in the swing, "
          f"{rejected:.0f} rejected)")
    _, tried, rejected = counts(stance, 0.0)
    print(f"  stance                       : {us_stance:6.1f} µs  ({tried:.0f} steps, {rejected:.0f} rejected)")
    n, _, _ = counts(stance, stance[6])
    print(f"  stance sampled for the table : {us_sampled - us_stance:6.1f} µs more ({n} samples)")
    p, aux, buf_t, buf_y = stance[0].copy(), stance[1].copy(), stance[7], stance[8]
    seconds, _ = best(lambda: [set_replay(p, aux, buf_t, buf_y, n, 1) for _ in range(repeats)], 3)
    print(f"  the table from the samples   : {seconds / repeats * 1e6:6.1f} µs")


if __name__ == "__main__":
    main()
