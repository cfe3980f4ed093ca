"""The model interface: what every analysis asks of a model.

An analysis (gaits, continuation, maps, basins, rough ground) sees a model through
:class:`Model` alone: the state at its Poincaré section, by name and unit; its parameters,
by name, unit and valid range; whether it keeps its energy; and its batched section map,
many states at once to the states ``steps`` sections later, with a status for each.
:class:`~leglab.SpringMass` and :class:`~leglab.ControlledHopper` are models; so is any
object with these members, a model written by a user, or one that steps in another library.

A model's own package may register a faster implementation of an analysis for it
(:func:`register`; the passive runner's compiled Newton, say), which the analysis takes
instead of its generic algorithm.  The registry lives here, below both the models and the
analyses, so that neither imports the other to find it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ._validate import check_integer

__all__ = ["Model", "Quantity", "SectionMap", "check_model", "check_section_map", "implementation",
           "parameter_value", "register", "section_states"]


@dataclass(frozen=True)
class Quantity:
    """A named quantity of a model: a coordinate of its section state, or a parameter.

    ``low`` and ``high`` bound its valid values (open bounds: a value must lie strictly
    between them unless ``closed`` names the ends that belong to the range, "low", "high"
    or "both").
    """

    name: str
    unit: str
    description: str
    low: float = -math.inf
    high: float = math.inf
    closed: str = "neither"

    def __post_init__(self):
        if self.closed not in ("neither", "low", "high", "both"):
            raise ValueError(f"closed must be 'neither', 'low', 'high' or 'both'; got {self.closed!r}")

    @property
    def range(self) -> str:
        """The valid range as text, with its unit: ``(0, 1.5708) rad``."""
        left = "[" if self.closed in ("low", "both") else "("
        right = "]" if self.closed in ("high", "both") else ")"
        return f"{left}{self.low:.6g}, {self.high:.6g}{right}{' ' + self.unit if self.unit else ''}"

    def contains(self, value) -> np.ndarray:
        """Whether each value lies in the range (NaN does not)."""
        v = np.asarray(value, dtype=float)
        above = v >= self.low if self.closed in ("low", "both") else v > self.low
        below = v <= self.high if self.closed in ("high", "both") else v < self.high
        return above & below

    def check(self, value):
        """``value`` as floats if every one lies in the range; else a ValueError naming the
        quantity, the first value outside it and the range."""
        if isinstance(value, (bool, np.bool_, str)):
            raise TypeError(f"{self.name} must be a number ({self.unit}); got {value!r}")
        try:
            v = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"{self.name} must be a number ({self.unit}); got {value!r}") from None
        bad = ~self.contains(v)
        if np.any(bad):
            first = v[bad].ravel()[0] if v.ndim else float(v)
            raise ValueError(f"{self.name} must be in {self.range}; got {first:.6g}")
        return float(v) if v.ndim == 0 else v


@dataclass(frozen=True)
class SectionMap:
    """States ``steps`` sections on (rows along the section's coordinates), a status per
    state (:class:`~leglab.StepStatus`: ``OK``, or why the model fell) and the sections
    reached before it fell.  The states are NaN where the model fell."""

    states: np.ndarray
    status: np.ndarray
    steps: np.ndarray


@runtime_checkable
class Model(Protocol):
    """What every analysis asks of a model (see the module's docstring, and docs/model.md,
    "The model interface").

    Attributes
    ----------
    section : tuple of Quantity
        The coordinates of the state at the Poincaré section, in order (the passive runner's:
        apex height and speed).
    parameters : mapping of str to Quantity
        The parameters :meth:`replace` takes by name, with units and valid ranges (the
        quantities continuation follows and maps sweep).
    conservative : bool
        Whether the model keeps its energy; one multiplier of its gaits is then 1 (the
        energy's direction), and the model has ``energy(*coordinates)``.
    section_is_state : bool
        Whether the next section state depends on the section state alone.  A model with
        memory beyond its section (the controlled hopper's controller and its replayed
        stance) says False: ``section_map(s, steps=k)`` then runs ``k`` sections on from
        ``s`` with that memory started anew, and its gaits come from an implementation
        registered for it.
    """

    section: tuple[Quantity, ...]
    parameters: Mapping[str, Quantity]
    conservative: bool
    section_is_state: bool

    def replace(self, **changes) -> Model:
        """The model with some parameters changed (a new object; models are immutable)."""

    def section_map(self, states, *, steps: int = 1) -> SectionMap:
        """States ``steps`` sections on from many states at once (rows of ``states``, along
        :attr:`section`); a model running on leglab's engine does it in compiled code, one
        that steps in another library may do it from Python, releasing the GIL."""


#: what an analysis needs of every model.  Optional members: ``energy(*coordinates)`` (a
#: conservative model's energy, which its gaits keep); ``value(name)``, a parameter's current
#: value (else the attribute of that name: see :func:`parameter_value`); ``observables(state)``
#: (a dict of name to (value, attrs) that a branch reports instead of the coordinates); and
#: ``simulate(state, *, steps)``, one trajectory, whose result gives :func:`leglab.animate` its
#: samples and its runner (``_animation_samples()``, ``_animation_runner()``); a runner's is
#: :func:`leglab.simulate`.
_MEMBERS = ("section", "parameters", "conservative", "section_is_state", "replace", "section_map")


def check_model(model, what: str = "model") -> Model:
    """``model`` if it has every member of :class:`Model`, else a TypeError naming those it
    lacks."""
    missing = [name for name in _MEMBERS if not hasattr(model, name)]
    if missing:
        raise TypeError(f"{what} must be a leglab.Model (a SpringMass, a ControlledHopper, or an "
                        f"object with {', '.join(_MEMBERS)}); got {model!r}, which has no "
                        f"{', '.join(missing)}")
    return model


def parameter_value(model, name: str) -> float:
    """A model's current value of its parameter ``name``: ``model.value(name)`` where the model
    has that method, else its attribute of that name."""
    if hasattr(model, "value"):
        return float(model.value(name))
    if not hasattr(model, name):
        raise ValueError(f"the model has neither value() nor an attribute {name!r}: give it a "
                         "value(name) method returning each parameter's current value")
    return float(getattr(model, name))


def check_section_map(model, states, steps) -> tuple[np.ndarray, int]:
    """A section map's arguments, checked: ``states`` as a float array of rows along
    ``model.section``, ``steps`` an integer >= 1 (for implementations of ``section_map``)."""
    states = np.asarray(states, dtype=float)
    width = len(model.section)
    if states.ndim != 2 or states.shape[1] != width:
        names = ", ".join(q.name for q in model.section)
        raise ValueError(f"states must be rows of ({names}); got shape {states.shape}")
    return states, check_integer("steps", steps, 1)


def section_states(model, apex_height=None, speed=None, coordinates=None, *, what="guess"):
    """Section states from their coordinates by name (``apex_height`` and ``speed`` first, the
    others in ``coordinates``): each coordinate checked against its range, a missing or
    unknown one named, and all broadcast together.  Returns an array of shape
    ``broadcast shape + (len(model.section),)``: one state (a vector) for scalar coordinates."""
    given = dict(coordinates or {})
    for name, value in (("apex_height", apex_height), ("speed", speed)):
        if value is not None:
            given[name] = value
    names = [q.name for q in model.section]
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise ValueError(f"{unknown[0]} is not a coordinate of this model's section "
                         f"({', '.join(names)})")
    missing = [n for n in names if n not in given]
    if missing:
        raise ValueError(f"the {what} needs every coordinate of the section ({', '.join(names)}); "
                         f"missing: {', '.join(missing)}")
    columns = [np.asarray(q.check(given[q.name]), dtype=float) for q in model.section]
    try:
        columns = np.broadcast_arrays(*columns)
    except ValueError:
        shapes = ", ".join(f"{n} {np.shape(given[n])}" for n in names)
        raise ValueError(f"the {what}'s coordinates do not broadcast together ({shapes})") from None
    return np.stack(columns, axis=-1)


_REGISTERED: dict[str, list[tuple[type, Callable]]] = {}


def register(analysis: str, cls: type) -> Callable[[Callable], Callable]:
    """Register the decorated function as ``analysis``'s implementation for models of class
    ``cls`` (and its subclasses); the analysis calls it with its own arguments."""
    def decorate(function):
        _REGISTERED.setdefault(analysis, []).append((cls, function))
        return function
    return decorate


def implementation(analysis: str, model) -> Callable | None:
    """The implementation of ``analysis`` registered for ``model``'s class (the nearest class
    in its method resolution order), or None: the analysis' generic algorithm applies."""
    entries = _REGISTERED.get(analysis, ())
    for cls in type(model).__mro__:
        for registered, function in entries:
            if registered is cls:
                return function
    return None


def froude(speed, leg_length, gravity: float = 9.81):
    """The Froude number Fr = vx² / (g L0) (seed §2.2.4, after Alexander & Jayes 1983): a
    speed made dimensionless by the leg length.  Fr = 1 is 1.25 m/s for the Cheetah's
    0.16 m leg; cats trot near Fr = 1.

    Examples
    --------
    >>> import leglab
    >>> round(leglab.froude(1.25, 0.16), 4)
    0.9955
    """
    from ._validate import check_interval, check_positive

    speed = np.asarray(check_interval("speed", speed, 0.0, math.inf, closed="low", unit="m/s"), float)
    L = check_positive("leg_length", leg_length, "m", scalar=True)
    g = check_positive("gravity", gravity, "m/s²", scalar=True)
    out = speed * speed / (g * L)
    return float(out) if out.ndim == 0 else out


def froude_length(model) -> float | None:
    """The leg length a model's Froude number is taken with (its leg's rest length; a
    quadruped's legs' mean), or None for a model without legs."""
    leg = getattr(model, "leg", None)
    if leg is not None and hasattr(leg, "rest_length"):
        return float(leg.rest_length)
    legs = [getattr(model, name, None) for name in ("front_leg", "hind_leg")]
    lengths = [float(leg.rest_length) for leg in legs if leg is not None and hasattr(leg, "rest_length")]
    return sum(lengths) / len(lengths) if lengths else None
