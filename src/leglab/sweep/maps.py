"""Stability maps: sweeps over one to three parameters, in compiled code, as xarray."""

from __future__ import annotations

import inspect
import itertools
import json
import math
import os
import time
import warnings

import numpy as np
import xarray as xr

from .._version import __version__
from .._validate import check_interval
from ..engine._layout import (ANGLE, GRAVITY, L_LO, L_TD, LEG, MASS, MIN_LENGTH, MODEL_WIDTH,
                              RETRACTION_SPEED)
from ..runner import SpringMass, is_runner, require_conservative
from .backends import backend_for, first_block
from .methods import METHODS, default_tolerances
from .storage import Checkpoint
from .._warnings import InterruptedSweepWarning
from ..model import implementation, register
from . import model_maps
from ..parameters import (PARAMETERS, build_leg, check_names, current_value, ensure_array,
                         valid_names)

__all__ = ["stability_map", "METHODS", "InterruptedSweepWarning"]

_RUNNER_COLUMNS = {"angle_of_attack": ANGLE, "mass": MASS, "touchdown_length": L_TD,
                   "liftoff_length": L_LO, "gravity": GRAVITY, "retraction_speed": RETRACTION_SPEED}


def _memory_budget():
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


class _Grid:
    """The validated sweep: axes, fixed start values, per-leg packed rows."""

    def __init__(self, model, sweep, method_object, apex_height, speed, energy, *, bytes_per_point,
                 memory_limit=None):
        if not is_runner(model):  # (the runner's packed rows)
            raise ValueError(f"model must be a leglab.SpringMass; got {model!r}")
        self.method_object = method_object
        method = method_object.name
        self.first_block = self.method_object.first_block
        self.max_block = self.method_object.max_block
        if not isinstance(sweep, dict) or not 1 <= len(sweep) <= 3:
            raise ValueError(f"sweep must be a dict of one to three parameter axes; got {sweep!r}")
        check_names(sweep, model)
        at_energy = self.method_object.at_energy
        if at_energy and "liftoff_length" in sweep and np.size(sweep["liftoff_length"]) > 1:
            raise ValueError(f"stability_map(method={method!r}) needs an energy-conservative runner, "
                             "but a swept liftoff_length differs from the touchdown length at all but "
                             "one point; use method='steps_to_fall'")
        fixed_start = {"apex_height": apex_height, "speed": speed, "energy": energy}
        for name, value in fixed_start.items():
            if value is not None and name in sweep:
                raise ValueError(f"{name} is given both as a fixed value ({value!r}) and as a sweep axis")
        self.model, self.method = model, method
        self.axes = {name: ensure_array(name, values) for name, values in sweep.items()}
        if "angle_of_attack" in self.axes:
            a = self.axes["angle_of_attack"]
            check_interval("angle_of_attack", a, 0.0, math.pi / 2, unit="rad",
                           hint="degrees? use numpy.radians" if a.max() > math.pi / 2 else "")
        self.shape = tuple(v.size for v in self.axes.values())
        self.size = int(np.prod(self.shape))
        self.bytes_per_point = bytes_per_point
        check_memory(self, memory_limit)  # (before one runner of the grid is built)

        # start state: y0 defaults to the rest length (seed); speed needed unless energy given
        if not at_energy and ("energy" in self.axes or energy is not None):
            raise ValueError(f"energy applies to method='apex_map'; {method} starts from "
                             "apex_height and speed")
        self.fixed = {"apex_height": model.leg.rest_length if apex_height is None and
                      "apex_height" not in self.axes else apex_height,
                      "speed": speed, "energy": energy}
        has_energy = energy is not None or "energy" in self.axes
        if speed is None and "speed" not in self.axes and not has_energy:
            raise ValueError("speed (m/s) must be given, as a fixed value or a sweep axis"
                             + (f" (or energy, for method={method!r})" if at_energy else ""))
        for name in ("apex_height", "speed", "energy"):
            values = self.axes.get(name, self.fixed[name])
            if values is not None:  # (a fixed start is one number; an axis, a sweep of them)
                check_interval(name, values, 0.0, math.inf, unit=PARAMETERS[name].units,
                               scalar=name not in self.axes)

        # legs: one per combination of swept leg parameters, validated before any work
        self.leg_names = [n for n in self.axes if PARAMETERS[n].kind == "leg"]
        leg_axes = [self.axes[n] for n in self.leg_names]
        leg_shape = tuple(a.size for a in leg_axes)
        self.leg_rows = np.empty(leg_shape + (MODEL_WIDTH - LEG,))
        self.leg_rest = np.empty(leg_shape)
        self.leg_min = np.empty(leg_shape)
        td_follows = model.touchdown_length == model.leg.rest_length
        lo_follows = model.liftoff_length == model.touchdown_length
        runner_axes = {n: v for n, v in self.axes.items() if PARAMETERS[n].kind == "runner"}
        for idx in itertools.product(*(range(s) for s in leg_shape)):
            values = {n: float(self.axes[n][i]) for n, i in zip(self.leg_names, idx)}
            leg = build_leg(model.leg, values)
            changes = {"leg": leg}
            if td_follows:
                changes["touchdown_length"] = None
            if lo_follows:
                changes["liftoff_length"] = None
            runner = model.replace(**changes)  # validates
            if at_energy:
                require_conservative(runner, f"stability_map(method={method!r})")
            if runner_axes:  # and so does each corner of the swept runner parameters
                for corner in itertools.product(*((v.min(), v.max()) for v in runner_axes.values())):
                    probe = runner.replace(**dict(zip(runner_axes, map(float, corner))))
                    if at_energy:
                        require_conservative(probe, f"stability_map(method={method!r})")
            self.leg_rows[idx] = leg.pack()
            self.leg_rest[idx] = leg.rest_length
            self.leg_min[idx] = leg.min_length
        self.aux = model.aux  # leg tables are not swept: every point shares the base leg's
        self.td_follows = td_follows and "touchdown_length" not in self.axes
        self.lo_follows = lo_follows and "liftoff_length" not in self.axes

    def rows(self, flat):
        """Packed model rows and start values for flat grid indices."""
        idx = np.unravel_index(flat, self.shape) if self.shape else ()
        by_name = dict(zip(self.axes, idx))
        rows = np.empty((flat.size, MODEL_WIDTH))
        rows[:] = self.model.pack()
        leg_idx = tuple(by_name[n] for n in self.leg_names)
        rows[:, LEG:] = self.leg_rows[leg_idx] if leg_idx else self.leg_rows[()]
        rest = self.leg_rest[leg_idx] if leg_idx else self.leg_rest[()]
        rows[:, MIN_LENGTH] = self.leg_min[leg_idx] if leg_idx else self.leg_min[()]
        if self.td_follows:
            rows[:, L_TD] = rest
        for name, col in _RUNNER_COLUMNS.items():
            if name in by_name:
                rows[:, col] = self.axes[name][by_name[name]]
        if self.lo_follows:  # lift-off at the touchdown length (energy-conservative)
            rows[:, L_LO] = rows[:, L_TD]

        def start(name):
            if name in by_name:
                return self.axes[name][by_name[name]]
            value = self.fixed[name]
            return None if value is None else np.full(flat.size, float(value))

        y0 = start("apex_height")
        if y0 is None:  # apex map swept in energy with apex height from the rest length
            y0 = rest * np.ones(flat.size)
        v0 = start("speed")
        energy = start("energy")
        if energy is None and v0 is not None:
            energy = rows[:, MASS] * (0.5 * v0**2 + rows[:, GRAVITY] * y0)
        return np.ascontiguousarray(rows), y0, v0, energy

    def coords(self):
        return {n: (n, v, {"units": PARAMETERS[n].units, "long_name": PARAMETERS[n].long_name})
                for n, v in self.axes.items()}

    @property
    def block_kind(self):
        """The key of the backends' block sizes: the method."""
        return self.method


def _run_block(method, rows, y0, v0, energy, aux, options):
    """Compute one block of a runner's map (also the unit of work sent to Dask workers): the
    method's ``run_block`` (:data:`leglab.sweep.METHODS`)."""
    return METHODS[method].run_block(rows, y0, v0, energy, aux, options)


def _dataset(grid, result, attrs, variables):
    data = {name: (tuple(grid.axes), arr, variables[name]) for name, arr in result.items()}
    return _with_froude(xr.Dataset(data, coords=grid.coords(), attrs=attrs), getattr(grid, "model", None))


def _with_froude(ds, model):
    """The map's Froude number (seed §2.2.4): a ``froude`` coordinate along a swept speed, or
    the ``fixed_froude`` attribute of a fixed one; none where the leg length or gravity is
    swept (it would vary over the grid) or the model has no legs."""
    from ..model import froude, froude_length

    L = froude_length(model)
    if L is None or any("rest_length" in d or d == "gravity" for d in ds.dims):
        return ds
    g = float(getattr(model, "gravity", 9.81))
    attrs = {"long_name": "Froude number vx² / (g L0) of the start speed", "units": "1"}
    if "speed" in ds.dims:
        return ds.assign_coords(froude=("speed", froude(ds["speed"].values, L, g), attrs))
    if "fixed_speed" in ds.attrs:
        ds.attrs["fixed_froude"] = froude(float(ds.attrs["fixed_speed"]), L, g)
        ds.attrs["fixed_froude_units"] = "1"
    return ds


def _spec(grid, options):
    """Everything that determines the result, as JSON (provenance and resume check)."""
    return json.dumps({
        "model": repr(grid.model), "method": grid.method, "options": options,
        "axes": {n: v.tolist() for n, v in grid.axes.items()},
        "fixed": {k: v for k, v in grid.fixed.items() if v is not None},
    }, sort_keys=True)


def stability_map(model: SpringMass, sweep: dict, *, method: str = "steps_to_fall",
                  apex_height: float | None = None, speed: float | None = None,
                  energy: float | None = None, max_steps: int = 25, samples: int = 100,
                  xtol: float = 1e-12, rtol: float | None = None, atol: float | None = None,
                  progress: bool | None = None, checkpoint: str | os.PathLike | None = None,
                  checkpoint_every: float = 30.0, block_size: int | None = None, client=None,
                  memory_limit: int | None = None, settle_tol: float = 1e-3,
                  sigma: float | None = None, trials: int = 200, seed: int = 0,
                  tolerances: dict | None = None, study: dict | None = None,
                  start: dict | None = None, period: int = 1) -> xr.Dataset:
    """Stability over a grid of one to three model parameters, the rest fixed.

    Parameters
    ----------
    model : leglab.Model
        The runner; swept parameters replace its values point by point.  Any other model
        (:class:`leglab.Model`) is mapped through its interface: its parameters and section
        coordinates swept (``model.replace``), ``method="steps_to_fall"`` counting the
        section-to-section steps of ``model.section_map`` up to ``max_steps`` (at ``rtol``
        and ``atol``, a step's by default, where its section map takes them), with the final
        section state (``final_<coordinate>``), or ``method="gait"`` finding the gait of
        ``period`` sections from each point's start (Newton, :func:`leglab.find_gait`): whether
        it ``converged``, is ``stable``, its ``spectral_radius``, its section state
        (``gait_<coordinate>``) and the model's ``GAIT_OBSERVABLES`` (a quadruped's
        ``pitch_amplitude``); its start from ``apex_height``, ``speed`` and
        ``start``.  A controlled
        hopper's map sweeps its own parameters (``angle_of_attack``,
        ``rotational_stiffness``, ``rotational_damping``, ``swing_fraction``,
        ``touchdown_length``, ``retraction``, ``leg_mass``, ``mass``, the PID's ``kp``,
        ``ki``, ``kd``, ``setpoint``, and the start's ``apex_height`` and ``speed``) on the
        compiled closed loop (:func:`leglab.control.run_batch`), with the methods
        ``steps_to_fall`` (steps survived of ``max_steps``), ``energy_drift`` (the apex energy
        after ``max_steps`` steps minus the start's), ``step_study`` (the seed's −1.5 cm /
        +1.5 cm steps at 5 and 10 m, passed or not), ``largest_step`` (the largest single
        steps down and up survived, by bisection) and ``minimal_speed`` (the slowest start
        speed that runs 40 steps); their settings in ``study`` (see
        :data:`leglab.sweep.hopper_maps.STUDY_DEFAULTS`), the start apex by default the
        seed's (0.155 m, 1 m/s).
    sweep : dict
        ``{name: 1-D increasing values}``, SI units and radians; names from
        :data:`leglab.sweep.PARAMETERS` (``angle_of_attack``, ``k10``, ``stiffness``,
        ``spring_stiffness``, ``nu2``, ``d14``, ``preload``, ``mass``,
        ``touchdown_length``, ``speed``, ``energy``, ``apex_height``, ...).
    method : {"steps_to_fall", "apex_map", "basin", "rough_ground"}
        Count steps until a fall (seed §2.3.1); look for a stable fixed point
        of the apex return map at the start energy (seed §2.3.2); classify where the
        start leads (``basin``: falls, or settles on a period-1 or period-2 gait, and
        after how many steps; see :func:`leglab.basin`); or estimate the mean
        first-passage time over random ground (``rough_ground``: ``trials`` runs of at most
        ``max_steps`` steps, ground heights under each touchdown drawn from N(0, σ²); see
        :func:`leglab.rough_ground`); or sample each point's design ``trials`` times
        within ``tolerances`` and count the fraction that runs ``max_steps`` steps
        (``tolerance``).
    apex_height, speed : float, optional
        Start apex (m, m/s) where not swept; the apex height defaults to the leg's
        rest length (seed: y0 = L0).
    energy : float, optional
        System energy (J) for ``apex_map`` instead of apex_height and speed.
    max_steps : int
        Step cap for ``steps_to_fall`` (seed: 25).
    samples, xtol : int, float
        Apex-map samples over the domain and root tolerance (m) for ``apex_map``.
    rtol, atol : float, optional
        Integration tolerances (defaults: 1e-10/1e-12 for steps, 1e-12/1e-14 for the map).
    progress : bool, optional
        Show a progress bar; default when the sweep has several blocks and runs in a terminal.
    checkpoint : path, optional
        NetCDF file saved every ``checkpoint_every`` seconds and when stopped; an
        existing checkpoint of the same sweep is resumed.
    block_size : int, optional
        Points per compiled batch (the progress and checkpoint granularity).  By
        default sized to the engine's speed on local threads
        (:class:`leglab.sweep.backends.LocalBackend`), ``FIRST_BLOCK`` points with Dask.
    client : dask.distributed.Client, optional
        Run the blocks as tasks on that Dask cluster instead of local threads
        (:class:`leglab.sweep.backends.DaskBackend`); a worker lost in the middle costs
        only its unfinished blocks.  The command line's ``--scheduler ADDRESS``.
    memory_limit : int, optional
        Refuse grids whose results would need more bytes (default: half the RAM).
    settle_tol : float
        ``basin``: settling tolerance, relative (× the touchdown length in height, × the
        speed in speed; 1e-3: 1 mm at human scale).
    sigma, trials, seed : float, int, int
        ``rough_ground``: the ground heights' standard deviation (m), runs per point and
        the terrain's seed (each point draws its own terrain from it); ``tolerance``:
        sampled designs per point, and their seed.
    tolerances : dict
        ``tolerance``: half-widths of the uniform spread around each design, relative for
        ``k10`` and ``mass`` (0.1: ± 10 %), absolute for ``angle_of_attack`` (rad),
        ``apex_height`` (m) and ``speed`` (m/s).
    study : dict
        A controlled hopper's method settings, e.g. ``{"down": -0.02, "up": 0.01}`` for
        ``step_study``, ``{"resolution": 5e-4}`` for ``largest_step``.  A controlled
        hopper's map takes ``max_steps``, ``rtol``, ``atol``, ``study`` and the execution
        options; the passive runner's (``energy``, ``samples``, ``xtol``, ``settle_tol``,
        ``sigma``, ``trials``, ``seed``, ``tolerances``) given to it are an error.
    start : dict
        For a model whose section has coordinates beyond apex height and speed: the start's
        other coordinates by name (``{"pitch": 0.0, "pitch_rate": 0.0}``).
    period : int
        ``method="gait"`` of a model mapped through its interface: the sections in one
        period of the gait looked for.

    Returns
    -------
    xarray.Dataset
        Swept parameters as dims and coords (units in attrs); fixed parameters,
        method, options and leglab version in ``attrs``.  ``attrs["complete"]``
        is 0 when the sweep was interrupted (uncomputed points: status -1).

    Examples
    --------
    >>> import numpy as np, leglab
    >>> runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> ds = leglab.stability_map(runner, {"angle_of_attack": np.radians([66, 68, 70])},
    ...                           speed=5.0)
    >>> ds["steps"].values.tolist()
    [15, 25, 1]
    """
    setup = implementation("stability_map", model)
    if setup is None:  # any other model, through the model interface
        refuse_passive_options(model, None, energy=energy, samples=samples, xtol=xtol,
                               settle_tol=settle_tol, sigma=sigma, trials=trials, seed=seed,
                               tolerances=tolerances, study=study)
        setup = model_maps.setup(model, sweep, method=method, apex_height=apex_height, speed=speed,
                                 start=start, max_steps=max_steps, memory_limit=memory_limit,
                                 period=period, rtol=rtol, atol=atol)
    else:
        if period != 1:
            raise ValueError(f"period applies to method='gait' of a model mapped through its "
                             f"interface; a {type(model).__name__}'s map looks for gaits with "
                             "method='apex_map'")
        if start is not None:
            raise ValueError(f"start= applies to a model whose section has more than apex height and "
                             f"speed; a {type(model).__name__}'s map starts from apex_height and speed")
        setup = setup(model, sweep, method=method, apex_height=apex_height, speed=speed, energy=energy,
                      max_steps=max_steps, samples=samples, xtol=xtol, rtol=rtol, atol=atol,
                      memory_limit=memory_limit, settle_tol=settle_tol, sigma=sigma, trials=trials,
                      seed=seed, tolerances=tolerances, study=study)
    grid, options, spec, attrs, result, run_block, done_variable, variables = setup
    backend = backend_for(client, block_size)
    done = np.zeros(grid.size, bool)
    store = Checkpoint(checkpoint, spec, checkpoint_every) if checkpoint is not None else None
    try:  # (the checkpoint's lock is released however the sweep ends)
        if store is not None:
            resumed = store.resume(result, done_variable)
            if resumed is not None:
                done = resumed
        todo = np.flatnonzero(~done)
        started = time.perf_counter()

        def dataset():
            attrs.update(complete=int(done.all()), points_done=int(done.sum()), points=grid.size,
                         elapsed_s=time.perf_counter() - started)
            return _dataset(grid, result, attrs, variables)

        show = progress if progress is not None else (todo.size > first_block(grid) and os.isatty(2))
        interrupted = False
        from rich.progress import Progress

        with Progress(disable=not show, transient=False) as bar:
            task = bar.add_task(f"{method} map, {grid.size:,} points", total=grid.size,
                                completed=int(done.sum()))
            try:
                for flat, block in backend.blocks(grid, todo, run_block, options):
                    idx = np.unravel_index(flat, grid.shape)
                    for name, values in block.items():
                        result[name][idx] = values
                    done[flat] = True
                    bar.update(task, advance=flat.size)
                    if store is not None and store.due():
                        store.save(dataset())
            except KeyboardInterrupt:
                interrupted = True
        ds = dataset()
        if store is not None:
            store.save(ds)
    finally:
        if store is not None:
            store.close()
    if interrupted:
        where = f"; saved to {str(checkpoint)!r}, rerun to resume" if checkpoint else ""
        warnings.warn(f"sweep interrupted after {int(done.sum()):,} of {grid.size:,} points: "
                      f"returning the partial map (status/stable -1 where not computed){where}",
                      InterruptedSweepWarning, stacklevel=2)
    return ds


@register("stability_map", SpringMass)
def _runner_map(model, sweep, *, method, apex_height, speed, energy, max_steps, samples, xtol, rtol,
                atol, memory_limit, settle_tol, sigma, trials, seed, tolerances, study):
    """A passive runner's map, set up: (grid, options, spec, attrs, empty result, the block
    function, the variable that marks a point done, the variables' attributes).  A model's
    package registers its own set-up for :func:`stability_map` (:func:`leglab.model.register`)
    with these arguments and this result."""
    if study is not None:
        raise ValueError("study applies to a ControlledHopper's map")
    if method not in METHODS:
        raise ValueError(f"method must be one of {tuple(METHODS)}; got {method!r}")
    chosen = METHODS[method]
    options = _options(chosen, max_steps, samples, xtol, rtol, atol)
    options |= chosen.options(max_steps=options["max_steps"], settle_tol=settle_tol, sigma=sigma,
                              trials=trials, seed=seed, tolerances=tolerances)
    # (the grid checks its memory as soon as it knows its size, before it builds a runner)
    grid = _Grid(model, sweep, chosen, apex_height, speed, energy,
                 bytes_per_point=chosen.bytes_per_point(options), memory_limit=memory_limit)
    spec = _spec(grid, options)
    attrs = _attrs(grid, options, spec)
    return (grid, options, spec, attrs, chosen.empty(grid.shape, options), _run_block,
            chosen.done_variable, chosen.variables())


def refuse_passive_options(model=None, hint=None, **given):
    """A map of a model other than the runner (a controlled hopper, any model) has no use for
    the passive runner's method options: one given away from :func:`stability_map`'s default
    is an error, not ignored."""
    defaults = inspect.signature(stability_map).parameters
    for name, value in given.items():
        default = defaults[name].default
        if value is not default and value != default:
            kind = type(model).__name__ if model is not None else "ControlledHopper"
            raise ValueError(f"{name}={value!r} applies to a SpringMass's map, not to a {kind}'s"
                             + (f"; {hint}" if hint else ""))


def _options(method, max_steps, samples, xtol, rtol, atol):
    """The numerical options of a runner's map, validated, with the method's default
    tolerances (``method``: a :class:`~leglab.sweep.MapMethod`)."""
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1; got {max_steps!r}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 3:
        raise ValueError(f"samples must be an integer >= 3; got {samples!r}")
    rtol, atol = default_tolerances(method, rtol, atol)
    options = {"max_steps": int(max_steps), "samples": int(samples), "xtol": float(xtol),
               "rtol": rtol, "atol": atol}
    check_interval("rtol", options["rtol"], 1e-14, 1e-3, closed="both")
    check_interval("atol", options["atol"], 1e-16, 1e-3, closed="both")
    return options


def check_memory(grid, memory_limit):
    needed = grid.size * grid.bytes_per_point
    budget = _memory_budget() if memory_limit is None else memory_limit
    if needed > budget:
        raise ValueError(
            f"the grid {' × '.join(map(str, grid.shape))} = {grid.size:,} points would need "
            f"{needed / 2**20:,.0f} MiB for its results, over the limit of {budget / 2**20:,.0f} MiB; "
            "use fewer points or raise memory_limit"
        )


def _attrs(grid, options, spec):
    """Provenance: method, options, version, and every fixed model parameter."""
    model = grid.model
    attrs = {"method": grid.method, "leglab_version": __version__, "leg": type(model.leg).__name__,
             "swept": " ".join(grid.axes), "spec": spec,
             **{f"option_{k}": json.dumps(v) if isinstance(v, dict) else v
                for k, v in options.items()}}
    derived = {"k10": ("stiffness", "spring_stiffness"), "stiffness": ("k10",),
               "spring_stiffness": ("k10",)}
    hidden = {d for n in grid.axes for d in derived.get(n, ())}
    for name in valid_names(model):
        if name in grid.axes or name in hidden:
            continue
        value = grid.fixed.get(name) if PARAMETERS[name].kind == "start" else current_value(model, name)
        if value is not None:
            attrs[f"fixed_{name}"] = float(value)
            attrs[f"fixed_{name}_units"] = PARAMETERS[name].units
    return attrs
