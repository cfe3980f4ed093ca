"""leglab from several Python threads: fixed-point searches on one and on two threads.

Each call (``leglab.fixed_points`` on the Cheetah leg, about a millisecond) runs in
compiled code that releases the GIL, so a thread pool of two runs two at a time.
Prints the time of 48 calls in a row, the time on a pool of two threads, and the
speed-up (the issue's target: at least 1.6 on this 2-core machine).

Run: ``.venv/bin/python benchmarks/threads.py``
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

from _common import best_time

import leglab

RUNNER = leglab.SpringMass(leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1),
                           0.5, math.radians(65))
ENERGIES = [RUNNER.energy(0.16, 1.3 + 0.005 * k) for k in range(48)]


def call(energy):
    return leglab.fixed_points(RUNNER, energy)


def main():
    call(ENERGIES[0])  # compile
    serial = best_time(lambda: [call(e) for e in ENERGIES], repeat=5)
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(call, ENERGIES))
        pooled = best_time(lambda: list(pool.map(call, ENERGIES)), repeat=5)
    n = len(ENERGIES)
    print(f"fixed_points, {n} calls: serial {serial * 1e3:.1f} ms ({serial / n * 1e3:.2f} ms each), "
          f"two threads {pooled * 1e3:.1f} ms; speed-up {serial / pooled:.2f}x")


if __name__ == "__main__":
    main()
