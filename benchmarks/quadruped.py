"""The bounding quadruped's timings, in one run against a SciPy implementation of the same
model (``tests/reference_quadruped.py``: solve_ivp, DOP853, rtol 1e-12, every phase):

- a batched stride (apex to apex), per stride;
- a periodic gait with its multipliers (``leglab.find_gait``) against SciPy's ``fsolve`` on the
  reference's section map, with a central-difference Jacobian for the multipliers;
- a 200 × 200 map over the two touchdown angles, 25 apexes at most per point.

Run: ``.venv/bin/python benchmarks/quadruped.py``
"""

from __future__ import annotations

import math
import time

import numpy as np
from _common import best_time  # (puts the tests' references on the path)
from scipy.optimize import fsolve

import leglab
from reference_quadruped import reference_sections

SCOUT = leglab.scout_quadruped()
GAIT = np.array([0.36601298, 0.0, 1.09713396, -3.64879378])  # Scout II's bound (test_quadruped)
GUESS = GAIT + np.array([0.002, 0.0, 0.0, 0.02])


def scipy_map(x):
    """The reference's section map (a large residual where it falls: fsolve backs off)."""
    if not np.all(np.isfinite(x)):
        return np.full(4, 1e3)
    r = reference_sections(SCOUT, x, 1)
    return np.array(r["apex"]) if r["count"] == 1 else np.full(4, 1e3)


def scipy_gait():
    """P(x) = x on the energy level of the guess: apex height, pitch and pitch rate free, the
    speed from the energy (the trivial direction removed), then the 4 × 4 Jacobian."""
    e0 = SCOUT.energy(*GUESS)

    def full(u):
        y, th, w = u
        v = math.sqrt(max(2 * (e0 - SCOUT.mass * SCOUT.gravity * y - 0.5 * SCOUT.pitch_inertia * w * w)
                          / SCOUT.mass, 1e-12))
        return np.array([y, th, v, w])

    u = fsolve(lambda u: (scipy_map(full(u)) - full(u))[[0, 1, 3]], GUESS[[0, 1, 3]], xtol=1e-12)
    x = full(u)
    h = 1e-6
    J = np.column_stack([(scipy_map(x + h * e) - scipy_map(x - h * e)) / (2 * h) for e in np.eye(4)])
    return x, np.linalg.eigvals(J)


def main():
    print(f"machine: numba threads {leglab._jit.numba.get_num_threads()}")
    # strides
    n = 4096
    rng = np.random.default_rng(0)
    starts = GAIT + rng.normal(0.0, [0.002, 0.002, 0.01, 0.05], (n, 4))
    SCOUT.section_map(starts[:8])  # (compiled, or loaded from the cache)
    t_batch = best_time(lambda: SCOUT.section_map(starts), repeat=3) / n
    t0 = time.perf_counter()
    for s in starts[:20]:
        reference_sections(SCOUT, s, 1)
    t_scipy = (time.perf_counter() - t0) / 20
    print(f"stride, batch of {n}   : {t_batch * 1e6:8.1f} µs   SciPy {t_scipy * 1e3:7.2f} ms   "
          f"ratio {t_scipy / t_batch:8.0f}×")
    # gaits
    t_gait = best_time(lambda: leglab.find_gait(SCOUT, apex_height=GUESS[0], speed=GUESS[2],
                                                pitch=GUESS[1], pitch_rate=GUESS[3]), repeat=3)
    g = leglab.find_gait(SCOUT, apex_height=GUESS[0], speed=GUESS[2], pitch=GUESS[1], pitch_rate=GUESS[3])
    t0 = time.perf_counter()
    x, mu = scipy_gait()
    t_sg = time.perf_counter() - t0
    print(f"find_gait + multipliers : {t_gait * 1e3:8.2f} ms   SciPy {t_sg:7.2f} s    "
          f"ratio {t_sg / t_gait:8.0f}×   (gaits agree to "
          f"{np.max(np.abs(g.coordinates - x)):.1e}; largest |μ| {np.max(np.abs(g.multipliers)):.4f} "
          f"and {np.max(np.abs(mu)):.4f})")
    # the map
    angles = np.radians(np.linspace(65.0, 80.0, 200))
    t0 = time.perf_counter()
    ds = leglab.stability_map(SCOUT, {"front_angle": angles, "hind_angle": angles}, apex_height=GAIT[0],
                              speed=GAIT[2], start={"pitch": GAIT[1], "pitch_rate": GAIT[3]},
                              max_steps=25, progress=False)
    t_map = time.perf_counter() - t0
    print(f"200 × 200 angle map     : {t_map:8.2f} s    ({int((ds.steps == 25).sum())} points run 25 apexes)")


if __name__ == "__main__":
    main()
