"""Built-in experiments' configuration: their TOML files read, checked and turned into
runners (degrees at this human edge converted to SI units and radians)."""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from ..legs import Damped, Pantograph, PowerLaw, Telescopic, TwoSegment
from ..runner import SpringMass
from ..parameters import PARAMETERS

__all__ = ["Experiment", "MapSpec", "build_model", "list_experiments", "load_experiment", "to_si"]

LEGS = {"telescopic": Telescopic, "pantograph": Pantograph, "two_segment": TwoSegment,
        "power_law": PowerLaw}
_LEG_FIELDS = {"telescopic": ("rest_length", "stiffness", "k10"),
               "pantograph": ("rest_length", "nu2", "d14", "spring_stiffness", "k10", "preload"),
               "two_segment": ("rest_length", "thigh_length", "shank_length", "knee_stiffness",
                               "rest_angle", "k10"),
               "power_law": ("rest_length", "stiffness", "exponent", "k10")}
_RUNNER_FIELDS = ("mass", "angle_of_attack", "touchdown_length", "liftoff_length", "gravity",
                  "retraction_speed")
#: the geometry each leg needs besides its stiffness (k10% or its own), as alternatives
_LEG_NEEDS = {"telescopic": [("rest_length",)], "pantograph": [("rest_length",), ("nu2",), ("d14",)],
              "two_segment": [("rest_angle",), ("rest_length", "thigh_length")],
              "power_law": [("rest_length",), ("exponent",)]}


#: angle parameters given in degrees at the human edges, with their valid range (deg)
_ANGLES = {"angle_of_attack": (0.0, 90.0), "rest_angle": (0.0, 180.0),
           "retraction_speed": (-3600.0, 3600.0)}  # deg/s


#: the keys of a [[maps]] entry
_MAP_KEYS = ("name", "method", "fixed", "sweep", "vary", "demo_vary", "reference_leg", "options")
#: the map options that count (integers) and the others (numbers)
_INTEGER_OPTIONS = ("samples", "max_steps", "trials", "seed")


def _unknown_key(name, valid, where):
    import difflib

    close = difflib.get_close_matches(name, list(valid), n=1)
    return ValueError(f"{where}: unknown key {name!r}" + (f"; did you mean {close[0]!r}?" if close else "")
                      + f"; valid keys: {', '.join(valid)}")


def check_number(value, where: str, *, integer: bool = False):
    """``value`` if it is a real number (an integer where ``integer``), else a ValueError
    naming ``where``: a config file's ``true``, ``"20000"`` or ``10.5`` for a count is refused,
    not coerced."""
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{where} must be a number; got {value!r} ({type(value).__name__})")
    if integer and not isinstance(value, numbers.Integral):
        raise ValueError(f"{where} must be an integer; got {value!r}")
    return value


def figure_entries(exp, table: str, keys, kinds):
    """The entries of an experiment's ``[[<table>]]`` figures, each with where it stands
    (``exp.table.name``), after checking its keys and its ``kind``."""
    out = []
    for entry in getattr(exp, table):
        where = f"{exp.name}.{table}.{entry.get('name', '?')}"
        unknown = set(entry) - set(keys)
        if unknown:
            raise ValueError(f"{where}: unknown keys {sorted(unknown)}; valid: {sorted(keys)}")
        if entry.get("kind") not in kinds:
            raise ValueError(f"{where}: kind must be one of {kinds}; got {entry.get('kind')!r}")
        out.append((entry, where))
    return out


def check_numbers(values, where: str):
    """Every value of a mapping (or a list's items) a number: :func:`check_number` each."""
    for key, value in values.items():
        items = value if isinstance(value, (list, tuple)) else [value]
        for item in items:
            check_number(item, f"{where}.{key}")


def to_si(values: dict, where: str, names: dict | None = None) -> dict:
    """Convert a human-edge mapping (``*_deg`` angles) to SI/radian names and values.

    Angles are checked in the units and names the user typed (``names`` maps a key to
    how it was given, e.g. ``{"angle_of_attack_deg": "--alpha-deg"}``).  Raises for
    radians given where degrees are expected and the reverse.
    """
    from .._validate import check_interval

    names = names or {}
    out = {}
    for key, value in values.items():
        if key.endswith("_deg"):
            name = key[:-4]
            if name not in _ANGLES:
                raise ValueError(f"{where}: {key!r} is not an angle parameter")
            arr = np.asarray(value, dtype=float)
            if arr.size and np.all(np.abs(arr) <= math.pi / 2) and np.any(arr != 0):
                shown = f"{names[key]} {value!r}" if key in names else f"{key} = {value!r}"
                raise ValueError(f"{where}: {shown} looks like radians; "
                                 "give degrees (e.g. 68), as the name says")
            low, high = _ANGLES[name]
            try:
                check_interval(names.get(key, key), arr if arr.ndim else float(arr), low, high,
                               unit="deg")
            except ValueError as err:
                raise ValueError(f"{where}: {err}") from None
            out[name] = np.radians(arr) if arr.ndim else math.radians(float(arr))
        elif key in _ANGLES:
            raise ValueError(f"{where}: angles in config files and at the CLI are in degrees; "
                             f"write {key}_deg")
        else:
            out[key] = value
    return out


def build_model(config: dict, where: str = "model", names: dict | None = None) -> SpringMass:
    """A :class:`SpringMass` from a ``[model]`` table (degrees converted; ``names`` as in
    :func:`to_si`)."""
    check_numbers({k: v for k, v in config.items() if k != "leg"}, where)
    config = to_si(dict(config), where, names)
    kind = config.pop("leg", None)
    if kind not in LEGS:
        raise ValueError(f"{where}: leg must be one of {sorted(LEGS)}; got {kind!r}")
    damping = config.pop("damping", None)  # any leg, with a damper in parallel
    leg_args = {k: config.pop(k) for k in list(config) if k in _LEG_FIELDS[kind]}
    runner_args = {k: config.pop(k) for k in list(config) if k in _RUNNER_FIELDS}
    if config:
        import difflib

        valid = sorted(set(_LEG_FIELDS[kind]) | set(_RUNNER_FIELDS) | {"leg", "damping"})
        name = next(iter(config))
        close = difflib.get_close_matches(name, valid, n=1)
        raise ValueError(f"{where}: unknown parameter {name!r}"
                         + (f"; did you mean {close[0]!r}?" if close else "")
                         + f"; valid names: {', '.join(valid)}")
    for options in _LEG_NEEDS[kind]:
        if not any(o in leg_args for o in options):
            raise ValueError(f"{where}: a {kind} leg needs {' or '.join(options)}"
                             + (" (with shank_length)" if "thigh_length" in options else ""))
    if kind == "two_segment" and "rest_length" not in leg_args and \
            not {"thigh_length", "shank_length"} <= set(leg_args):
        raise ValueError(f"{where}: a two_segment leg needs rest_length, or thigh_length and shank_length")
    k10 = leg_args.pop("k10", None)
    needed = {"telescopic": "stiffness", "pantograph": "spring_stiffness",
              "two_segment": "knee_stiffness", "power_law": "stiffness"}[kind]
    if k10 is None and needed not in leg_args:
        raise ValueError(f"{where}: a {kind} leg needs {needed} or k10 (N/m)")
    if k10 is not None and needed in leg_args:
        raise ValueError(f"{where}: give {needed} or k10, not both; got {needed} = "
                         f"{leg_args[needed]:g} and k10 = {k10:g}")
    if kind == "telescopic":
        if k10 is not None:
            leg_args["stiffness"] = k10
        leg = Telescopic(**leg_args)
    elif kind == "two_segment":
        if "rest_length" in leg_args:  # equal segments sized to the rest length
            if k10 is None:
                raise ValueError(f"{where}: a two_segment leg given by rest_length needs k10")
            leg = TwoSegment.from_rest_length(leg_args.pop("rest_length"), leg_args.pop("rest_angle"),
                                              k10=k10)
        elif k10 is not None:
            leg = TwoSegment.from_k10(k10, **leg_args)
        else:
            leg = TwoSegment(**leg_args)
    elif k10 is not None:
        leg = LEGS[kind].from_k10(k10, **leg_args)
    else:
        leg = LEGS[kind](**leg_args)
    if "angle_of_attack" not in runner_args:
        raise ValueError(f"{where}: angle_of_attack_deg is required")
    if damping is not None:
        leg = Damped(leg, float(damping))
    return SpringMass(leg, **runner_args)


@dataclass
class MapSpec:
    """One stability map of an experiment (SI units, radians)."""

    name: str
    method: str
    sweep: dict
    fixed: dict = field(default_factory=dict)
    reference_leg: str | None = None
    options: dict = field(default_factory=dict)


@dataclass
class Experiment:
    name: str
    title: str
    figure: str
    description: str
    model: dict
    maps: list
    published: dict
    path: Path | None = None
    branches: list = field(default_factory=list)
    boundaries: list = field(default_factory=list)
    published_table: list = field(default_factory=list)  # [[published]]: the report's table
    hopper: dict = field(default_factory=dict)  # [hopper] and [[hopper_figures]]: experiments/hopper.py
    hopper_figures: list = field(default_factory=list)
    quadruped: dict = field(default_factory=dict)  # [quadruped], [[quadruped_figures]]: experiments/quadruped.py
    quadruped_figures: list = field(default_factory=list)
    poincare_figures: list = field(default_factory=list)  # [[poincare_figures]]: experiments/poincare.py

    def expand(self, demo: bool = False, scale: float = 1.0) -> list[MapSpec]:
        """All maps, with ``vary`` combinations expanded and axes at ``scale`` resolution."""
        specs = []
        for entry in self.maps:
            entry = dict(entry)
            vary = entry.pop("demo_vary" if demo and "demo_vary" in entry else "vary", {}) or {}
            entry.pop("demo_vary", None)
            keys = list(vary)
            for combo in itertools.product(*(vary[k] for k in keys)):
                fixed = dict(entry.get("fixed", {}))
                method = entry.get("method", "steps_to_fall")
                suffix = []
                for key, value in zip(keys, combo):
                    names = key.split(",")
                    values = value if len(names) > 1 else [value]
                    for n, v in zip(names, values):
                        if n == "method":
                            method = v
                        else:
                            fixed[n] = v
                        suffix.append(f"{n}{v}" if n != "method" else str(v))
                sweep = {}
                for axis, bounds in entry.get("sweep", {}).items():
                    if not (isinstance(bounds, list) and len(bounds) == 3):
                        raise ValueError(f"{self.name}: sweep axis {axis!r} must be [start, stop, num]; "
                                         f"got {bounds!r}")
                    start, stop, num = bounds
                    num = max(5, int(round(num * scale)))
                    sweep[axis] = np.linspace(float(start), float(stop), num)
                name = "_".join([entry.get("name", "map")] + suffix)
                options = dict(entry.get("options", {}))
                allowed = {"samples", "max_steps", "settle_tol", "sigma", "trials", "seed"}
                for key in [k for k in fixed if k in allowed]:  # varied options
                    options[key] = fixed.pop(key)
                if set(options) - allowed:
                    raise ValueError(f"{self.name}.{name}: options may set {sorted(allowed)}; "
                                     f"got {sorted(options)}")
                specs.append(MapSpec(name, method, to_si(sweep, f"{self.name}.{name}.sweep"),
                                     to_si(fixed, f"{self.name}.{name}.fixed"),
                                     entry.get("reference_leg"), options))
        return specs


def list_experiments() -> list[str]:
    """Names of the built-in experiments."""
    return sorted(p.name[:-5] for p in resources.files(__package__).iterdir() if p.name.endswith(".toml"))


def load_experiment(name_or_path) -> Experiment:
    """A built-in experiment by name, or an experiment TOML file by path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" and path.exists():
        text, name = path.read_text(), path.stem
    else:
        name = str(name_or_path)
        if name not in list_experiments():
            import difflib

            close = difflib.get_close_matches(name, list_experiments(), n=1)
            raise ValueError(f"unknown experiment {name!r}" + (f"; did you mean {close[0]!r}?" if close else "")
                             + f"; built-in: {', '.join(list_experiments())} (or a path to a .toml file)")
        text = resources.files(__package__).joinpath(f"{name}.toml").read_text()
        path = None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"experiment {name!r}: invalid TOML: {err}") from None
    unknown = set(data) - {"title", "figure", "description", "model", "maps", "branches",
                           "boundaries", "published_min_speed", "published", "hopper", "hopper_figures",
                           "quadruped", "quadruped_figures", "poincare_figures"}
    if unknown:
        raise ValueError(f"experiment {name!r}: unknown top-level keys {sorted(unknown)}")
    own_figures = any(k in data for k in ("hopper_figures", "quadruped_figures", "poincare_figures")) and \
        not any(k in data for k in ("model", "maps", "branches", "boundaries"))
    if not own_figures and ("model" not in data or not any(k in data for k in ("maps", "branches",
                                                                              "boundaries"))):
        raise ValueError(f"experiment {name!r}: needs a [model] table and [[maps]], [[branches]] "
                         "or [[boundaries]] entries (or a [hopper] table and [[hopper_figures]], or "
                         "a [quadruped] table and [[quadruped_figures]])")
    exp = Experiment(name, data.get("title", name), data.get("figure", ""), data.get("description", ""),
                     data.get("model", {}), data.get("maps", []),
                     {"min_speed": data.get("published_min_speed", {})}, path,
                     data.get("branches", []), data.get("boundaries", []),
                     data.get("published", []), data.get("hopper", {}), data.get("hopper_figures", []),
                     data.get("quadruped", {}), data.get("quadruped_figures", []),
                     data.get("poincare_figures", []))
    for k, entry in enumerate(exp.maps):
        where = f"{name}.maps[{k}]" + (f" ({entry['name']})" if isinstance(entry.get("name"), str) else "")
        for key in entry:
            if key not in _MAP_KEYS:
                raise _unknown_key(key, _MAP_KEYS, where)
        for axis, bounds in entry.get("sweep", {}).items():
            if not (isinstance(bounds, list) and len(bounds) == 3):
                raise ValueError(f"{where}.sweep.{axis} must be [start, stop, num]; got {bounds!r}")
            check_number(bounds[0], f"{where}.sweep.{axis}[0] (start)")
            check_number(bounds[1], f"{where}.sweep.{axis}[1] (stop)")
            check_number(bounds[2], f"{where}.sweep.{axis}[2] (num)", integer=True)
        check_numbers(entry.get("fixed", {}), f"{where}.fixed")
        for key, value in entry.get("options", {}).items():
            check_number(value, f"{where}.options.{key}", integer=key in _INTEGER_OPTIONS)
    for entry in exp.published_table:
        missing = {"quantity", "published", "map", "measure"} - set(entry)
        if missing:
            raise ValueError(f"experiment {name!r}: a [[published]] entry needs {sorted(missing)}")
    if exp.model:
        build_model(exp.model, f"{name}.model")  # validate early
    from .gaits import check_entries
    from .hopper import check_hopper_entries
    from .poincare import check_poincare_entries
    from .quadruped import check_quadruped_entries

    check_entries(exp)
    check_poincare_entries(exp)
    check_hopper_entries(exp)
    check_quadruped_entries(exp)
    for spec in exp.expand(scale=0.05):
        _split_fixed(exp, spec)
    return exp


def _split_fixed(exp: Experiment, spec: MapSpec):
    """Model for a map (fixed model parameters applied) and its start values."""
    config = to_si(dict(exp.model), f"{exp.name}.model")
    start = {}
    for key, value in spec.fixed.items():
        if key in ("apex_height", "speed", "energy"):
            start[key] = float(value)
        elif key in PARAMETERS:
            config[key] = value
        else:
            raise ValueError(f"{exp.name}.{spec.name}: unknown fixed parameter {key!r}")
    config = {(k + "_deg" if k in _ANGLES else k):
              (math.degrees(v) if k in _ANGLES else v) for k, v in config.items()}
    if "k10" in spec.sweep or "k10" in spec.fixed:
        for name in ("spring_stiffness", "stiffness", "knee_stiffness"):
            config.pop(name, None)
        config.setdefault("k10", 500.0)
    return build_model(config, f"{exp.name}.{spec.name}"), start


def reference_model(model: SpringMass) -> SpringMass:
    """The SLIP runner with a telescopic leg of the same rest length and k10%."""
    return model.replace(leg=Telescopic(model.leg.rest_length, model.leg.k10),
                         touchdown_length=None, liftoff_length=None)
