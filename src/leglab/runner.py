"""The passive spring-mass runner: a leg, a point mass and a leg-placement policy."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._validate import check_angle, check_interval, check_positive, check_tolerances
from .engine.batch import run_batch
from .engine._layout import (ANGLE, GRAVITY, L_LO, L_TD, LEG, MASS, MIN_LENGTH, MODEL_WIDTH,
                             OUT_APEX, OUT_SPEED, OUT_WIDTH, RETRACTION_SPEED)
from .legs import AbstractLeg
from .legs._laws import DAMPING
from .model import Quantity, SectionMap, check_section_map
from .parameters import PARAMETERS, build_leg, current_value, valid_names

__all__ = ["SpringMass", "STANDARD_GRAVITY", "pack_models"]

#: Gravitational acceleration used throughout the seed (m/s²).
STANDARD_GRAVITY = 9.81

#: the passive runner's Poincaré section: the apex of its flight
SECTION = (Quantity("apex_height", "m", "COM height at the apex", 0.0, math.inf),
           Quantity("speed", "m/s", "horizontal COM speed at the apex", 0.0, math.inf))
#: the section map's tolerances (leglab.step's)
SECTION_RTOL, SECTION_ATOL = 1e-10, 1e-12


@dataclass(frozen=True)
class SpringMass:
    """Passive, energy-conservative spring-mass runner (SLIP) on any leg.

    Parameters
    ----------
    leg : AbstractLeg
        The leg model (:class:`~leglab.Telescopic`, :class:`~leglab.Pantograph`, ...).
    mass : float
        Point mass m (kg).
    angle_of_attack : float
        Leg angle α0 at touchdown, measured from the ground, foot ahead of the
        centre of mass (rad, in (0, π/2)).  With swing-leg retraction this is
        the leg angle at apex (α_R of Seyfarth et al. 2003).
    touchdown_length : float, optional
        Leg length at touchdown (m); default the rest length.  A shorter length
        is the seed's pre-compressed landing (§2.2.2).
    liftoff_length : float, optional
        Leg length at which the foot leaves the ground (m); default the
        touchdown length, which keeps the runner energy-conservative.  A lift-off
        length other than the touchdown length adds (longer) or removes
        (shorter) the elastic energy between the two every step.
    gravity : float, optional
        Gravitational acceleration (m/s²), default 9.81.
    retraction_speed : float, optional
        Swing-leg retraction (rad/s): from apex the leg rotates towards the
        vertical at this constant angular speed until touchdown, so the landing
        angle depends on the flight time (Seyfarth, Geyer & Herr 2003).  Default
        0: a fixed angle of attack.  Negative values protract the leg.

    References
    ----------
    Seyfarth, Geyer & Herr (2003), "Swing-leg retraction: a simple control
    model for stable running", J. Exp. Biol. 206:2547–2555.

    Examples
    --------
    >>> import numpy as np, leglab
    >>> runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), mass=80.0,
    ...                            angle_of_attack=np.radians(68))
    >>> round(runner.touchdown_height, 4)
    0.9272
    """

    leg: AbstractLeg
    mass: float
    angle_of_attack: float
    touchdown_length: float | None = None
    liftoff_length: float | None = None
    gravity: float = STANDARD_GRAVITY
    retraction_speed: float = 0.0

    def __post_init__(self):
        set_ = object.__setattr__
        if not isinstance(self.leg, AbstractLeg):
            raise ValueError(f"leg must be a leglab leg model (e.g. leglab.Telescopic); got {self.leg!r}")
        set_(self, "mass", check_positive("mass", self.mass, "kg", scalar=True))
        set_(self, "angle_of_attack", check_angle("angle_of_attack", self.angle_of_attack, scalar=True))
        set_(self, "gravity", check_positive("gravity", self.gravity, "m/s²", scalar=True))
        set_(self, "retraction_speed", check_interval("retraction_speed", self.retraction_speed,
                                                      -1e3, 1e3, closed="both", unit="rad/s", scalar=True))
        L0 = self.leg.rest_length
        for name in ("touchdown_length", "liftoff_length"):
            value = getattr(self, name)
            default = L0 if name == "touchdown_length" else self.touchdown_length
            value = default if value is None else check_interval(
                name, value, self.leg.min_length, L0, closed="right", unit="m",
                hint="between the leg's shortest geometric length and its rest length", scalar=True,
            )
            set_(self, name, float(value))

    @classmethod
    def _validated(cls, leg, mass, angle_of_attack, touchdown_length, gravity) -> SpringMass:
        """The runner ``SpringMass(leg, mass, angle_of_attack, touchdown_length=touchdown_length,
        gravity=gravity)`` from values its caller has checked as :meth:`__post_init__` does
        (floats, in range), without checking them again (a controlled hopper's passive runner,
        made for every hopper of a batch, where the checks would be a good part of its set-up)."""
        runner = object.__new__(cls)
        set_ = object.__setattr__
        for name, value in (("leg", leg), ("mass", mass), ("angle_of_attack", angle_of_attack),
                            ("touchdown_length", touchdown_length), ("liftoff_length", touchdown_length),
                            ("gravity", gravity), ("retraction_speed", 0.0)):
            set_(runner, name, value)
        return runner

    @property
    def nonconservative_reason(self) -> str | None:
        """Why this runner does not conserve its energy from apex to apex, or None if it does.

        Damping in the leg dissipates energy every stance; a lift-off length other
        than the touchdown length adds or removes the elastic energy between them.
        """
        damping = float(self.leg.pack()[DAMPING])
        if damping > 0.0:
            return f"the leg is damped (damping = {damping:.6g} N·s/m)"
        if self.liftoff_length != self.touchdown_length:
            return (f"the lift-off length ({self.liftoff_length:.6g} m) differs from the touchdown "
                    f"length ({self.touchdown_length:.6g} m)")
        return None

    @property
    def conservative(self) -> bool:
        """Whether the runner keeps its energy from apex to apex (see
        :attr:`nonconservative_reason`)."""
        return self.nonconservative_reason is None

    @property
    def touchdown_height(self) -> float:
        """COM height at touchdown, ``L_td sin α0`` (m)."""
        return float(self.touchdown_length * np.sin(self.angle_of_attack))

    def energy(self, apex_height, speed):
        """System energy at apex, ``m v²/2 + m g y`` (J)."""
        return self.mass * (0.5 * np.asarray(speed) ** 2 + self.gravity * np.asarray(apex_height))

    def speed_at(self, apex_height, energy):
        """Apex speed (m/s) for a given apex height (m) and system energy (J); NaN where none."""
        v2 = 2.0 * (np.asarray(energy) / self.mass - self.gravity * np.asarray(apex_height))
        with np.errstate(invalid="ignore"):
            return np.where(v2 > 0, np.sqrt(np.maximum(v2, 0.0)), np.nan)

    # --- the model interface (leglab.Model) ---------------------------------------------
    section = SECTION
    #: the apex state alone decides the next one
    section_is_state = True

    @property
    def parameters(self) -> dict:
        """The runner's parameters and its leg's, by name, with units and ranges
        (:class:`leglab.model.Quantity`); :meth:`replace` takes each."""
        return {name: PARAMETERS[name].quantity for name in valid_names(self)
                if PARAMETERS[name].kind != "start"}

    def section_map(self, states, *, steps: int = 1, rtol: float = SECTION_RTOL,
                    atol: float = SECTION_ATOL) -> SectionMap:
        """The apex states ``steps`` steps on from many apex states at once (rows of
        (apex height, speed); NaN where the runner fell, with the status that ended it
        and the steps it took).  One compiled batch (:func:`leglab.steps_to_fall`'s)."""
        states, steps = check_section_map(self, states, steps)
        rtol, atol = check_tolerances(rtol, atol)
        n = states.shape[0]
        y, v = np.ascontiguousarray(states[:, 0]), np.ascontiguousarray(states[:, 1])
        check_retraction(self, y[np.isfinite(y) & (y >= self.touchdown_height)])
        rows = np.ascontiguousarray(np.repeat(self._engine_row()[None, :], n, axis=0))
        out = np.empty((n, OUT_WIDTH))
        count = np.empty(n, dtype=np.int32)
        status = np.empty(n, dtype=np.int8)
        if n:
            run_batch(rows, self.aux, y, v, int(steps), float(rtol), float(atol), out, count, status,
                      True)
        arrived = count == steps
        nxt = np.where(arrived[:, None], out[:, [OUT_APEX, OUT_SPEED]], np.nan)
        return SectionMap(nxt, status, count.astype(np.int64))

    def value(self, name: str) -> float:
        """The current value of one of :attr:`parameters` (a leg's ``k10`` converted)."""
        if name not in self.parameters:
            raise ValueError(f"{name!r} is not a parameter of this runner; its parameters: "
                             f"{', '.join(self.parameters)}")
        return float(current_value(self, name))

    def replace(self, **changes) -> SpringMass:
        """A copy with some fields, or some of its leg's parameters, changed (validated
        again): ``runner.replace(angle_of_attack=1.2, k10=700.0)``.

        Lengths left at their defaults keep following them: a touchdown length
        equal to the rest length follows a new leg's rest length, and a lift-off
        length equal to the touchdown length follows a new touchdown length.
        """
        leg_changes = {k: changes.pop(k) for k in list(changes)
                       if k in PARAMETERS and PARAMETERS[k].kind == "leg"}
        if leg_changes:
            if "leg" in changes:
                raise ValueError(f"replace takes a new leg or its parameters, not both; got leg= "
                                 f"and {', '.join(leg_changes)}")
            valid = valid_names(self)
            for name in leg_changes:
                if name not in valid:
                    raise ValueError(f"{name!r} does not apply to a {type(self.leg).__name__} leg; "
                                     f"its parameters: {', '.join(n for n in valid if PARAMETERS[n].kind == 'leg')}")
            changes["leg"] = build_leg(self.leg, leg_changes)
        if "touchdown_length" not in changes and self.touchdown_length == self.leg.rest_length:
            changes["touchdown_length"] = None
        if "liftoff_length" not in changes and self.liftoff_length == self.touchdown_length:
            changes["liftoff_length"] = None
        return dataclasses.replace(self, **changes)

    def pack(self) -> np.ndarray:
        """The model as a ``MODEL_WIDTH`` float row for the compiled engine (a read-only
        view, made on first use: a sweep validates many runners it never packs)."""
        view = self._engine_row().view()
        view.flags.writeable = False
        return view

    def _engine_row(self) -> np.ndarray:
        """The packed row itself, for kernels (which never write it).  Writable, like the
        rows of a batch, so that single calls and batches share compiled code: numba
        compiles separately for read-only arrays."""
        row = self.__dict__.get("_row")
        if row is None:
            row = self._pack()
            object.__setattr__(self, "_row", row)
        return row

    def _pack(self) -> np.ndarray:
        row = np.zeros(MODEL_WIDTH)
        row[GRAVITY] = self.gravity
        row[MASS] = self.mass
        row[ANGLE] = self.angle_of_attack
        row[L_TD] = self.touchdown_length
        row[L_LO] = self.liftoff_length
        row[RETRACTION_SPEED] = self.retraction_speed
        row[MIN_LENGTH] = self.leg.min_length
        row[LEG:] = self.leg.pack()
        return row

    @property
    def aux(self) -> np.ndarray:
        """The leg's table for the engine (empty for closed-form legs)."""
        table = self.leg.table()
        return np.zeros(1) if table is None else table


def is_runner(obj) -> bool:
    """Whether ``obj`` is a passive runner (for the runner's own batch functions, which take a
    runner or a sequence of them; an analysis of any model asks the model interface instead)."""
    return isinstance(obj, SpringMass)


def runners_of(model) -> list | None:
    """The runners of ``model`` (one runner, or a sequence of them), or None where it is
    neither."""
    if isinstance(model, SpringMass):
        return [model]
    if isinstance(model, Sequence) and not isinstance(model, str) and len(model) and all(
            isinstance(m, SpringMass) for m in model):
        return list(model)
    return None


def require_conservative(model: SpringMass, what: str) -> None:
    """Raise when ``what`` (an analysis at fixed energy) is asked of a runner that does not
    conserve its energy."""
    reason = model.nonconservative_reason
    if reason is None:
        return
    raise ValueError(
        f"{what} needs an energy-conservative runner (the apex map is taken at fixed energy), "
        f"but {reason}: its energy changes every step, so a fixed point at fixed energy is no "
        "periodic gait. Find its gaits on the full apex state (height and speed) with "
        "leglab.find_gait, or count steps (leglab.steps_to_fall, stability_map with "
        "method='steps_to_fall'); both handle any runner")


def check_retraction(model: SpringMass, apex_heights) -> None:
    """Raise when the retracting leg would pass the vertical before touching down
    from these start apexes (the first step's landing angle must exist)."""
    if model.retraction_speed == 0.0:
        return
    from .engine.step import touchdown_time

    row = model._engine_row()
    worst = float(np.max(apex_heights))  # the longest fall sweeps the leg furthest
    t, _ = touchdown_time(row, worst)
    if t != -2.0:
        return
    # the fastest retraction that still lands from this apex, by bisection
    lo, hi = 0.0, abs(model.retraction_speed)
    probe = row.copy()
    sign = np.sign(model.retraction_speed)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        probe[RETRACTION_SPEED] = sign * mid
        lo, hi = (mid, hi) if touchdown_time(probe, worst)[0] != -2.0 else (lo, mid)
    bound = f"(0, {lo:.4g}]" if sign > 0 else f"[{-lo:.4g}, 0)"
    raise ValueError(
        f"retraction_speed must be in {bound} rad/s for a start apex of {worst:.6g} m: the leg "
        f"sweeps past the {'vertical' if sign > 0 else 'ground'} before touchdown; got "
        f"{model.retraction_speed:.6g} rad/s")


def pack_models(models) -> tuple[np.ndarray, np.ndarray]:
    """Rows and the shared ``aux`` table for several runners (tables concatenated)."""
    from .legs._laws import TAB_AUX_START, TABULATED

    rows = np.stack([m.pack() for m in models])
    parts, size = [], 0
    offsets = {}
    for k, m in enumerate(models):
        table = m.leg.table()
        if table is None:
            continue
        key = id(table)
        if key not in offsets:
            offsets[key] = size
            parts.append(table)
            size += table.size
        if int(rows[k, LEG]) == TABULATED:
            rows[k, LEG + TAB_AUX_START] = offsets[key]
    aux = np.concatenate(parts) if parts else np.zeros(1)
    return rows, aux
