"""Compile the engine ahead of its first use, on all cores.

leglab's kernels compile on their first use and are cached on disk (see
``docs/performance.md``, "Cold start: numba's typing").  numba compiles in one thread, so a fresh
installation's first runs wait minutes on one core.  :func:`compile_engine` compiles the
kernel families in parallel instead: each task is a tiny call of one family, and each runs
in a process of its own (numba's cache is shared through the disk, so what one process
compiled, the others and every later run load).  ``leglab compile`` is the command line
front; ``leglab demo`` and ``make test`` call it when they find the cache empty.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from .legs._laws import LANE_LAWS as _LANE_LAWS

__all__ = ["TASKS", "cache_is_cold", "compile_engine"]


def _slip():
    from .legs import Telescopic
    from .runner import SpringMass
    return SpringMass(Telescopic(1.0, 20e3), 80.0, math.radians(68.0))


def _hopper():
    from .control import hopper as H
    from .control.studies import closest_seed_hopper
    hopper = closest_seed_hopper()
    H.run(hopper, 0.155, 1.0, steps=2, trajectory=True)  # the Python loop's phases
    H.run(hopper, 0.155, 1.0, steps=2, trajectory=False)  # the compiled closed loop
    H.run_batch([hopper, hopper], 0.155, 1.0, steps=2)  # and its batches


def _steps():
    import leglab
    runner = _slip()
    leglab.step(runner, 1.0, 5.0)
    leglab.simulate(runner, 1.0, 5.0, steps=1)
    leglab.fixed_points(runner, runner.energy(1.0, 5.0))


def _lanes(runner):
    import numpy as np

    import leglab
    leglab.steps_to_fall(runner, np.full(2, runner.leg.rest_length), np.full(2, 1.0), max_steps=2)


def _example_runner(code: int):
    """A human-scale runner on the example leg of the class whose law is ``code``."""
    from .legs._base import leg_classes
    from .runner import SpringMass

    for cls in leg_classes():
        try:
            leg = cls.example()
        except NotImplementedError:
            continue
        if leg._law()[0] == code:
            return SpringMass(leg, 80.0, math.radians(68.0))
    raise LookupError(f"no leg class with an example() follows the lane law {code}")


def _lane_task(code: int) -> Callable[[], None]:
    def task():
        _lanes(_example_runner(code))
    return task


def _mixed_batches():
    import numpy as np

    import leglab
    from .legs import TwoSegment
    from .runner import SpringMass
    two = SpringMass(TwoSegment(0.5, 0.5, knee_stiffness=800.0, rest_angle=math.radians(165.0)),
                     80.0, math.radians(68.0))
    leglab.steps_to_fall([_slip(), two], np.full(2, 1.0), np.full(2, 5.0), max_steps=2)


def _quadruped():
    import leglab
    scout = leglab.scout_quadruped()
    scout.section_map([[0.36, 0.0, 1.1, -3.6]], steps=1)
    leglab.simulate(scout, 0.36, 1.1, pitch=0.0, pitch_rate=-3.6)  # (its traced strides)


def _gaits():
    import leglab
    leglab.find_gait(_slip(), 1.0, 5.0)


def _apex_maps():
    import numpy as np

    import leglab
    runner = _slip()
    leglab.stability_map(runner, {"angle_of_attack": np.radians([66.0, 68.0])}, method="apex_map",
                         energy=runner.energy(1.0, 5.0), progress=False)


#: the kernel families, each a tiny call that compiles it; longest first (so that, on
#: few cores, the long ones start at once and the short ones fill in after them).  The
#: hopper does not wait for the single steps it shares: that would put the gaits beside the
#: single steps, which share more, and all of them would take longer on two cores.
TASKS: dict[str, Callable[[], None]] = {
    "the bounding quadruped": _quadruped,  # the longest family
    "the controlled hopper": _hopper,
    "single steps": _steps,  # the passive stance, which the next ones share
    "periodic gaits": _gaits,
    "batches of mixed legs": _mixed_batches,
    # then one per lane law (legs._laws.LANE_LAWS), and the apex maps (the shortest)
}
TASKS |= {f"batches, {name.replace('_', '-')} legs": _lane_task(code) for name, code in _LANE_LAWS.items()}
TASKS["apex-map stability maps"] = _apex_maps


def _run(name: str) -> float:
    from . import _jit
    _jit.QUIET = True  # this process reports through compile_engine's echo
    t = time.perf_counter()
    TASKS[name]()
    return time.perf_counter() - t


def cache_is_cold() -> bool:
    """Whether this version of the engine has no kernel in its on-disk cache yet (False
    where numba does not say where its cache is)."""
    from .engine.step import step_kernel
    try:
        folder = Path(step_kernel._cache.cache_path)
    except AttributeError:
        return False
    return not folder.is_dir() or not any(folder.glob("*.nbi"))


def compile_engine(tasks: Iterable[str] | None = None, *, jobs: int | None = None,
                   echo: Callable[[str], None] | None = None) -> dict[str, float]:
    """Compile the engine's kernel families into numba's on-disk cache, in parallel.

    Parameters
    ----------
    tasks : iterable of str, optional
        Names from :data:`TASKS` (default: all of them).
    jobs : int, optional
        Processes at a time, >= 1 (default: one per core, at most one per task).
    echo : callable, optional
        Called with a line as each task ends (e.g. ``print``).

    Returns
    -------
    dict
        Each task's seconds.

    Each task runs in a fresh interpreter; what is cached already loads in a second or
    two, so a second call is cheap.  A task that fails raises its error (a
    ``RuntimeError`` naming it) after the others have finished.

    Examples
    --------
    >>> from leglab.warmup import compile_engine
    >>> compile_engine(["single steps", "batches, telescopic legs"], jobs=2)  # doctest: +SKIP
    {'single steps': 19.2, 'batches, telescopic legs': 24.6}
    """
    names = list(TASKS) if tasks is None else list(tasks)
    unknown = [n for n in names if n not in TASKS]
    if unknown:
        raise ValueError(f"tasks: unknown {', '.join(map(repr, unknown))}; valid: "
                         f"{', '.join(map(repr, TASKS))}")
    if jobs is None:
        jobs = min(len(names), os.cpu_count() or 1)
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    seconds: dict[str, float] = {}
    errors = []
    # fresh interpreters: a forked child would inherit this process' threads and numba state
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        futures = {pool.submit(_run, name): name for name in names}
        for future in as_completed(futures):
            name = futures[future]
            try:
                seconds[name] = future.result()
            except Exception as error:  # noqa: BLE001 (raised below, after the others)
                errors.append((name, error))
                continue
            if echo is not None:
                echo(f"  compiled {name} ({seconds[name]:.0f} s)")
    if errors:
        name, error = errors[0]
        raise RuntimeError(f"compiling {name!r} failed: {error}") from error
    return seconds
