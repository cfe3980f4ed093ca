"""The bounding quadruped as a :class:`leglab.Model`: the body, its two legs, its section
map (compiled, batched on the threads) and its presets."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_angle, check_interval, check_positive, check_tolerances
from ..engine.status import StepStatus
from ..legs import AbstractLeg, Pantograph, Telescopic
from ..legs._laws import DAMPING, LEG_WIDTH, TAB_AUX_START, TABULATED
from ..model import Quantity, SectionMap, check_section_map
from . import _layout as Q

__all__ = ["Quadruped", "cheetah_quadruped", "scout_quadruped"]

#: the section map's default tolerances (as the runner's)
SECTION_RTOL = 1e-12
SECTION_ATOL = 1e-14

_PHASE_NAMES = {Q.FLIGHT: "flight", Q.HIND: "H", Q.FRONT: "F", Q.BOTH: "HF"}

SECTION = (Quantity("apex_height", "m", "COM height at the flight's apex", 0.0, math.inf),
           Quantity("pitch", "rad", "body pitch θ at the apex, nose up", -math.pi / 2, math.pi / 2),
           Quantity("speed", "m/s", "horizontal COM speed at the apex", 0.0, math.inf),
           Quantity("pitch_rate", "rad/s", "pitch rate ω at the apex"))

#: the quadruped's own parameters (its legs' come from the legs, with ``front_`` / ``hind_``)
_OWN = {
    "mass": Quantity("mass", "kg", "body mass m", 0.0, math.inf),
    "pitch_inertia": Quantity("pitch_inertia", "kg·m²", "pitch moment of inertia I about the COM", 0.0, math.inf),
    "front_distance": Quantity("front_distance", "m", "front hip ahead of the COM d_f", 0.0, math.inf),
    "hind_distance": Quantity("hind_distance", "m", "hind hip behind the COM d_h", 0.0, math.inf),
    "front_angle": Quantity("front_angle", "rad", "front leg's touchdown angle α_f", 0.0, math.pi / 2, "high"),
    "hind_angle": Quantity("hind_angle", "rad", "hind leg's touchdown angle α_h", 0.0, math.pi / 2, "high"),
    "front_touchdown_length": Quantity("front_touchdown_length", "m", "front leg length at touchdown", 0.0, math.inf),
    "hind_touchdown_length": Quantity("hind_touchdown_length", "m", "hind leg length at touchdown", 0.0, math.inf),
    "front_liftoff_length": Quantity("front_liftoff_length", "m", "front leg length at lift-off", 0.0, math.inf),
    "hind_liftoff_length": Quantity("hind_liftoff_length", "m", "hind leg length at lift-off", 0.0, math.inf),
    "gravity": Quantity("gravity", "m/s²", "gravitational acceleration", 0.0, math.inf),
    "pitch_limit": Quantity("pitch_limit", "rad", "|θ| beyond which the body has fallen", 0.0, math.pi / 2, "high"),
    "front_retraction_speed": Quantity("front_retraction_speed", "rad/s",
                                       "front leg's swing-leg retraction speed in the air, from the apex",
                                       -1e3, 1e3, "both"),
    "hind_retraction_speed": Quantity("hind_retraction_speed", "rad/s",
                                      "hind leg's swing-leg retraction speed in the air, from the apex",
                                      -1e3, 1e3, "both"),
}


@dataclass(frozen=True)
class Quadruped:
    """A rigid body pitching in the sagittal plane on two massless compliant legs, a front and
    a hind pair (the bound); see docs/model.md §7.

    Parameters
    ----------
    front_leg, hind_leg : AbstractLeg
        Any leglab legs (a leg pair each: twice one leg's force for a pair of equal legs).
    mass : float
        Body mass m (kg).
    pitch_inertia : float
        Pitch moment of inertia about the COM (kg·m²).
    front_distance, hind_distance : float
        The hips' distances from the COM along the body axis (m): p_f = c + d_f (cos θ, sin θ),
        p_h = c - d_h (cos θ, sin θ).
    front_angle, hind_angle : float
        Each leg's touchdown angle (rad, world frame, from the ground, forward and down, as
        :attr:`leglab.SpringMass.angle_of_attack`): in flight the foot is at
        hip + L_td (cos α, -sin α).
    front_touchdown_length, hind_touchdown_length : float, optional
        Leg lengths at touchdown (m; default the rest length; shorter: a pre-compressed
        landing).
    front_liftoff_length, hind_liftoff_length : float, optional
        Leg lengths at lift-off (m; default the touchdown length, which keeps the energy).
    gravity : float
        Gravitational acceleration (m/s²).
    pitch_limit : float
        |θ| at which the body counts as fallen (rad; default 60°).
    front_retraction_speed, hind_retraction_speed : float
        Swing-leg retraction per leg (rad/s, as :attr:`leglab.SpringMass.retraction_speed`):
        in the air a leg's angle is its touchdown angle + ω (t − t_apex), from the last apex
        of the body; a leg that reaches the vertical before it touches down falls
        (``LEG_PAST_VERTICAL``).

    Examples
    --------
    >>> import leglab
    >>> scout = leglab.scout_quadruped()
    >>> gait = leglab.find_gait(scout, apex_height=0.366, speed=1.097, pitch=0.0, pitch_rate=-3.65)
    >>> gait.contact_sequence, round(gait.state["pitch_rate"], 4)
    ('flight, F, HF, H, flight', -3.6488)
    """

    front_leg: AbstractLeg
    hind_leg: AbstractLeg
    mass: float
    pitch_inertia: float
    front_distance: float
    hind_distance: float
    front_angle: float
    hind_angle: float
    front_touchdown_length: float | None = None
    hind_touchdown_length: float | None = None
    front_liftoff_length: float | None = None
    hind_liftoff_length: float | None = None
    gravity: float = 9.81
    pitch_limit: float = math.radians(60.0)
    front_retraction_speed: float = 0.0
    hind_retraction_speed: float = 0.0

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ("front_leg", "hind_leg"):
            if not isinstance(getattr(self, name), AbstractLeg):
                raise ValueError(f"{name} must be a leglab leg model (e.g. leglab.Telescopic); got "
                                 f"{getattr(self, name)!r}")
        set_(self, "mass", check_positive("mass", self.mass, "kg", scalar=True))
        set_(self, "pitch_inertia", check_positive("pitch_inertia", self.pitch_inertia, "kg·m²", scalar=True))
        for name in ("front_distance", "hind_distance"):
            set_(self, name, check_positive(name, getattr(self, name), "m", scalar=True))
        for name in ("front_angle", "hind_angle"):
            set_(self, name, check_angle(name, getattr(self, name), scalar=True))
        set_(self, "gravity", check_positive("gravity", self.gravity, "m/s²", scalar=True))
        set_(self, "pitch_limit", check_interval("pitch_limit", self.pitch_limit, 0.0, math.pi / 2,
                                                 closed="right", unit="rad", scalar=True))
        for name in ("front_retraction_speed", "hind_retraction_speed"):
            set_(self, name, check_interval(name, getattr(self, name), -1e3, 1e3, closed="both",
                                            unit="rad/s", scalar=True))
        for end in ("front", "hind"):
            leg = getattr(self, f"{end}_leg")
            L0 = leg.rest_length
            for kind in ("touchdown", "liftoff"):
                name = f"{end}_{kind}_length"
                value = getattr(self, name)
                default = L0 if kind == "touchdown" else getattr(self, f"{end}_touchdown_length")
                value = default if value is None else check_interval(
                    name, value, leg.min_length, L0, closed="right", unit="m",
                    hint="between the leg's shortest geometric length and its rest length", scalar=True)
                set_(self, name, float(value))

    # --- derived ------------------------------------------------------------------------
    @property
    def dimensionless_inertia(self) -> float:
        """J = I / (m d_f d_h): the pitch inertia that decouples the hips (J = 1; Murphy &
        Raibert 1985, Poulakakis et al. 2006)."""
        return self.pitch_inertia / (self.mass * self.front_distance * self.hind_distance)

    @property
    def nonconservative_reason(self) -> str | None:
        """Why the quadruped does not keep its energy from apex to apex, or None."""
        for end in ("front", "hind"):
            leg = getattr(self, f"{end}_leg")
            if float(leg.pack()[DAMPING]) != 0.0:
                return f"the {end} leg is damped"
            if getattr(self, f"{end}_liftoff_length") != getattr(self, f"{end}_touchdown_length"):
                return f"the {end} leg lifts off at another length than it touches down"
        return None

    @property
    def conservative(self) -> bool:
        return self.nonconservative_reason is None

    def energy(self, apex_height, pitch, speed, pitch_rate):
        """The apex energy m g y + m vx²/2 + I ω²/2 (J): what an elastic quadruped keeps."""
        y, v, w = (np.asarray(a, float) for a in (apex_height, speed, pitch_rate))
        return self.mass * (self.gravity * y + 0.5 * v * v) + 0.5 * self.pitch_inertia * w * w

    # --- the model interface ------------------------------------------------------------
    section = SECTION
    section_is_state = True
    #: what a gait map (:func:`leglab.stability_map`, ``method="gait"``) records of each gait
    GAIT_OBSERVABLES = {
        "pitch_amplitude": {"long_name": "half the pitch's range over the gait's period", "units": "rad"},
        "period_time": {"long_name": "the gait's period, apex to apex", "units": "s"}}

    def gait_observables(self, gait) -> dict:
        """:attr:`GAIT_OBSERVABLES` of a converged gait, from its simulated period."""
        from .trajectory import simulate_quadruped

        x = gait.coordinates
        tr = simulate_quadruped(self, x[0], x[2], gait.period, pitch=x[1], pitch_rate=x[3])
        return {"pitch_amplitude": tr.pitch_amplitude, "period_time": float(tr.time[-1])}

    @property
    def parameters(self) -> dict:
        """The quadruped's parameters (:meth:`replace` takes each) and its legs' with a
        ``front_``/``hind_`` prefix (``front_k10``, ``hind_stiffness``, ...), plus ``k10``
        (both legs), ``angle`` (both angles) and ``dimensionless_inertia`` (J, through I)."""
        out = dict(_OWN)
        out["dimensionless_inertia"] = Quantity("dimensionless_inertia", "1",
                                                "pitch inertia J = I / (m d_f d_h)", 0.0, math.inf)
        out["angle"] = Quantity("angle", "rad", "both legs' touchdown angle", 0.0, math.pi / 2, "high")
        out["retraction_speed"] = Quantity("retraction_speed", "rad/s", "both legs' retraction speed",
                                           -1e3, 1e3, "both")
        from ..parameters import PARAMETERS, _applies

        for end in ("front", "hind"):
            leg = getattr(self, f"{end}_leg")
            for name, p in PARAMETERS.items():
                if p.kind == "leg" and _applies(p, leg):
                    q = p.quantity
                    out[f"{end}_{name}"] = dataclasses.replace(q, name=f"{end}_{name}",
                                                               description=f"{end} leg's {q.description}")
        if "front_k10" in out and "hind_k10" in out:
            out["k10"] = Quantity("k10", "N/m", "both legs' stiffness at 10 % compression k10%", 0.0, math.inf)
        return out

    def value(self, name: str) -> float:
        """The current value of one of :attr:`parameters`."""
        if name == "dimensionless_inertia":
            return self.dimensionless_inertia
        if name == "angle":
            if self.front_angle != self.hind_angle:
                raise ValueError("angle (both legs') has no one value: the legs' angles differ "
                                 f"({self.front_angle:.6g}, {self.hind_angle:.6g} rad)")
            return self.front_angle
        if name == "retraction_speed":
            if self.front_retraction_speed != self.hind_retraction_speed:
                raise ValueError("retraction_speed (both legs') has no one value: the legs' differ "
                                 f"({self.front_retraction_speed:.6g}, {self.hind_retraction_speed:.6g} rad/s)")
            return self.front_retraction_speed
        if name == "k10":
            return self.front_leg.k10
        if name in _OWN:
            return float(getattr(self, name))
        for end in ("front", "hind"):
            if name.startswith(end + "_"):
                from ..parameters import current_value

                return float(current_value(_LegHolder(getattr(self, f"{end}_leg")), name[len(end) + 1:]))
        raise ValueError(f"{name!r} is not a parameter of this quadruped; its parameters: "
                         f"{', '.join(self.parameters)}")

    def replace(self, **changes) -> Quadruped:
        """A copy with some parameters changed (validated again): the quadruped's own, its legs'
        by ``front_``/``hind_`` names, ``k10`` and ``angle`` for both legs, and
        ``dimensionless_inertia`` (J, through the pitch inertia)."""
        from ..parameters import build_leg

        changes = dict(changes)
        if "dimensionless_inertia" in changes:
            if "pitch_inertia" in changes:
                raise ValueError("give pitch_inertia or dimensionless_inertia, not both")
            J = check_positive("dimensionless_inertia", changes.pop("dimensionless_inertia"), scalar=True)
            mass = changes.get("mass", self.mass)
            d_f = changes.get("front_distance", self.front_distance)
            d_h = changes.get("hind_distance", self.hind_distance)
            changes["pitch_inertia"] = float(J) * mass * d_f * d_h
        for both in ("angle", "retraction_speed"):  # (one value for both legs)
            if both in changes:
                value = changes.pop(both)
                for name in (f"front_{both}", f"hind_{both}"):
                    if name in changes:
                        raise ValueError(f"give {both} (both legs) or {name}, not both")
                    changes[name] = value
        if "k10" in changes:
            k10 = changes.pop("k10")
            changes["front_k10"] = changes["hind_k10"] = k10
        for end in ("front", "hind"):
            leg_changes = {k[len(end) + 1:]: changes.pop(k) for k in list(changes)
                           if k.startswith(end + "_") and k not in _OWN and k != f"{end}_leg"}
            if leg_changes:
                valid = self.parameters
                for name in leg_changes:
                    if f"{end}_{name}" not in valid:
                        raise ValueError(f"{end}_{name!r} is not a parameter of this quadruped; its "
                                         f"parameters: {', '.join(valid)}")
                changes[f"{end}_leg"] = build_leg(getattr(self, f"{end}_leg"), leg_changes)
            # lengths left at their defaults keep following them
            td, lo = f"{end}_touchdown_length", f"{end}_liftoff_length"
            if td not in changes and getattr(self, td) == getattr(self, f"{end}_leg").rest_length:
                changes[td] = None
            if lo not in changes and getattr(self, lo) == getattr(self, td):
                changes[lo] = None
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ValueError(f"{unknown[0]!r} is not a parameter of this quadruped; its parameters: "
                             f"{', '.join(self.parameters)}")
        return dataclasses.replace(self, **changes)

    def _row(self) -> np.ndarray:
        row = self.__dict__.get("_packed")
        if row is None:
            row = np.zeros(Q.WIDTH)
            row[Q.G], row[Q.MASS], row[Q.INERTIA] = self.gravity, self.mass, self.pitch_inertia
            row[Q.D_F], row[Q.D_H] = self.front_distance, self.hind_distance
            row[Q.ALPHA_F], row[Q.ALPHA_H] = self.front_angle, self.hind_angle
            row[Q.LTD_F], row[Q.LTD_H] = self.front_touchdown_length, self.hind_touchdown_length
            row[Q.LLO_F], row[Q.LLO_H] = self.front_liftoff_length, self.hind_liftoff_length
            row[Q.MIN_F], row[Q.MIN_H] = self.front_leg.min_length, self.hind_leg.min_length
            row[Q.PITCH_LIMIT] = self.pitch_limit
            row[Q.OMEGA_F], row[Q.OMEGA_H] = self.front_retraction_speed, self.hind_retraction_speed
            row[Q.LEG_F:Q.LEG_F + LEG_WIDTH] = self.front_leg.pack()
            row[Q.LEG_H:Q.LEG_H + LEG_WIDTH] = self.hind_leg.pack()
            parts, size = [], 0
            for slot, leg in ((Q.LEG_F, self.front_leg), (Q.LEG_H, self.hind_leg)):
                table = leg.table()
                if table is not None:
                    if int(row[slot]) == TABULATED:
                        row[slot + TAB_AUX_START] = size
                    parts.append(table)
                    size += table.size
            aux = np.concatenate(parts) if parts else np.zeros(1)
            object.__setattr__(self, "_packed", row)
            object.__setattr__(self, "_aux", aux)
        return row

    def section_map(self, states, *, steps: int = 1, rtol: float = SECTION_RTOL,
                    atol: float = SECTION_ATOL) -> SectionMap:
        """The apex states ``steps`` flight apexes on from many apex states at once (rows of
        (apex height, pitch, speed, pitch rate)); NaN where it fell, with the status that ended
        it and the apexes reached.  One compiled batch on the threads."""
        return _run(self, states, steps, rtol, atol)[0]

    @staticmethod
    def section_maps(models, states, *, steps: int = 1, rtol: float = SECTION_RTOL,
                     atol: float = SECTION_ATOL) -> SectionMap:
        """:meth:`section_map` of many quadrupeds, one state each (``models[i]`` from
        ``states[i]``), in one compiled batch on the threads (a map whose every point is
        another quadruped).  Quadrupeds with tabulated legs run one batch each."""
        models = list(models)
        states = np.atleast_2d(np.asarray(states, float))
        if len(models) != states.shape[0]:
            raise ValueError(f"section_maps takes one state per model; got {len(models)} models and "
                             f"{states.shape[0]} states")
        if not models:
            return SectionMap(np.empty((0, Q.SECTION_SIZE)), np.empty(0, np.int8), np.empty(0, np.int64))
        rows = np.stack([m._row() for m in models])
        if any(m._aux.size > 1 for m in models):  # (tables: each model's own aux)
            out = [m.section_map(x[None, :], steps=steps, rtol=rtol, atol=atol) for m, x in zip(models, states)]
            return SectionMap(np.vstack([o.states for o in out]), np.concatenate([o.status for o in out]),
                              np.concatenate([o.steps for o in out]))
        return _run(models[0], states, steps, rtol, atol, rows=rows)[0]

    def contact_sequence(self, state, steps: int = 1) -> str:
        """The phases from the apex ``state`` over ``steps`` sections, as footfalls: "H" (hind
        stance), "F" (front), "HF" (both), "flight", joined by commas (a flight an apex
        divides named once: "flight, H, flight, F, flight" for a two-flight bound)."""
        names = []
        state = np.atleast_2d(np.asarray(state, float))
        for _ in range(steps):
            result, phases, n = _run(self, state, 1, SECTION_RTOL, SECTION_ATOL, record=True)
            for c in phases[0][:n[0]]:
                name = _PHASE_NAMES[int(c)]
                if not (names and name == names[-1] == "flight"):
                    names.append(name)
            if result.steps[0] < 1:
                break
            state = result.states
        return ", ".join(names)

    def __repr__(self):
        deg = math.degrees
        return (f"Quadruped(m={self.mass:g} kg, I={self.pitch_inertia:g} kg·m² (J={self.dimensionless_inertia:.3g}), "
                f"d_f={self.front_distance:g} m, d_h={self.hind_distance:g} m, "
                f"α_f={deg(self.front_angle):.4g}°, α_h={deg(self.hind_angle):.4g}°, "
                + (f"retraction {deg(self.front_retraction_speed):.4g}°/s, {deg(self.hind_retraction_speed):.4g}°/s, "
                   if self.front_retraction_speed or self.hind_retraction_speed else "")
                + f"front={self.front_leg!r}, hind={self.hind_leg!r})")


class _LegHolder:
    """A leg seen as a runner's (for :func:`leglab.parameters.current_value`)."""

    def __init__(self, leg):
        self.leg = leg


def _run(model, states, steps, rtol, atol, record=False, rows=None):
    """The compiled section map of ``model`` from many states: (SectionMap, phases, counts);
    ``rows``: each state's own packed quadruped instead (models without tables)."""
    from ._kernels import section_batch

    states, steps = check_section_map(model, states, steps)
    rtol, atol = check_tolerances(rtol, atol)
    n = states.shape[0]
    if rows is None:
        rows = np.repeat(model._row()[None, :], n, axis=0)
    rows = np.ascontiguousarray(rows)
    out = np.full((n, Q.SECTION_SIZE), np.nan)
    count = np.zeros(n, np.int64)
    status = np.full(n, int(StepStatus.NOT_RUN), np.int8)
    phases = np.zeros((n, Q.MAX_PHASES), np.int8)
    n_phases = np.zeros(n, np.int64)
    ok = np.all(np.isfinite(states), axis=1) & (states[:, 2] > 0)
    if n:
        section_batch(n, rows, model._aux, np.ascontiguousarray(states), int(steps), float(rtol),
                      float(atol), out, count, status, phases, n_phases)
    status = np.where(ok, status, int(StepStatus.APEX_BELOW_TOUCHDOWN)).astype(np.int8)
    arrived = ok & (count == steps)
    result = SectionMap(np.where(arrived[:, None], out, np.nan), status, np.where(ok, count, 0))
    return result, phases, n_phases


# --- presets -------------------------------------------------------------------------------

def scout_quadruped(**changes) -> Quadruped:
    """Scout II as Poulakakis, Papadopoulos & Buehler (2006) model it: m 20.865 kg,
    I 1.3 kg·m², hips 0.276 m from the COM, legs of 0.323 m and 3,520 N/m per pair (the
    values as we read them from the paper's Table 1; docs/quadruped.md), touchdown angles 17°
    from the vertical (73° from the ground)."""
    leg = Telescopic(0.323, 3520.0)
    base = Quadruped(leg, leg, 20.865, 1.3, 0.276, 0.276, math.radians(73.0), math.radians(73.0))
    return base.replace(**changes) if changes else base


def cheetah_quadruped(leg: AbstractLeg | None = None, **changes) -> Quadruped:
    """The Cheetah-scale bound of the seed's robot: total mass 1 kg (the seed's runner carries
    0.5 kg, half of it, on one leg), hips 0.1 m from the COM, pitch inertia J = 1
    (m d_f d_h = 0.01 kg·m²), touchdown angles 65° (the seed's Fig. 2.14), and the seed's
    pantograph leg (k10% 500 N/m, ν2 0.5, d14 0.1) for each leg pair, so that the pronk is the
    seed's runner.  The hip distances and the inertia are estimates for a robot of the
    Cheetah's size (Rutishauser et al. 2008 give its leg length, 0.16 m, and a mass of about
    1 kg, but no pitch inertia): docs/quadruped.md."""
    if leg is None:
        leg = Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    base = Quadruped(leg, leg, 1.0, 0.01, 0.1, 0.1, math.radians(65.0), math.radians(65.0))
    return base.replace(**changes) if changes else base
