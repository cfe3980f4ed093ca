"""Stability maps of any :class:`leglab.Model`: its parameters and its start swept through the
model interface alone.

:func:`leglab.stability_map` comes here for a model that registers no map of its own (the
runner and the controlled hopper do).  Each grid point is the base model with that point's
parameters (``model.replace``) and a start on its section; the points of a block that share a
model run in one batch of its ``section_map``.
"""

from __future__ import annotations

import itertools
import json

import numpy as np

from .._validate import check_integer
from ..engine.status import StepStatus
from ..model import check_model
from ..parameters import ensure_array

#: the methods of a map of any model: steps to fall, or the gait found from each point's
#: start (Newton on the section map, :func:`leglab.find_gait`) with its multipliers
MODEL_METHODS = ("steps_to_fall", "gait")


class ModelGrid:
    """The validated sweep of a model's map: axes (the model's parameters or the start's
    coordinates), the fixed start, one model per combination of swept parameters."""

    block_kind = "model"
    aux = None

    def __init__(self, model, sweep, method, start):
        check_model(model)
        if method not in MODEL_METHODS:
            raise ValueError(f"method must be one of {MODEL_METHODS} for a {type(model).__name__}; "
                             f"got {method!r}")
        if not isinstance(sweep, dict) or not 1 <= len(sweep) <= 3:
            raise ValueError(f"sweep must be a dict of one to three parameter axes; got {sweep!r}")
        self.section = {q.name: q for q in model.section}
        self.quantities = dict(model.parameters) | self.section
        for name in sweep:
            if name not in self.quantities:
                raise ValueError(f"{name!r} is neither a parameter of this model nor a coordinate of its "
                                 f"section; valid names: {', '.join(self.quantities)}")
        start = {k: v for k, v in (start or {}).items() if v is not None}
        for name in start:
            if name not in self.section:
                raise ValueError(f"start {name!r} is not a coordinate of this model's section "
                                 f"({', '.join(self.section)})")
            if name in sweep:
                raise ValueError(f"{name} is given both as a fixed value ({start[name]!r}) and as a "
                                 "sweep axis")
        missing = [n for n in self.section if n not in start and n not in sweep]
        if missing:
            raise ValueError(f"the map's start needs every coordinate of the section; give "
                             f"{', '.join(missing)} (apex_height=, speed=, start={{...}}) or sweep it")
        self.model, self.method = model, method
        if method == "gait":  # (a Newton per point: small blocks, for the progress and checkpoints)
            self.first_block, self.max_block = 4, 256
        self.axes = {}
        for name, values in sweep.items():
            axis = ensure_array(name, values)
            self.quantities[name].check(axis)
            self.axes[name] = axis
        for n, v in start.items():
            if np.ndim(v) != 0:
                raise ValueError(f"start {n} must be a single number; got {v!r} (shape {np.shape(v)})")
        self.fixed = {n: float(self.section[n].check(v)) for n, v in start.items()}
        self.shape = tuple(v.size for v in self.axes.values())
        self.size = int(np.prod(self.shape))
        self.bytes_per_point = 8 * len(self.section) + 4 + 1
        self.parameter_names = [n for n in self.axes if n not in self.section]
        for corner in itertools.product(*((v.min(), v.max()) for n, v in self.axes.items()
                                          if n in self.parameter_names)):
            model.replace(**dict(zip(self.parameter_names, map(float, corner))))  # (validates)

    def rows(self, flat):
        """The block's models (one object per combination of swept parameters) and their starts
        on the section (rows along ``model.section``)."""
        idx = np.unravel_index(flat, self.shape)
        by_name = {n: self.axes[n][i] for n, i in zip(self.axes, idx)}
        made = {}
        models = []
        for k in range(flat.size):
            key = tuple(float(by_name[n][k]) for n in self.parameter_names)
            if key not in made:
                made[key] = self.model.replace(**dict(zip(self.parameter_names, key))) if key else self.model
            models.append(made[key])
        starts = np.empty((flat.size, len(self.section)))
        for j, name in enumerate(self.section):
            starts[:, j] = by_name[name] if name in by_name else self.fixed[name]
        return models, starts, None, None

    def coords(self):
        return {n: (n, v, {"units": self.quantities[n].unit, "long_name": self.quantities[n].description})
                for n, v in self.axes.items()}


def _takes_tolerances(model) -> bool:
    """Whether the model's ``section_map`` takes ``rtol`` and ``atol``."""
    import inspect

    try:
        names = inspect.signature(model.section_map).parameters
    except (TypeError, ValueError):
        return False
    return "rtol" in names and "atol" in names


def options(method, max_steps, period=1, model=None, rtol=None, atol=None):
    """The map's options.  Steps to fall are counted at a step's tolerances (the runner's
    maps' defaults: 1e-10 / 1e-12) where the model's ``section_map`` takes tolerances, else at
    its own; a gait is solved at the model's own (its section map's defaults, tight)."""
    from .._validate import check_tolerances
    from ..stepping import DEFAULT_ATOL, DEFAULT_RTOL

    out = {"max_steps": check_integer("max_steps", max_steps, 1)}
    if method == "gait":
        out["period"] = check_integer("period", period, 1)
    elif period != 1:
        raise ValueError(f"period applies to method='gait'; got period={period!r} with method={method!r}")
    if model is not None and method == "steps_to_fall" and _takes_tolerances(model):
        out["rtol"], out["atol"] = check_tolerances(DEFAULT_RTOL if rtol is None else rtol,
                                                    DEFAULT_ATOL if atol is None else atol)
    elif rtol is not None or atol is not None:
        raise ValueError(f"rtol and atol apply to the steps_to_fall map of a model whose section_map "
                         f"takes them; a {type(model).__name__}'s {method} map runs at its own")
    return out


def _gait_observables(grid):
    """The observables a model gives of its gaits (``GAIT_OBSERVABLES``: name -> attrs)."""
    return dict(getattr(grid.model, "GAIT_OBSERVABLES", {}))


def empty_result(grid):
    if grid.method == "gait":
        result = {"converged": np.full(grid.shape, -1, np.int8),
                  "stable": np.full(grid.shape, -1, np.int8),
                  "spectral_radius": np.full(grid.shape, np.nan),
                  "iterations": np.full(grid.shape, -1, np.int16)}
        for name in list(grid.section) + list(_gait_observables(grid)):
            result[f"gait_{name}" if name in grid.section else name] = np.full(grid.shape, np.nan)
        return result
    result = {"steps": np.full(grid.shape, -1, np.int32),
              "status": np.full(grid.shape, StepStatus.NOT_RUN, np.int8)}
    for name in grid.section:
        result[f"final_{name}"] = np.full(grid.shape, np.nan)
    return result


def variables(grid):
    if grid.method == "gait":
        out = {"converged": {"long_name": "Newton converged from the point's start (1), not (0), not computed (-1)"},
               "stable": {"long_name": "every non-trivial multiplier inside the unit circle (1), not (0)"},
               "spectral_radius": {"long_name": "largest non-trivial multiplier modulus", "units": "1"},
               "iterations": {"long_name": "Newton iterations", "units": "1"}}
        for name, q in grid.section.items():
            out[f"gait_{name}"] = {"long_name": f"the gait's {q.description}", "units": q.unit}
        return out | _gait_observables(grid)
    out = {"steps": {"long_name": "successful section-to-section steps (cap: max_steps)", "units": "1"},
           "status": {"long_name": "StepStatus that ended the run (0 = reached the cap, -1 = not computed)"}}
    for name, q in grid.section.items():
        out[f"final_{name}"] = {"long_name": f"{q.description} after max_steps steps (NaN: fell)",
                                "units": q.unit}
    return out


def _gait_block(models, starts, o):
    """A block of a gait map: Newton from each point's start (:func:`leglab.find_gait`)."""
    from ..stability.gaits import find_gait

    n = len(models)
    names = [q.name for q in models[0].section] if n else []
    extra = list(getattr(models[0], "GAIT_OBSERVABLES", {})) if n else []
    out = {"converged": np.zeros(n, np.int8), "stable": np.zeros(n, np.int8),
           "spectral_radius": np.full(n, np.nan), "iterations": np.zeros(n, np.int16)}
    out |= {f"gait_{name}": np.full(n, np.nan) for name in names}
    out |= {name: np.full(n, np.nan) for name in extra}
    for k, (model, start) in enumerate(zip(models, starts)):
        try:
            g = find_gait(model, period=o["period"], **dict(zip(names, map(float, start))))
        except ValueError:  # (its first period falls: no gait starts there)
            continue
        out["iterations"][k] = g.iterations
        if not g.converged:
            continue
        out["converged"][k] = 1
        out["stable"][k] = int(g.stable)
        out["spectral_radius"][k] = g.spectral_radius
        for j, name in enumerate(names):
            out[f"gait_{name}"][k] = g.coordinates[j]
        for name, value in (model.gait_observables(g).items() if extra else ()):
            out[name][k] = value
    return out


def run_block(method, models, starts, _unused, _energy, aux, o):
    """One block of a model's map: one ``section_map`` batch per distinct model in it (a
    gait map: a Newton per point)."""
    if method == "gait":
        return _gait_block(models, starts, o)
    n = len(models)
    steps = np.empty(n, np.int32)
    status = np.empty(n, np.int8)
    final = np.full((n, starts.shape[1]), np.nan)
    tolerances = {k: o[k] for k in ("rtol", "atol") if k in o}
    groups = {}
    for k, m in enumerate(models):
        groups.setdefault(id(m), (m, []))[1].append(k)
    many = getattr(type(models[0]), "section_maps", None) if n else None
    if many is not None and len(groups) > 1 and all(type(m) is type(models[0]) for m in models):
        # a class that maps many of its models in one batch: one call, each point its own
        groups = {None: (many, range(n))}
    for m, members in groups.values():
        members = np.asarray(members)
        if m is many:
            result = many(models, starts, steps=o["max_steps"], **tolerances)
        else:
            result = m.section_map(starts[members], steps=o["max_steps"], **tolerances)
        steps[members] = result.steps
        status[members] = result.status
        final[members] = result.states
    names = [q.name for q in models[0].section] if n else []
    return {"steps": steps, "status": status} | {f"final_{name}": final[:, j] for j, name in enumerate(names)}


def setup(model, sweep, *, method, apex_height, speed, start, max_steps, memory_limit, period=1,
          rtol=None, atol=None):
    """:func:`leglab.stability_map`'s set-up for any model (as the runner's:
    ``leglab.sweep.maps._runner_map``)."""
    from .._version import __version__
    from .maps import check_memory

    if method == "gait" and not getattr(model, "section_is_state", False):
        raise ValueError(f"method='gait' needs a model whose section is its state; a "
                         f"{type(model).__name__}'s is not")
    grid = ModelGrid(model, sweep, method, {"apex_height": apex_height, "speed": speed} | dict(start or {}))
    o = options(method, max_steps, period, model, rtol, atol)
    check_memory(grid, memory_limit)
    spec = json.dumps({"model": repr(model), "method": method, "options": o,
                       "axes": {n: v.tolist() for n, v in grid.axes.items()}, "fixed": grid.fixed},
                      sort_keys=True, default=str)
    attrs = {"method": method, "model": repr(model), "leglab_version": __version__,
             "swept": " ".join(grid.axes), "spec": spec,
             **{f"option_{k}": v for k, v in o.items()},
             **{f"fixed_{k}": v for k, v in grid.fixed.items()},
             **{f"fixed_{k}_units": grid.section[k].unit for k in grid.fixed}}
    done = "converged" if method == "gait" else "status"
    return grid, o, spec, attrs, empty_result(grid), run_block, done, variables(grid)
