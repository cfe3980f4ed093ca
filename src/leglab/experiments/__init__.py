"""Built-in experiments: TOML files, one per published figure, and their runner.

A file has ``title``, ``figure`` (what it reproduces), ``[model]`` (the runner,
angles in degrees as ``*_deg``) and ``[[maps]]`` entries, each with ``method``,
``fixed`` values, ``sweep = {name = [start, stop, num]}`` and optionally
``vary`` (one map per combination; a key ``"a,b"`` varies two parameters
together) and ``reference_leg = "telescopic"`` (the SLIP region of equal k10%
drawn in grey behind).  ``demo_vary`` replaces ``vary`` in the coarse demo.
"""

# (_ANGLES, _split_fixed and _format_summary: for the CLI and the gait experiments)
from .config import (_ANGLES, LEGS, Experiment, MapSpec, _split_fixed, build_model,  # noqa: F401
                     check_number, check_numbers, list_experiments, load_experiment, reference_model,
                     to_si)
from .run import _format_summary, run_experiment, summarize  # noqa: F401

__all__ = ["Experiment", "LEGS", "MapSpec", "build_model", "check_number", "check_numbers",
           "list_experiments", "load_experiment", "reference_model", "run_experiment", "summarize",
           "to_si"]
