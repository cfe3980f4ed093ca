"""Cold start: what a new user waits for, in fresh interpreters with an empty numba cache.

Each line is one new process (import included) doing one first thing: a single step, a
100-point steps-to-fall batch, a fixed-point search, a controlled-hopper run, or compiling
every kernel family ahead in parallel processes (``leglab compile``).  The kernels compile on first use, and only those the call
needs (see docs/performance.md, "Cold start: numba's typing").

Run: ``.venv/bin/python benchmarks/cold_start.py``
"""

from __future__ import annotations

from _common import cold_compile_seconds

SETUP = ("import numpy as np, leglab; "
         "r = leglab.SpringMass(leglab.Telescopic(1.0, 2e4), 80.0, np.radians(68)); ")
CASES = {
    "first leglab.step": "leglab.step(r, 1.0, 5.0)",
    "first 100-point steps_to_fall batch": "leglab.steps_to_fall(r, np.full(100, 1.0), np.linspace(4, 6, 100))",
    "first fixed_points": "leglab.fixed_points(r, r.energy(1.0, 5.0))",
    "first controlled-hopper run": ("from leglab.control import hopper as H, closest_seed_hopper; "
                                    "H.run(closest_seed_hopper(), 0.155, 1.0, steps=5, trajectory=False)"),
    "leglab compile (every family, every core)": "from leglab.warmup import compile_engine; compile_engine()",
    "import only": "pass",
}


def main():
    for name, call in CASES.items():
        seconds = cold_compile_seconds(SETUP + call)
        print(f"{name:40s} {seconds:6.1f} s (empty cache, new process)")


if __name__ == "__main__":
    main()
