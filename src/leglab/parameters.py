"""Sweepable parameters: names, units, and how a value reaches the packed model."""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass

import numpy as np

from .model import Quantity
from .legs import AbstractLeg, Damped, Pantograph, PowerLaw, Tabulated, Telescopic, TwoSegment
from .legs._base import leg_classes

__all__ = ["Parameter", "PARAMETERS", "valid_names", "check_names"]


@dataclass(frozen=True)
class Parameter:
    name: str
    units: str
    long_name: str
    kind: str  # "runner", "leg" or "start"
    legs: tuple[type, ...] = ()  # leg classes it applies to (leg parameters only)
    angle: bool = False

    @property
    def quantity(self) -> Quantity:
        """The parameter as a :class:`leglab.model.Quantity`: its unit and the range of values
        it may take (a model's own checks may narrow it: a touchdown length up to the rest
        length, say)."""
        low, high, closed = _RANGES.get(self.name, (0.0, math.inf, "neither"))
        return Quantity(self.name, self.units, self.long_name, low, high, closed)


PARAMETERS = {p.name: p for p in [
    Parameter("angle_of_attack", "rad", "angle of attack α0", "runner", angle=True),
    Parameter("mass", "kg", "body mass", "runner"),
    Parameter("touchdown_length", "m", "leg length at touchdown", "runner"),
    Parameter("liftoff_length", "m", "leg length at lift-off", "runner"),
    Parameter("gravity", "m/s²", "gravitational acceleration", "runner"),
    Parameter("retraction_speed", "rad/s", "swing-leg retraction speed ω_R", "runner"),
    Parameter("rest_length", "m", "leg rest length L0", "leg", (Telescopic, Pantograph, PowerLaw)),
    Parameter("stiffness", "N/m", "leg stiffness k", "leg", (Telescopic, PowerLaw)),
    Parameter("spring_stiffness", "N/m", "spring stiffness c_spring", "leg", (Pantograph,)),
    Parameter("k10", "N/m", "stiffness at 10 % compression k10%", "leg",
              (Telescopic, Pantograph, PowerLaw, TwoSegment)),
    Parameter("exponent", "1", "power-law exponent p", "leg", (PowerLaw,)),
    Parameter("knee_stiffness", "N·m/rad", "knee spring stiffness c", "leg", (TwoSegment,)),
    Parameter("rest_angle", "rad", "knee rest angle φ0", "leg", (TwoSegment,), angle=True),
    Parameter("thigh_length", "m", "thigh length l1", "leg", (TwoSegment,)),
    Parameter("shank_length", "m", "shank length l2", "leg", (TwoSegment,)),
    Parameter("damping", "N·s/m", "leg damping d", "leg", (Damped,)),
    Parameter("nu2", "1", "shank fraction ν2", "leg", (Pantograph,)),
    Parameter("d14", "1", "spring attachment d14 / L0", "leg", (Pantograph,)),
    Parameter("preload", "1", "spring preload d_pre / d0", "leg", (Pantograph,)),
    Parameter("apex_height", "m", "start apex height y0", "start"),
    Parameter("speed", "m/s", "start apex speed vx0", "start"),
    Parameter("energy", "J", "system energy E", "start"),
]}



def _collect_leg_fields():
    """Each leg class's own sweepable fields (``AbstractLeg.FIELDS``) into :data:`PARAMETERS`
    (a known name applies to the class too), and ``k10`` to every class that sets it
    (``with_k10``): a leg added by the recipe of docs/developing.md needs no entry here."""
    for cls in leg_classes():
        for name, (units, long_name) in cls.FIELDS.items():
            known = PARAMETERS.get(name)
            if known is None:
                PARAMETERS[name] = Parameter(name, units, long_name, "leg", (cls,))
            elif cls not in known.legs:
                PARAMETERS[name] = dataclasses.replace(known, legs=known.legs + (cls,))
        k10 = PARAMETERS["k10"]
        if cls.with_k10 is not AbstractLeg.with_k10 and cls not in k10.legs:
            PARAMETERS["k10"] = dataclasses.replace(k10, legs=k10.legs + (cls,))


_collect_leg_fields()

#: valid ranges (low, high, closed ends) where they are not (0, inf)
_RANGES = {
    "angle_of_attack": (0.0, math.pi / 2, "neither"),
    "retraction_speed": (-math.inf, math.inf, "neither"),
    "rest_angle": (0.0, math.pi, "neither"),
    "damping": (0.0, math.inf, "low"),
    "nu2": (0.0, 1.0, "neither"),
    "preload": (0.0, 1.0, "low"),
    "apex_height": (0.0, math.inf, "neither"),
}


def _applies(p, leg):
    if p.kind != "leg":
        return True
    if isinstance(leg, Damped):
        return p.name == "damping" or isinstance(leg.leg, p.legs)
    return isinstance(leg, p.legs) and not isinstance(leg, Tabulated)


def valid_names(model) -> list[str]:
    """Parameter names that apply to this runner's leg."""
    return [p.name for p in PARAMETERS.values() if _applies(p, model.leg)]


def check_names(names, model, what="sweep parameter"):
    """Raise a ValueError for unknown names, listing the valid ones and the closest."""
    valid = valid_names(model)
    for name in names:
        if name not in valid:
            hint = difflib.get_close_matches(name, valid, n=1)
            close = f"; did you mean {hint[0]!r}?" if hint else ""
            extra = ""
            if name in PARAMETERS:
                extra = f" ({name!r} does not apply to a {type(model.leg).__name__} leg)"
            elif name.endswith("_deg") and name[:-4] in valid:
                extra = " (the Python API takes radians; degrees only at the CLI and in TOML files)"
            raise ValueError(f"unknown {what} {name!r}{extra}{close}; valid names: {', '.join(valid)}")


def build_leg(base, values: dict):
    """The base leg with some leg parameters changed (``k10`` converted for its class)."""
    values = dict(values)
    k10 = values.pop("k10", None)
    damping = values.pop("damping", None)
    if isinstance(base, Damped):
        inner = build_leg(base.leg, values | ({"k10": k10} if k10 is not None else {}))
        return Damped(inner, base.damping if damping is None else damping)
    leg = dataclasses.replace(base, **values) if values else base
    if k10 is not None:
        leg = leg.with_k10(float(k10))
    return leg


def current_value(model, name):
    """The model's own value of a parameter (for attrs)."""
    p = PARAMETERS[name]
    if p.kind == "runner":
        return getattr(model, name)
    if p.kind == "leg":
        leg = model.leg
        if name == "k10":
            return leg.k10
        if isinstance(leg, Damped) and name != "damping":
            leg = leg.leg
        return getattr(leg, name)
    return None


def ensure_array(name, values):
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"sweep axis {name!r} must be a non-empty 1-D sequence; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"sweep axis {name!r} must be finite; got {values!r}")
    if arr.size > 1 and not np.all(np.diff(arr) > 0):
        raise ValueError(f"sweep axis {name!r} must be strictly increasing; got {arr[:6].tolist()}...")
    return arr
