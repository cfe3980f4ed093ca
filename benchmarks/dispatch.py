"""What a call from Python into a compiled kernel costs, by how its arguments come.

Why ``leglab.engine.step.step_kernel`` (what ``leglab.step`` calls) and the hopper's
``integrate_phase`` keep flat arguments while the other kernels take named tuples
(docs/developing.md): numba's dispatcher types every argument of a call from Python, and a
tuple costs more to type than the arrays and numbers in it.  Prints the time per call of a
trivial kernel with seven flat arguments and with four of them in a named tuple (made
once, or made for each call), and their ratios, in this process, against a real single step
(``leglab.step``).

Run: ``.venv/bin/python benchmarks/dispatch.py``
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from _common import best_time
from numba import njit

import leglab


class Runner(NamedTuple):
    row: np.ndarray
    aux: np.ndarray
    rtol: float
    atol: float


@njit
def flat(row, aux, rtol, atol, a, b, c):
    return row[0] + rtol + a


@njit
def grouped(runner, a, b, c):
    return runner.row[0] + runner.rtol + a


def main(calls: int = 20_000) -> None:
    row, aux = np.ones(30), np.ones(3)
    runner = Runner(row, aux, 1e-10, 1e-12)
    flat(row, aux, 1e-10, 1e-12, 1.0, 2.0, 3.0)
    grouped(runner, 1.0, 2.0, 3.0)
    slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
    leglab.step(slip, 1.0, 5.0)
    times = {
        "flat, 7 arguments": best_time(lambda: flat(row, aux, 1e-10, 1e-12, 1.0, 2.0, 3.0),
                                       number=calls),
        "named tuple (made once) + 3": best_time(lambda: grouped(runner, 1.0, 2.0, 3.0),
                                                 number=calls),
        "named tuple (made per call) + 3": best_time(
            lambda: grouped(Runner(row, aux, 1e-10, 1e-12), 1.0, 2.0, 3.0), number=calls),
    }
    step = best_time(lambda: leglab.step(slip, 1.0, 5.0), number=calls // 10)
    base = times["flat, 7 arguments"]
    print(f"{'call of a trivial kernel':34s} {'µs':>7s} {'× flat':>7s} {'extra / step':>13s}")
    for name, t in times.items():
        print(f"{name:34s} {t * 1e6:7.3f} {t / base:7.2f} {(t - base) / step:12.1%}")
    print(f"{'one leglab.step (SLIP), for scale':34s} {step * 1e6:7.3f}")


if __name__ == "__main__":
    main()
