"""Stability maps of the controlled hopper: its parameters swept on the compiled closed loop.

:func:`leglab.stability_map` comes here for a :class:`~leglab.ControlledHopper`.  A block of
grid points is a list of hoppers (each the base hopper with that point's values) and their
start apexes; every method runs the block through :func:`leglab.control.run_batch` (the closed
loop on the threads), the bisections and scans of the seed's studies (``leglab.control.studies``)
one batch per stage for the whole block.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .._validate import check_interval
from ..engine.status import StepStatus
from ..control.hopper import HOPPER_QUANTITIES, ControlledHopper, value_of, with_values
from ..model import register
from ..parameters import ensure_array
from .robust_blocks import steps_dtype

#: the methods of a hopper map
HOPPER_METHODS = ("steps_to_fall", "energy_drift", "step_study", "largest_step", "minimal_speed")
#: the start apex of every method but minimal_speed where not swept: the seed's (Table 3.3)
START = (0.155, 1.0)
#: sweepable names: the hopper's fields, the PID's, and the start apex; their units
UNITS = {name: {q.name: q.unit for q in HOPPER_QUANTITIES}[name] for name in (
    "angle_of_attack", "rotational_stiffness", "rotational_damping", "swing_fraction",
    "touchdown_length", "retraction", "leg_mass", "mass", "kp", "ki", "kd", "setpoint")} | {
    q.name: q.unit for q in ControlledHopper.section}
#: each method's options and their defaults (``study=`` of stability_map overrides them)
STUDY_DEFAULTS = {
    "steps_to_fall": {},
    "energy_drift": {},
    "step_study": {"down": -0.015, "up": 0.015, "at": (5.0, 10.0), "until_x": 15.0},
    "largest_step": {"at": 5.0, "until_x": 10.0, "resolution": 1e-3, "limit": 0.08},
    "minimal_speed": {"speeds": (0.3, 1.5, 0.05), "steps": 40},
}
#: the step cap of the runs that end at a distance (step study, largest step): a run that
#: reaches it has not arrived, and counts as not passing
DISTANCE_CAP = 2_000

_VAR_ATTRS = {
    "steps": {"long_name": "successful steps (cap: max_steps)", "units": "1"},
    "status": {"long_name": "StepStatus that ended the run (0 = ran to the end, -1 = not computed)"},
    "final_apex_height": {"long_name": "last apex height reached", "units": "m"},
    "final_speed": {"long_name": "last apex speed reached", "units": "m/s"},
    "energy_drift": {"long_name": "apex energy after max_steps steps minus the start's (NaN: fell)",
                     "units": "J"},
    "passed": {"long_name": "ran through the step study's steps to its end (1) or fell (0)"},
    "distance": {"long_name": "apex x reached in the step study", "units": "m"},
    "step_down": {"long_name": "largest single step down survived (NaN: falls on flat ground)",
                  "units": "m"},
    "step_up": {"long_name": "largest single step up survived (NaN: falls on flat ground)", "units": "m"},
    "minimal_speed": {"long_name": "slowest start speed from which the hopper runs the study's steps "
                                   "(NaN: none of the scanned speeds)", "units": "m/s"},
}


class HopperGrid:
    """The validated sweep of a hopper map: axes, fixed start, one hopper per point."""

    block_kind = "hopper"
    aux = None
    bytes_per_point = 3 * 8 + 2 + 2 * 1  # (the largest method's result variables)

    def __init__(self, hopper, sweep, method, apex_height, speed):
        if method not in HOPPER_METHODS:
            raise ValueError(f"method must be one of {HOPPER_METHODS} for a ControlledHopper; got {method!r}")
        if not isinstance(sweep, dict) or not 1 <= len(sweep) <= 3:
            raise ValueError(f"sweep must be a dict of one to three parameter axes; got {sweep!r}")
        for name in sweep:
            if name not in UNITS:
                raise ValueError(f"{name!r} is not a sweepable hopper parameter; valid names: "
                                 f"{', '.join(UNITS)}")
        if method == "minimal_speed" and ("speed" in sweep or speed is not None):
            raise ValueError("method='minimal_speed' finds the start speed; do not give or sweep speed")
        for name, value in (("apex_height", apex_height), ("speed", speed)):
            if value is not None and name in sweep:
                raise ValueError(f"{name} is given both as a fixed value ({value!r}) and as a sweep axis")
        self.model, self.method = hopper, method
        self.axes = {name: ensure_array(name, values) for name, values in sweep.items()}
        self.shape = tuple(v.size for v in self.axes.values())
        self.size = int(np.prod(self.shape))
        for name, value in (("apex_height", apex_height), ("speed", speed)):
            if value is not None:
                check_interval(name, value, 0.0, math.inf, unit=UNITS[name], scalar=True)
        self.fixed = {"apex_height": START[0] if apex_height is None else float(apex_height),
                      "speed": START[1] if speed is None else float(speed)}
        for name in ("apex_height", "speed"):
            values = self.axes.get(name, self.fixed[name])
            check_interval(name, values, 0.0, math.inf, unit=UNITS[name], scalar=name not in self.axes)
        if "angle_of_attack" in self.axes:
            a = self.axes["angle_of_attack"]
            check_interval("angle_of_attack", a, 0.0, math.pi / 2, unit="rad",
                           hint="degrees? use numpy.radians" if a.max() > math.pi / 2 else "")
        # every corner of the grid, validated (and the start above the touchdown height) now
        model_axes = {n: v for n, v in self.axes.items() if n not in ("apex_height", "speed")}
        y_low = float(np.min(self.axes.get("apex_height", self.fixed["apex_height"])))
        for corner in itertools.product(*((v.min(), v.max()) for v in model_axes.values())):
            h = with_values(hopper, dict(zip(model_axes, map(float, corner))))
            touchdown = h.touchdown_length * math.sin(h.angle_of_attack)
            if y_low < touchdown:
                raise ValueError(f"apex_height must be >= the touchdown height at every grid point "
                                 f"({touchdown:.6g} m at {dict(zip(model_axes, corner))}); got {y_low:.6g} m")

    def rows(self, flat):
        """The block's hoppers and start apexes (and no energy, no table)."""
        idx = np.unravel_index(flat, self.shape)
        by_name = {n: self.axes[n][i] for n, i in zip(self.axes, idx)}
        hoppers = [with_values(self.model, {n: float(v[k]) for n, v in by_name.items()})
                   for k in range(flat.size)]
        y0 = by_name.get("apex_height", np.full(flat.size, self.fixed["apex_height"]))
        v0 = by_name.get("speed", np.full(flat.size, self.fixed["speed"]))
        return hoppers, np.asarray(y0, float), np.asarray(v0, float), None

    def coords(self):
        return {n: (n, v, {"units": UNITS[n]}) for n, v in self.axes.items()}


def options(method, max_steps, study, rtol, atol):
    """The hopper map's options, validated: the step cap, tolerances, the study's settings."""
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1; got {max_steps!r}")
    settings = dict(STUDY_DEFAULTS[method])
    for name, value in (study or {}).items():
        if name not in settings:
            raise ValueError(f"study option {name!r} does not apply to method={method!r}; valid: "
                             f"{', '.join(settings) or 'none'}")
        settings[name] = value
    if method == "largest_step":
        check_interval("study['resolution']", settings["resolution"], 0.0, 0.1, closed="neither", unit="m")
        check_interval("study['limit']", settings["limit"], 0.0, 1.0, closed="right", unit="m")
    if method == "minimal_speed":
        lo, hi, step = map(float, settings["speeds"])
        if not 0 < lo <= hi or not step > 0:
            raise ValueError(f"study['speeds'] must be (lowest, highest, step) m/s with 0 < lowest <= "
                             f"highest and step > 0; got {settings['speeds']!r}")
        settings["speeds"] = (lo, hi, step)
    if isinstance(settings.get("at"), (list, tuple)):
        settings["at"] = [float(a) for a in settings["at"]]
    out = {"max_steps": int(max_steps), "rtol": float(1e-10 if rtol is None else rtol),
           "atol": float(1e-12 if atol is None else atol)} | settings
    check_interval("rtol", out["rtol"], 1e-14, 1e-3, closed="both")
    check_interval("atol", out["atol"], 1e-16, 1e-3, closed="both")
    return out


def empty_result(grid, o):
    shape, method = grid.shape, grid.method
    result = {"status": np.full(shape, StepStatus.NOT_RUN, np.int8)}
    if method in ("steps_to_fall", "energy_drift"):
        result |= {"steps": np.full(shape, -1, steps_dtype(o["max_steps"])), "final_apex_height": np.full(shape, np.nan),
                   "final_speed": np.full(shape, np.nan)}
        if method == "energy_drift":
            result["energy_drift"] = np.full(shape, np.nan)
    elif method == "step_study":
        result |= {"passed": np.full(shape, -1, np.int8), "steps": np.full(shape, -1, steps_dtype(DISTANCE_CAP)),
                   "distance": np.full(shape, np.nan)}
    elif method == "largest_step":
        result |= {"step_down": np.full(shape, np.nan), "step_up": np.full(shape, np.nan)}
    else:
        result["minimal_speed"] = np.full(shape, np.nan)
    return result


def _batch(hoppers, y0, v0, o, steps, until_x=None):
    from ..control.hopper import run_batch

    return run_batch(hoppers, y0, v0, steps=steps, until_x=until_x, rtol=o["rtol"], atol=o["atol"])


def _arrived(ds):
    """Runs that reached their distance: no fall, and not stopped by the step cap."""
    return (ds.final_status.values == 0) & (ds.steps.values < DISTANCE_CAP)


def _last(ds, name):
    """Each run's value of ``name`` at its last successful step (NaN for none)."""
    n = ds.steps.values
    values = ds[name].values
    return np.where(n > 0, values[np.arange(n.size), np.maximum(n - 1, 0)], np.nan)


def run_block(method, hoppers, y0, v0, energy, aux, o):
    """One block of a hopper map (also the unit of work sent to Dask workers)."""
    from ..control.terrain import Terrain

    if method in ("steps_to_fall", "energy_drift"):
        ds = _batch(hoppers, y0, v0, o, o["max_steps"])
        out = {"steps": ds.steps.values.astype(steps_dtype(o["max_steps"])), "status": ds.final_status.values.astype(np.int8),
               "final_apex_height": _last(ds, "apex_height"), "final_speed": _last(ds, "speed")}
        if method == "energy_drift":
            ok = ds.final_status.values == 0
            out["energy_drift"] = np.where(ok, _last(ds, "energy") - ds.energy.values[:, 0], np.nan)
        return out
    if method == "step_study":
        terrain = Terrain.steps(list(o["at"]), [o["down"], o["up"]])
        ds = _batch([h.replace(terrain=terrain) for h in hoppers], y0, v0, o, DISTANCE_CAP, o["until_x"])
        return {"passed": _arrived(ds).astype(np.int8), "steps": ds.steps.values.astype(steps_dtype(DISTANCE_CAP)),
                "distance": _last(ds, "apex_x"), "status": ds.final_status.values.astype(np.int8)}
    if method == "largest_step":
        return _largest_steps(hoppers, y0, v0, o)
    return _minimal_speeds(hoppers, y0, o)


def _largest_steps(hoppers, y0, v0, o):
    """studies.largest_step for every hopper of the block at once: one batch per bisection
    stage and direction."""
    from ..control.terrain import Terrain

    def survive(heights, sign):
        runs = [h.replace(terrain=Terrain.steps([o["at"]], [sign * float(z)])) if z > 0 else h
                for h, z in zip(hoppers, heights)]
        return _batch(runs, y0, v0, o, DISTANCE_CAP, o["until_x"])

    n = len(hoppers)
    flat = survive(np.zeros(n), 1.0)
    on_flat = _arrived(flat)
    out = {"status": np.where(on_flat | (flat.final_status.values != 0), flat.final_status.values,
                              int(StepStatus.NO_LIFTOFF)).astype(np.int8)}
    for name, sign in (("step_down", -1.0), ("step_up", 1.0)):
        lo = np.zeros(n)
        hi = np.array([min(o["limit"], 0.9 * h.touchdown_length) for h in hoppers])
        at_top = _arrived(survive(hi, sign))
        lo[at_top] = hi[at_top]
        while np.any(on_flat & (hi - lo > o["resolution"])):
            live = on_flat & (hi - lo > o["resolution"])
            mid = 0.5 * (lo + hi)
            ok = _arrived(survive(np.where(live, mid, 0.0), sign))
            lo = np.where(live & ok, mid, lo)
            hi = np.where(live & ~ok, mid, hi)
        out[name] = np.where(on_flat, sign * lo, np.nan)
    return out


def _minimal_speeds(hoppers, y0, o):
    """studies.minimal_speed for every hopper of the block: all scanned speeds in one batch."""
    lo, hi, step = o["speeds"]
    speeds = np.arange(lo, hi + 1e-9, step)
    n, k = len(hoppers), speeds.size
    runs = [h for h in hoppers for _ in range(k)]
    ds = _batch(runs, np.repeat(y0, k), np.tile(speeds, n), o, o["steps"])
    ok = (ds.final_status.values == 0).reshape(n, k)
    first = np.argmax(ok, axis=1)
    found = ok.any(axis=1)
    status = np.where(found, 0, ds.final_status.values.reshape(n, k)[:, -1])
    return {"minimal_speed": np.where(found, speeds[first], np.nan), "status": status.astype(np.int8)}


def attrs(grid, options):
    """Provenance: method, options, the hopper, and its fixed sweepable values."""
    import json

    from .._version import __version__

    hopper = grid.model
    out = {"method": grid.method, "model": repr(hopper), "leglab_version": __version__,
           "swept": " ".join(grid.axes), "leg": type(hopper.leg).__name__,
           **{f"option_{k}": json.dumps(v) if isinstance(v, (dict, list, tuple)) else v
              for k, v in options.items()}}
    for name in UNITS:
        if name in grid.axes:
            continue
        if name in grid.fixed:
            if not (grid.method == "minimal_speed" and name == "speed"):
                out[f"fixed_{name}"] = grid.fixed[name]
                out[f"fixed_{name}_units"] = UNITS[name]
            continue
        value = value_of(hopper, name)
        if value is not None:
            out[f"fixed_{name}"] = float(value)
            out[f"fixed_{name}_units"] = UNITS[name]
    return out


def spec(grid, options):
    import json

    return json.dumps({"model": repr(grid.model), "method": grid.method, "options": options,
                       "axes": {n: v.tolist() for n, v in grid.axes.items()}, "fixed": grid.fixed},
                      sort_keys=True, default=str)


@register("stability_map", ControlledHopper)
def _hopper_map(model, sweep, *, method, apex_height, speed, energy, max_steps, samples, xtol, rtol,
                atol, memory_limit, settle_tol, sigma, trials, seed, tolerances, study):
    """:func:`leglab.stability_map` of a controlled hopper, set up (as the runner's:
    ``leglab.sweep.maps._runner_map``)."""
    from .maps import check_memory, refuse_passive_options

    refuse_passive_options(model, "its methods take their settings in study= (see "
                           "leglab.sweep.hopper_maps.STUDY_DEFAULTS)", energy=energy, samples=samples,
                           xtol=xtol, settle_tol=settle_tol, sigma=sigma, trials=trials, seed=seed,
                           tolerances=tolerances)
    grid = HopperGrid(model, sweep, method, apex_height, speed)
    o = options(method, max_steps, study, rtol, atol)
    check_memory(grid, memory_limit)
    s = spec(grid, o)
    return (grid, o, s, attrs(grid, o) | {"spec": s}, empty_result(grid, o), run_block, "status",
            _VAR_ATTRS)
