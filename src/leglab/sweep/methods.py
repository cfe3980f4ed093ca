"""The methods of a runner's stability map, one object each, registered by name.

A method says what it computes at each grid point and how: its variables (with units and,
for codes, ``flag_values`` and ``flag_meanings``), its empty result, the bytes a point holds,
its block sizes, the variable that marks a point done, the options it takes, and
``run_block``, which computes a block of points from their packed runner rows and starts.
:func:`leglab.stability_map` looks the method up in :data:`METHODS`; a user's own method is
an object of the same shape given to :func:`register_method` (``tests/test_maps.py`` registers
one).  A method registered in a process is known to that process only: a Dask worker runs the
methods its own import of leglab registers.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import check_integer, check_interval
from ..engine._layout import OUT_APEX, OUT_SPEED, OUT_WIDTH
from ..engine.batch import run_batch
from ..engine.status import StepStatus
from ..stability import _kernels as _fp
from ..stability.fixed_points import FIXED_POINT_ATOL, FIXED_POINT_RTOL
from ..stepping import DEFAULT_ATOL, DEFAULT_RTOL
from . import robust_blocks as _rb
from .robust_blocks import steps_dtype

__all__ = ["MapMethod", "METHODS", "register_method", "steps_dtype"]

_STATUS_FLAGS = {"flag_values": [s.value for s in StepStatus],
                 "flag_meanings": " ".join(s.name.lower() for s in StepStatus)}


class MapMethod:
    """The base of a map method.  Subclasses set the class attributes and define
    :meth:`empty`, :meth:`run_block` and, where they take options of their own,
    :meth:`options`."""

    #: the name stability_map's ``method=`` takes
    name = ""
    #: one line on what it computes (``leglab map --help`` and the docs list it)
    summary = ""
    #: the variable whose -1 (or NaN) marks a point not yet computed
    done_variable = ""
    #: points in the first block, and the most in one block (the blocks between are sized to
    #: take about a quarter of a second)
    first_block = 1024
    max_block = 16384
    #: whether its default tolerances are the fixed-point work's (tighter) instead of a step's
    tight = False
    #: whether it works at a fixed energy (the apex map): energy may be given or swept, and
    #: every runner of the grid must keep its energy
    at_energy = False

    def variables(self) -> dict:
        """Each variable's attributes (``long_name``, ``units``, flags)."""
        raise NotImplementedError

    def empty(self, shape, options) -> dict:
        """The result arrays, filled with 'not computed'."""
        raise NotImplementedError

    def bytes_per_point(self, options) -> int:
        return sum(a.itemsize for a in self.empty((1,), options).values()) + 1

    def options(self, *, max_steps, settle_tol, sigma, trials, seed, tolerances) -> dict:
        """The options of its own, validated (none by default)."""
        return {}

    def run_block(self, rows, y0, v0, energy, aux, options) -> dict:
        """The results of a block of points: packed runner rows, start apexes (and the
        energy, for a method at fixed energy)."""
        raise NotImplementedError

    def __repr__(self):
        return f"<map method {self.name!r}: {self.summary}>"


class StepsToFall(MapMethod):
    name = "steps_to_fall"
    summary = "successful steps from the start, up to max_steps (the seed's criterion)"
    done_variable = "status"
    first_block, max_block = 4096, 65536

    def variables(self):
        return {"steps": {"long_name": "successful steps before the fall (cap: max_steps)", "units": "1"},
                "status": {"long_name": "StepStatus that ended the run (0 = cap reached, -1 = not computed)",
                           **_STATUS_FLAGS},
                "final_apex_height": {"long_name": "last apex height reached", "units": "m"},
                "final_speed": {"long_name": "last apex speed reached", "units": "m/s"}}

    def empty(self, shape, options):
        return {"steps": np.full(shape, -1, steps_dtype(options["max_steps"])),
                "status": np.full(shape, StepStatus.NOT_RUN, np.int8),
                "final_apex_height": np.full(shape, np.nan),
                "final_speed": np.full(shape, np.nan)}

    def run_block(self, rows, y0, v0, energy, aux, options):
        n = rows.shape[0]
        out = np.empty((n, OUT_WIDTH))
        count = np.empty(n, np.int32)
        status = np.empty(n, np.int8)
        run_batch(rows, aux, y0, v0, options["max_steps"], options["rtol"], options["atol"], out,
                  count, status, True)
        return {"steps": count, "status": status, "final_apex_height": out[:, OUT_APEX],
                "final_speed": out[:, OUT_SPEED]}


class ApexMap(MapMethod):
    name = "apex_map"
    summary = "the most stable fixed point of the apex return map at the start's energy"
    done_variable = "stable"
    first_block, max_block = 128, 4096
    tight = True
    at_energy = True

    def variables(self):
        return {
            "stable": {"long_name": "a stable fixed point of the apex return map exists (1), "
                                    "none (0), not computed (-1)",
                       "flag_values": [-1, 0, 1], "flag_meanings": "not_computed none stable"},
            "n_fixed_points": {"long_name": "number of fixed points of the apex return map", "units": "1"},
            "defined_samples": {"long_name": "samples of the apex return map where it is defined",
                                "units": "1"},
            "apex_height_star": {"long_name": "apex height y* of the most stable fixed point", "units": "m"},
            "speed_star": {"long_name": "apex speed of the most stable fixed point", "units": "m/s"},
            "multiplier": {"long_name": "Floquet multiplier λ = P'(y*) of the most stable fixed point",
                           "units": "1"},
            "multiplier_error": {"long_name": "estimated error of the multiplier", "units": "1"}}

    def empty(self, shape, options):
        return {"stable": np.full(shape, -1, np.int8),
                "n_fixed_points": np.full(shape, -1, np.int8),
                "defined_samples": np.full(shape, -1, np.int16),
                "apex_height_star": np.full(shape, np.nan),
                "speed_star": np.full(shape, np.nan),
                "multiplier": np.full(shape, np.nan),
                "multiplier_error": np.full(shape, np.nan)}

    def run_block(self, rows, y0, v0, energy, aux, options):
        n = rows.shape[0]
        out = np.empty((n, _fp.FP_WIDTH))
        found = np.empty(n, np.int32)
        defined = np.empty(n, np.int32)
        _fp.stable_fixed_point_batch(n, _fp.FixedPointBatch(
            rows, aux, energy, int(options["samples"]), float(options["xtol"]), float(options["rtol"]),
            float(options["atol"]), out, found, defined))
        mult = out[:, _fp.FP_MULTIPLIER]
        return {"stable": (np.abs(mult) < 1.0).astype(np.int8), "n_fixed_points": found,
                "defined_samples": defined, "apex_height_star": out[:, _fp.FP_APEX],
                "speed_star": out[:, _fp.FP_SPEED], "multiplier": mult,
                "multiplier_error": out[:, _fp.FP_MULTIPLIER_ERROR]}


class Basin(MapMethod):
    name = "basin"
    summary = "where each start leads: a fall, a period-1 or period-2 gait, or no settled gait"
    done_variable = "outcome"
    first_block, max_block = 1024, 16384

    def variables(self):
        steps = StepsToFall().variables()
        return {
            "outcome": {"long_name": "where the start leads: " + ", ".join(
                f"{k} = {v}" for k, v in _rb.OUTCOMES.items()) + ", -1 = not computed",
                "flag_values": [-1, *_rb.OUTCOMES], "flag_meanings": "not_computed fell period_1 "
                "period_2 unsettled"},
            "steps": steps["steps"], "status": steps["status"],
            "settle_steps": {"long_name": "steps until every later apex stays within the settling "
                                          "tolerance of the final gait (-1: not settled)", "units": "1"},
            "final_apex_height": steps["final_apex_height"], "final_speed": steps["final_speed"]}

    def empty(self, shape, options):
        dtype = steps_dtype(options["max_steps"])
        return {"outcome": np.full(shape, _rb.NOT_COMPUTED, np.int8),
                "steps": np.full(shape, -1, dtype),
                "status": np.full(shape, StepStatus.NOT_RUN, np.int8),
                "settle_steps": np.full(shape, -1, dtype),
                "final_apex_height": np.full(shape, np.nan),
                "final_speed": np.full(shape, np.nan)}

    def options(self, *, max_steps, settle_tol, sigma, trials, seed, tolerances):
        check_interval("settle_tol", settle_tol, 0.0, 0.1, closed="right")
        if max_steps < 4:
            raise ValueError(f"max_steps must be >= 4 for method='basin' (period-2 gaits are "
                             f"recognised over the last steps); got {max_steps}")
        return {"settle_tol": float(settle_tol)}

    def run_block(self, rows, y0, v0, energy, aux, options):
        return _rb.basin_block(rows, aux, y0, v0, options)


class RoughGround(MapMethod):
    name = "rough_ground"
    summary = "the mean first-passage time over random ground (runs of max_steps steps)"
    done_variable = "mean_steps"
    first_block, max_block = 4, 256

    def variables(self):
        return {
            "mfpt": {"long_name": "mean first-passage time: expected steps before a fall on rough "
                                  "ground (inf: no run fell)", "units": "1"},
            "mfpt_low": {"long_name": "lower end of the MFPT's 95 % confidence interval", "units": "1"},
            "mfpt_high": {"long_name": "upper end of the MFPT's 95 % confidence interval", "units": "1"},
            "fall_fraction": {"long_name": "fraction of the runs that fell within max_steps", "units": "1"},
            "mean_steps": {"long_name": "mean steps of the runs (capped at max_steps)", "units": "1"}}

    def empty(self, shape, options):
        return {name: np.full(shape, np.nan) for name in self.variables()}

    def options(self, *, max_steps, settle_tol, sigma, trials, seed, tolerances):
        if sigma is None:
            raise ValueError("method='rough_ground' needs sigma, the ground heights' standard "
                             "deviation (m)")
        check_interval("sigma", sigma, 0.0, 1.0, closed="right", unit="m")
        return {"sigma": float(sigma), "trials": check_integer("trials", trials, 1, 1_000_000),
                "seed": check_integer("seed", seed, 0)}

    def run_block(self, rows, y0, v0, energy, aux, options):
        return _rb.rough_block(rows, aux, y0, v0, options)


class Tolerance(MapMethod):
    name = "tolerance"
    summary = "the fraction of designs within manufacturing tolerances that run max_steps steps"
    done_variable = "robust_fraction"
    first_block, max_block = 16, 1024

    def variables(self):
        return {"robust_fraction": {"long_name": "fraction of the designs sampled within the tolerances "
                                                 "that run max_steps steps without a fall", "units": "1"}}

    def empty(self, shape, options):
        return {"robust_fraction": np.full(shape, np.nan)}

    def options(self, *, max_steps, settle_tol, sigma, trials, seed, tolerances):
        if not isinstance(tolerances, dict) or not tolerances:
            raise ValueError("method='tolerance' needs tolerances, e.g. {'k10': 0.1, "
                             "'angle_of_attack': numpy.radians(2)}; names: "
                             + ", ".join(_rb.TOLERANCES))
        checked = {}
        for name, width in tolerances.items():
            if name not in _rb.TOLERANCES:
                raise ValueError(f"tolerance {name!r} is not supported; valid names: "
                                 f"{', '.join(_rb.TOLERANCES)}")
            high = 0.9 if _rb.TOLERANCES[name] == "relative" else math.inf
            checked[name] = float(check_interval(f"tolerances[{name!r}]", width, 0.0, high,
                                                 closed="left"))
        return {"tolerances": checked, "trials": check_integer("trials", trials, 1, 100_000),
                "seed": check_integer("seed", seed, 0)}

    def run_block(self, rows, y0, v0, energy, aux, options):
        return _rb.tolerance_block(rows, aux, y0, v0, options)


#: the runner's map methods by name (stability_map's ``method=``)
METHODS: dict[str, MapMethod] = {}


def register_method(method: MapMethod) -> MapMethod:
    """Make ``method`` (a :class:`MapMethod`) available to :func:`leglab.stability_map` of a
    runner under its ``name``; a name already taken is refused."""
    if not isinstance(method, MapMethod) or not method.name or not method.done_variable:
        raise ValueError(f"method must be a leglab.sweep.MapMethod with a name and a done_variable; "
                         f"got {method!r}")
    if method.name in METHODS:
        raise ValueError(f"a map method named {method.name!r} is registered already")
    if method.done_variable not in method.variables():
        raise ValueError(f"{method.name}: done_variable {method.done_variable!r} is not one of its "
                         f"variables ({', '.join(method.variables())})")
    METHODS[method.name] = method
    return method


for _method in (StepsToFall(), ApexMap(), Basin(), RoughGround(), Tolerance()):
    register_method(_method)


def default_tolerances(method: MapMethod, rtol, atol):
    """The method's tolerances: given, else the fixed-point work's (tight) or a step's."""
    rtol = rtol if rtol is not None else FIXED_POINT_RTOL if method.tight else DEFAULT_RTOL
    atol = atol if atol is not None else FIXED_POINT_ATOL if method.tight else DEFAULT_ATOL
    return float(rtol), float(atol)
