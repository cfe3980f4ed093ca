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

#: the methods of a map of any model
MODEL_METHODS = ("steps_to_fall",)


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


def options(method, max_steps):
    return {"max_steps": check_integer("max_steps", max_steps, 1)}


def empty_result(grid):
    result = {"steps": np.full(grid.shape, -1, np.int32),
              "status": np.full(grid.shape, StepStatus.NOT_RUN, np.int8)}
    for name in grid.section:
        result[f"final_{name}"] = np.full(grid.shape, np.nan)
    return result


def variables(grid):
    out = {"steps": {"long_name": "successful section-to-section steps (cap: max_steps)", "units": "1"},
           "status": {"long_name": "StepStatus that ended the run (0 = reached the cap, -1 = not computed)"}}
    for name, q in grid.section.items():
        out[f"final_{name}"] = {"long_name": f"{q.description} after max_steps steps (NaN: fell)",
                                "units": q.unit}
    return out


def run_block(method, models, starts, _unused, _energy, aux, o):
    """One block of a model's map: one ``section_map`` batch per distinct model in it."""
    n = len(models)
    steps = np.empty(n, np.int32)
    status = np.empty(n, np.int8)
    final = np.full((n, starts.shape[1]), np.nan)
    groups = {}
    for k, m in enumerate(models):
        groups.setdefault(id(m), (m, []))[1].append(k)
    for m, members in groups.values():
        members = np.asarray(members)
        result = m.section_map(starts[members], steps=o["max_steps"])
        steps[members] = result.steps
        status[members] = result.status
        final[members] = result.states
    names = [q.name for q in models[0].section] if n else []
    return {"steps": steps, "status": status} | {f"final_{name}": final[:, j] for j, name in enumerate(names)}


def setup(model, sweep, *, method, apex_height, speed, start, max_steps, memory_limit):
    """:func:`leglab.stability_map`'s set-up for any model (as the runner's:
    ``leglab.sweep.maps._runner_map``)."""
    from .._version import __version__
    from .maps import check_memory

    grid = ModelGrid(model, sweep, method, {"apex_height": apex_height, "speed": speed} | dict(start or {}))
    o = options(method, max_steps)
    check_memory(grid, memory_limit)
    spec = json.dumps({"model": repr(model), "method": method, "options": o,
                       "axes": {n: v.tolist() for n, v in grid.axes.items()}, "fixed": grid.fixed},
                      sort_keys=True, default=str)
    attrs = {"method": method, "model": repr(model), "leglab_version": __version__,
             "swept": " ".join(grid.axes), "spec": spec,
             **{f"option_{k}": v for k, v in o.items()},
             **{f"fixed_{k}": v for k, v in grid.fixed.items()},
             **{f"fixed_{k}_units": grid.section[k].unit for k in grid.fixed}}
    return grid, o, spec, attrs, empty_result(grid), run_block, "status", variables(grid)
