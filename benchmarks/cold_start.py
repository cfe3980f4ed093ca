"""Cold start: what a new user waits for, in fresh interpreters with an empty numba cache.

Each line is one new process (import included) doing one first thing: a single step, a
100-point steps-to-fall batch, a fixed-point search, a controlled-hopper run, or compiling
every kernel family ahead in parallel processes (``leglab compile``).  The kernels compile on first use, and only those the call
needs (see docs/performance.md, "Cold start: numba's typing").

``--newcomer`` prints where a fresh clone's ``make demo`` spends its time, in one run: the
install (a new virtual environment, leglab and its runtime dependencies from the package
index), each kernel family compiled in turn into one empty cache (a family's share of the
code it has in common with those before it is counted once, at the first), the families
compiled in parallel as ``make demo`` does, and the demo's own work on the warm cache.

Run: ``.venv/bin/python benchmarks/cold_start.py [--newcomer]``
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


def newcomer():
    """The breakdown of a fresh clone's ``make demo``: install, each compile family, the
    parallel compile, the demo's own work."""
    import os
    import subprocess
    import sys
    import tempfile
    import time

    from _common import ROOT

    from leglab.warmup import TASKS

    def timed(args, **kw):
        t = time.perf_counter()
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL, **kw)
        return time.perf_counter() - t

    with tempfile.TemporaryDirectory() as tmp:
        venv = os.path.join(tmp, "venv")
        python = os.path.join(venv, "bin", "python")
        install = timed([sys.executable, "-m", "venv", venv])
        install += timed([python, "-m", "pip", "install", "--quiet", "-e", str(ROOT)])
        print(f"{'install (venv, leglab, runtime dependencies)':48s} {install:6.1f} s")
        cache = os.path.join(tmp, "serial-cache")
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        serial = 0.0
        for name in TASKS:
            code = f"from leglab.warmup import _run; _run({name!r})"
            seconds = timed([python, "-c", code], env=env)
            serial += seconds
            print(f"  compile {name:40s} {seconds:6.1f} s")
        print(f"{'compile, the families in turn':48s} {serial:6.1f} s")
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "parallel-cache"))
        parallel = timed([python, "-c", "from leglab.warmup import compile_engine; compile_engine()"], env=env)
        print(f"{'compile, in parallel (leglab compile)':48s} {parallel:6.1f} s")
        demo = timed([os.path.join(venv, "bin", "leglab"), "demo", "--out", os.path.join(tmp, "out")], env=env)
        print(f"{'the demo on the warm cache':48s} {demo:6.1f} s")
        print(f"{'make demo in all (install + parallel + demo)':48s} {install + parallel + demo:6.1f} s")


if __name__ == "__main__":
    import sys

    newcomer() if "--newcomer" in sys.argv[1:] else main()
