"""The controlled hopper of the seed's chapter 3: hip motor in series with a torsional
spring and damper, a leg with mass, a planned swing, energy control and terrain."""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .._jit import compile_notice
from .._validate import check_angle, check_finite, check_interval, check_positive
from ..engine.status import StepStatus
from ..legs import AbstractLeg
from ..legs._laws import LEG_WIDTH, TAB_AUX_START, axial_force
from ..model import Quantity, SectionMap, check_section_map, register
from ..runner import SpringMass
from ..stepping import step as passive_step
from ..engine._layout import OUT_WIDTH
from ..engine.driver import Samples
from ..engine.stance import Runner, workspace
from . import _dynamics as D
from . import _kernels as k
from . import _layout as H
from . import _loop
from .controllers import PID, FixedLiftoff
from .terrain import Terrain

__all__ = ["ControlledHopper", "HopperRun", "HopperState", "run", "run_batch", "DAMPERS", "STANCE_MOTORS"]

PREDICTORS = ("last", "model")
DAMPERS = ("relative", "leg")
STANCE_MOTORS = ("replay", "sweep", "model", "off")
_MOTOR_CODE = {"replay": H.REPLAY, "model": H.REPLAY, "sweep": H.SWEEP, "off": H.MOTOR_OFF}
#: the stance motor's table (replayed trajectories) is sampled at least this finely (× sqrt(L0/g))
REPLAY_DT = 1.0 / 400


@dataclass(frozen=True)
class ControlledHopper:
    """A hopper whose hip motor drives the leg through a torsional spring and damper.

    Parameters
    ----------
    leg : AbstractLeg
        The leg (the Cheetah pantograph in the seed).
    angle_of_attack : float
        Desired (virtual-leg) angle of attack α0 (rad).
    mass : float
        Total mass m (kg); the COM moves as a point mass.
    leg_mass : float
        Leg mass (kg); its inertia about the hip is ``m_leg L² / 3``.
    rotational_stiffness, rotational_damping : float
        k_rot (N·m/rad) and d_rot (N·m·s/rad) between motor and leg:
        ``M = k_rot (θ_motor - θ_leg) - d_rot dθ_leg/dt``.
    touchdown_length : float, optional
        Leg length at touchdown (m), default 0.96 L0 (seed Table 3.3).
    retraction : float, optional
        Largest leg shortening during the swing, L_ret (m), default 0.2 L0.
    swing_fraction : float
        Swing time as a fraction of the predicted flight time, in (0, 1].
    predictor : {"last", "model"}
        Phase durations of the next step: those measured in the last step (the
        seed's choice), or those of the passive spring-mass runner from the
        current apex ("model", our stand-in for the seed's model-based predictor).
    damper : {"relative", "leg"}
        Where the damper acts: on the rate between motor and leg (``"relative"``, the
        default: in series with the motor as in seed Fig. 3.1), ``M = k_rot (θ_m - θ) +
        d_rot (dθ_m/dt - dθ/dt)``; or on the leg's own rate (``"leg"``, seed eq. 3.1.8 as
        printed), ``M = k_rot (θ_m - θ) - d_rot dθ/dt``.
    stance_motor : {"replay", "sweep", "model", "off"}
        What the motor does in stance: replay the leg angle measured in the previous
        stance (``"replay"``, the default: the seed's "follow the passive trajectory" with
        its last-step prediction; the first stance replays the passive runner's), sweep
        linearly from the touchdown angle θ_td to π - θ_td over the predicted stance time
        (``"sweep"``), follow the passive runner's stance predicted from each apex
        (``"model"``), or nothing (``"off"``: no hip torque in stance).
    min_length : float, optional
        Leg-compression limit (m), default 0.3 L0: a stance that compresses the leg below
        it is a fall (``StepStatus.OVERCOMPRESSED``).
    ideal_swing : bool
        Leg angle follows the motor command exactly in flight (no leg dynamics).
    controller : object, optional
        Energy controller (:class:`PID`, the default, or any object with the same
        two methods); ``None`` lifts off at the touchdown length.
    terrain : Terrain
        Ground profile, default flat at height 0.
    """

    leg: AbstractLeg
    angle_of_attack: float
    mass: float = 0.5
    leg_mass: float = 0.02
    rotational_stiffness: float = 1.0
    rotational_damping: float = 0.01
    touchdown_length: float | None = None
    retraction: float | None = None
    swing_fraction: float = 0.8
    predictor: str = "last"
    damper: str = "relative"
    stance_motor: str = "replay"
    min_length: float | None = None
    ideal_swing: bool = False
    controller: object = field(default_factory=PID)
    terrain: Terrain = field(default_factory=Terrain.flat)
    gravity: float = 9.81

    def __post_init__(self):
        set_ = object.__setattr__
        if not isinstance(self.leg, AbstractLeg):
            raise ValueError(f"leg must be a leglab leg model; got {self.leg!r}")
        L0 = self.leg.rest_length
        set_(self, "angle_of_attack", check_angle("angle_of_attack", self.angle_of_attack, scalar=True))
        set_(self, "mass", check_positive("mass", self.mass, "kg", scalar=True))
        set_(self, "leg_mass", check_positive("leg_mass", self.leg_mass, "kg", scalar=True))
        set_(self, "rotational_stiffness", check_interval("rotational_stiffness", self.rotational_stiffness,
                                                          0.0, math.inf, closed="left", unit="N·m/rad", scalar=True))
        set_(self, "rotational_damping", check_interval("rotational_damping", self.rotational_damping,
                                                        0.0, math.inf, closed="left", unit="N·m·s/rad", scalar=True))
        td = 0.96 * L0 if self.touchdown_length is None else self.touchdown_length
        set_(self, "touchdown_length", check_interval("touchdown_length", td, self.leg.min_length, L0,
                                                      closed="right", unit="m", scalar=True))
        ret = 0.2 * L0 if self.retraction is None else self.retraction
        set_(self, "retraction", check_interval("retraction", ret, 0.0, self.touchdown_length - self.leg.min_length,
                                                closed="left", unit="m",
                                                hint="the retracted leg must stay longer than its shortest length", scalar=True))
        set_(self, "swing_fraction", check_interval("swing_fraction", self.swing_fraction, 0.0, 1.0,
                                                    closed="right", hint="the swing must end before touchdown", scalar=True))
        for name, options in (("predictor", PREDICTORS), ("damper", DAMPERS),
                              ("stance_motor", STANCE_MOTORS)):
            if getattr(self, name) not in options:
                raise ValueError(f"{name} must be one of {', '.join(map(repr, options))}; "
                                 f"got {getattr(self, name)!r}")
        limit = 0.3 * L0 if self.min_length is None else self.min_length
        set_(self, "min_length", check_interval(
            "min_length", limit, self.leg.min_length, self.touchdown_length, closed="left", unit="m",
            hint="the compression limit lies between the leg's shortest length and its touchdown length", scalar=True))
        if self.controller is None:
            set_(self, "controller", FixedLiftoff())
        for method in ("reset", "liftoff_length"):
            if not callable(getattr(self.controller, method, None)):
                raise ValueError(f"controller must have reset() and liftoff_length() methods; got {self.controller!r}")
        if not isinstance(self.terrain, Terrain):
            raise ValueError(f"terrain must be a leglab.Terrain; got {self.terrain!r}")
        if self.terrain.largest_rise >= self.touchdown_length:
            raise ValueError(f"terrain steps must be lower than the leg: largest rise "
                             f"{self.terrain.largest_rise:g} m >= touchdown length {self.touchdown_length:g} m")
        set_(self, "gravity", check_positive("gravity", self.gravity, "m/s²", scalar=True))

    def replace(self, **changes) -> ControlledHopper:
        """A copy with some fields, or some of its PID's (``kp``, ``ki``, ``kd``,
        ``setpoint``), changed (validated again)."""
        pid = {k: changes.pop(k) for k in list(changes) if k in PID_FIELDS}
        if pid:
            controller = changes.get("controller", self.controller)
            if not isinstance(controller, PID):
                raise ValueError(f"{', '.join(pid)} belong to the PID controller; this hopper's is "
                                 f"{controller!r}")
            changes["controller"] = dataclasses.replace(controller, **pid)
        return dataclasses.replace(self, **changes)

    # --- the model interface (leglab.Model) ---------------------------------------------
    #: the section: the apex of the flight (the closed loop's memory, its PID and the replayed
    #: stance, is not part of it: see section_is_state)
    section = (Quantity("apex_height", "m", "COM height at the apex, from the level 0", 0.0, math.inf),
               Quantity("speed", "m/s", "horizontal COM speed at the apex", 0.0, math.inf))
    #: the next apex depends on the controller's memory and the last stance too:
    #: section_map(s, steps=k) runs k steps on from s with them started anew (as run() does),
    #: and the closed loop's gaits come from its whole state (control.gait)
    section_is_state = False
    #: the hip motor drives the hopper and its dampers dissipate: no energy is kept
    conservative = False

    @property
    def parameters(self) -> dict:
        """The parameters :meth:`replace` takes (the hopper's and its PID's), by name, with units
        and ranges (:class:`leglab.model.Quantity`)."""
        names = HOPPER_QUANTITIES if isinstance(self.controller, PID) else HOPPER_QUANTITIES[:-len(PID_FIELDS)]
        return {q.name: q for q in names}

    def value(self, name: str) -> float:
        """The current value of one of :attr:`parameters` (a PID gain from the controller)."""
        if name not in self.parameters:
            raise ValueError(f"{name!r} is not a parameter of this hopper; its parameters: "
                             f"{', '.join(self.parameters)}")
        return float(value_of(self, name))

    def section_map(self, states, *, steps: int = 1, rtol: float = 1e-10,
                    atol: float = 1e-12) -> SectionMap:
        """The apexes ``steps`` steps on from many start apexes at once (rows of (apex height,
        speed)), each a run of :func:`run_batch` (the controller started anew at each start);
        NaN where the hopper fell, with the status that ended its run and the steps taken."""
        states, steps = check_section_map(self, states, steps)
        if states.shape[0] == 0:
            return SectionMap(np.empty((0, 2)), np.empty(0, np.int8), np.empty(0, np.int64))
        ds = run_batch(self, states[:, 0], states[:, 1], steps=int(steps) + 1, rtol=rtol, atol=atol)
        done = np.maximum(ds["steps"].values.astype(np.int64) - 1, 0)  # (its first record: the start)
        arrived = done == steps
        last = np.stack([ds["apex_height"].values[:, -1], ds["speed"].values[:, -1]], axis=1)
        return SectionMap(np.where(arrived[:, None], last, np.nan), ds["final_status"].values, done)

    def simulate(self, state, *, steps: int = 1, **options) -> HopperRun:
        """The run from the apex ``state`` = (apex height, speed) over ``steps`` steps
        (:func:`run`)."""
        y, v = (float(x) for x in state)
        return run(self, y, v, steps=steps, **options)

    def energy(self, apex_height, speed):
        """Apex energy ``m vx²/2 + m g y`` (J)."""
        return self.mass * (0.5 * np.asarray(speed) ** 2 + self.gravity * np.asarray(apex_height))

    def passive(self):
        """The passive spring-mass runner with the same leg, mass and landing (made once: the
        hopper is immutable, and so is the runner)."""
        runner = self.__dict__.get("_passive")
        if runner is None:
            runner = SpringMass._validated(self.leg, self.mass, self.angle_of_attack, self.touchdown_length,
                                           self.gravity)
            object.__setattr__(self, "_passive", runner)
        return runner

    def _row(self):
        p = np.zeros(H.WIDTH)
        p[H.LEG:H.LEG + LEG_WIDTH] = self.leg.pack()
        p[H.G] = self.gravity
        p[H.MASS] = self.mass
        p[H.LEG_MASS] = self.leg_mass
        p[H.K_ROT] = self.rotational_stiffness
        p[H.D_ROT] = self.rotational_damping
        p[H.ALPHA] = self.angle_of_attack
        p[H.L_TD] = self.touchdown_length
        p[H.L_RET] = self.retraction
        p[H.STANCE_MOTOR] = _MOTOR_CODE[self.stance_motor]
        p[H.DAMPER] = H.DAMPER_RELATIVE if self.damper == "relative" else H.DAMPER_LEG
        p[H.IDEAL_SWING] = float(self.ideal_swing)
        p[H.MIN_LENGTH] = self.min_length
        return p


#: the PID's fields that studies, gaits and maps vary like the hopper's own
PID_FIELDS = ("kp", "ki", "kd", "setpoint")

#: the hopper's parameters as a model (leglab.Model.parameters), its PID's last
HOPPER_QUANTITIES = (
    Quantity("angle_of_attack", "rad", "angle of attack α0", 0.0, math.pi / 2),
    Quantity("mass", "kg", "body mass", 0.0, math.inf),
    Quantity("leg_mass", "kg", "leg mass", 0.0, math.inf, "low"),
    Quantity("rotational_stiffness", "N·m/rad", "series spring between motor and leg k_rot", 0.0, math.inf, "low"),
    Quantity("rotational_damping", "N·m·s/rad", "damper between motor and leg d_rot", 0.0, math.inf, "low"),
    Quantity("touchdown_length", "m", "leg length at touchdown", 0.0, math.inf),
    Quantity("retraction", "m", "largest leg shortening in the swing L_ret", 0.0, math.inf, "low"),
    Quantity("swing_fraction", "1", "share of the flight the swing takes", 0.0, 1.0, "high"),
    Quantity("gravity", "m/s²", "gravitational acceleration", 0.0, math.inf),
    Quantity("kp", "m/J", "PID proportional gain", 0.0, math.inf, "low"),
    Quantity("ki", "m/J", "PID integral gain", 0.0, math.inf, "low"),
    Quantity("kd", "m/J", "PID derivative gain", 0.0, math.inf, "low"),
    Quantity("setpoint", "J", "PID set point (apex energy)", 0.0, math.inf),
)


def with_values(hopper, values: dict):
    """The hopper with some of its fields, and of its PID's (:data:`PID_FIELDS`), replaced
    (validated); ``apex_height`` and ``speed`` (a start, not the hopper's) are skipped."""
    pid = {k: v for k, v in values.items() if k in PID_FIELDS}
    own = {k: v for k, v in values.items() if k not in PID_FIELDS and k not in ("apex_height", "speed")}
    if pid:
        if not isinstance(hopper.controller, PID):
            raise ValueError(f"sweeping {', '.join(pid)} needs the PID controller; this hopper's is "
                             f"{hopper.controller!r}")
        own["controller"] = dataclasses.replace(hopper.controller, **pid)
    return hopper.replace(**own) if own else hopper


def value_of(hopper, name):
    """The hopper's value of one of its fields or of its PID's (:data:`PID_FIELDS`)."""
    return getattr(hopper.controller if name in PID_FIELDS else hopper, name, None)


def replay_table(p, aux):
    """The stance motor's table in ``aux`` (times, angles, rates), copied."""
    n, o = int(p[H.REPLAY_N]), int(p[H.REPLAY_AT])
    return aux[o:o + n].copy(), aux[o + n:o + 2 * n].copy(), aux[o + 2 * n:o + 3 * n].copy()


def write_replay_table(p, aux, times, angles, rates):
    """Put a stance motor's table (times, angles, rates: samples every ``times[1]`` s, the last
    at the stance's end) into ``aux`` and ``p``, as ``_loop.set_replay`` does from a stance (each
    sample's COM as the unit leg of its angle: the stance takes its leg angle near it)."""
    n, o = times.size, int(p[H.REPLAY_AT])
    aux[o:o + n], aux[o + n:o + 2 * n], aux[o + 2 * n:o + 3 * n] = times, angles, rates
    aux[o + 3 * n:o + 4 * n], aux[o + 4 * n:o + 5 * n] = -np.cos(angles), np.sin(angles)
    p[H.REPLAY_N] = n
    p[H.REPLAY_DT] = times[1] - times[0] if n > 2 else times[-1] - times[0]


@dataclass
class HopperRun:
    """A run of the controlled hopper: the per-step table and the sampled trajectory."""

    steps: object  # xarray.Dataset, dim "step"
    trajectory: object  # xarray.Dataset, dim "time"
    status: StepStatus
    hopper: object = None  # the ControlledHopper that ran (its leg and terrain)

    @property
    def survived(self) -> bool:
        return self.status is StepStatus.OK

    def _animation_runner(self):
        """The hopper drawn (:func:`leglab.animate`): its leg, its mass, its terrain."""
        return self.hopper

    def _animation_samples(self) -> dict:
        """Per-sample body, leg angle and length, ground force, step and phase for
        :func:`leglab.animate`."""
        tr = self.trajectory
        angle = tr["leg_angle"].values
        force = tr["leg_force"].values
        return dict(t=tr["time"].values, x=tr["x"].values, y=tr["y"].values,
                    length=tr["leg_length"].values, angle=angle,
                    fx=-force * np.cos(angle), fy=force * np.sin(angle), step=tr["step"].values,
                    phase=tr["phase"].values)

    def __repr__(self):
        from .. import _repr as R

        s = self.steps
        lines = [f"{name:<11} {R.values(s[name].values, unit)}" for name, unit in
                 (("apex_height", "m"), ("speed", "m/s"), ("energy", "J")) if name in s]
        lines.append(f"trajectory  {self.trajectory.sizes.get('time', 0) if self.trajectory is not None else 0} samples"
                     " (.steps, .trajectory: xarray.Datasets)")
        return R.block(f"HopperRun: {s.sizes.get('step', 0)} steps, {self.status.name}", lines)

    def animate(self, path, **kwargs):
        """Write an animation (GIF or MP4, by suffix) of the run: :func:`leglab.animate`."""
        from ..animation import animate

        return animate(self, path, **kwargs)


@dataclass(frozen=True)
class HopperState:
    """What the closed loop's next step depends on, at a lift-off (the start of a flight).

    A step of the controlled hopper starts from more than its COM: the leg swings from its
    lift-off angle and rate, the swing is timed by the durations predicted from the last step,
    the PID remembers its sum and last error, and the replaying stance motor plays back the
    last stance.  :func:`leglab.find_gait` returns a gait's state; :func:`run` starts from
    one with ``start=``.

    Parameters
    ----------
    x, z, vx, vz : float
        The COM at lift-off (m, m/s); ``z`` is measured from the level 0.
    leg_angle, leg_rate : float
        The leg's angle (rad, from the ground as in the hopper's equations) and its rate (rad/s).
    stance_time, flight_time : float
        The phase durations predicted for the coming step (s).
    integral, previous : float
        The PID's sum of errors and its last error (J); ``previous=None`` before the first apex.
    replay : (times, angles, rates), optional
        The stance motor's table (s, rad, rad/s): the samples of the last stance, the first at
        touchdown, then every ``times[1]`` s, the last at the lift-off; ``None`` unless the
        stance motor replays.
    """

    x: float
    z: float
    vx: float
    vz: float
    leg_angle: float
    leg_rate: float
    stance_time: float
    flight_time: float
    integral: float = 0.0
    previous: float | None = None
    replay: tuple | None = None

    def apex(self, gravity=9.81):
        """The coming flight's apex ``(x, height, speed)`` (closed form)."""
        t = max(self.vz, 0.0) / gravity
        return self.x + self.vx * t, self.z + self.vz * t - 0.5 * gravity * t * t, self.vx


def run(hopper: ControlledHopper, apex_height: float | None = None, speed: float | None = None, *,
        steps: int = 20, until_x: float | None = None, x0: float = 0.0, dt: float | None = None,
        sensing_error: float = 0.0, seed: int = 0, energy_kick: tuple[int, float] | None = None,
        rtol: float = 1e-10, atol: float = 1e-12, trajectory: bool = True,
        start: HopperState | None = None) -> HopperRun:
    """Run the hopper from an apex for ``steps`` steps (or until the COM passes ``until_x``).

    Each step is an apex (the controller sets the lift-off length), a flight and a
    stance; the phases are integrated by the compiled engine, the step loop here.

    Parameters
    ----------
    apex_height, speed : float
        Start apex: COM height above the ground level 0 (m) and horizontal speed (m/s).
    sensing_error : float
        Relative error of the apex speed the controller sees, drawn uniformly in
        ±sensing_error each step (seed §3.4.2).
    energy_kick : (int, float), optional
        ``(step, ΔE)``: change the horizontal kinetic energy by ΔE (J) at that apex.
    dt : float, optional
        Trajectory sampling interval (s); default sqrt(L0/g)/200, at least sqrt(L0/g)/1e5.  It
        changes the record only: the stance motor's table keeps its own spacing, sqrt(L0/g)/400.
    trajectory : bool
        Record the sampled trajectory.  Without it, a hopper with a built-in controller
        (:class:`PID`, :class:`FixedLiftoff`) runs its whole closed loop compiled
        (``leglab.control._loop``), with the same numbers; a controller written in Python
        always takes the Python step loop.
    start : HopperState, optional
        Start from this lift-off (a gait's :attr:`~leglab.HopperGait.state`, say) instead of
        an apex: give either ``start`` or ``apex_height`` and ``speed``.  A PID's memory is
        set from it, so this takes the built-in controllers only.

    Returns
    -------
    HopperRun
    """
    if start is not None:
        if apex_height is not None or speed is not None:
            raise ValueError("give either start or apex_height and speed, not both")
        if not isinstance(start, HopperState):
            raise ValueError(f"start must be a leglab.control.HopperState; got {start!r}")
        if not _compiled_controller(hopper.controller):
            raise ValueError(f"start= needs a built-in controller (PID, FixedLiftoff); got {hopper.controller!r}")
        x0, apex_height, speed = start.apex(hopper.gravity)
    elif apex_height is None or speed is None:
        raise ValueError("run needs the start apex: apex_height and speed (or start=)")
    energy_kick = _checked_kick(energy_kick, steps)
    sim = _Simulation(hopper, apex_height, speed, steps, x0, dt, sensing_error, rtol, atol)
    seen = sim.seen_factors(steps, seed)
    if start is not None:
        sim.start_from(start)
    if not trajectory and _compiled_controller(hopper.controller):
        return sim.compiled(steps, until_x, energy_kick, seen)
    state = _FlightStart(x0, apex_height, speed, 0.0, hopper.angle_of_attack, 0.0, from_apex=True) \
        if start is None else _FlightStart(start.x, start.z, start.vx, start.vz, start.leg_angle,
                                           start.leg_rate)
    for index in range(steps):
        if until_x is not None and state.x >= until_x:
            break
        if state.vz < 0:
            sim.status = StepStatus.LIFTOFF_DOWNWARD
            break
        if energy_kick is not None and energy_kick[0] == index:
            state = state.kicked(energy_kick[1], hopper.mass, index)
        apex = sim.apex(index, state, seen[index])
        touchdown = sim.flight(index, state, apex)
        if touchdown is None:
            break
        state = sim.stance(index, apex, touchdown)
        if state is None:
            break
    return sim.result()


def run_batch(hoppers, apex_height, speed, *, steps: int = 20, until_x: float | None = None,
              sensing_error: float = 0.0, seed: int = 0, rtol: float = 1e-10,
              atol: float = 1e-12):
    """Many runs of the compiled closed loop at once, on the threads (like the passive maps).

    Parameters
    ----------
    hoppers : ControlledHopper or sequence of them
        One hopper, or one per run (different parameters or terrains); each with a built-in
        controller (:class:`PID` or :class:`FixedLiftoff`).
    apex_height, speed : float or array
        Start apexes, broadcast against the hoppers.
    steps, until_x, sensing_error, seed, rtol, atol
        As :func:`run` (run ``i`` draws its sensing errors from ``seed + i``).

    Returns
    -------
    xarray.Dataset
        Per run and step (dims ``run``, ``step``): ``apex_x``, ``apex_height``, ``speed``,
        ``energy``, ``liftoff_length``, ``stance_time``, ``flight_time``, ``hip_work`` and
        ``status`` (NaN and ``NOT_RUN`` after a run's end); per run ``steps`` (successful
        steps) and ``final_status``.  Each run equals :func:`run` of its hopper and start.
    """
    import xarray as xr

    single = isinstance(hoppers, ControlledHopper)
    hoppers = [hoppers] if single else list(hoppers)
    if not hoppers or not all(isinstance(h, ControlledHopper) for h in hoppers):
        raise ValueError(f"hoppers must be a ControlledHopper or a sequence of them; got {hoppers!r}")
    for h in hoppers:
        if not _compiled_controller(h.controller):
            raise ValueError(f"run_batch runs the built-in controllers (PID, FixedLiftoff) only; got "
                             f"{h.controller!r} (use run() for a controller written in Python)")
    index = np.arange(len(hoppers))
    try:
        index, y, v = np.broadcast_arrays(index if not single else 0, np.asarray(apex_height, float),
                                          np.asarray(speed, float))
    except ValueError:
        raise ValueError(f"hoppers ({len(hoppers)}), apex_height {np.shape(apex_height)} and speed "
                         f"{np.shape(speed)} do not broadcast together") from None
    index, y, v = index.ravel(), y.ravel(), v.ravel()
    sims = [_Simulation(hoppers[i], float(yy), float(vv), steps, 0.0, None, sensing_error, rtol, atol,
                        batch=True) for i, yy, vv in zip(index, y, v)]
    n = len(sims)
    for s in sims:  # the fallbacks; the kernel predicts the first steps from the passive runner
        s.predict(math.nan, math.nan)
    settings = np.stack([s.settings(until_x, None) for s in sims])
    settings[:, _loop.C_FIRST_REPLAY] = [float(s.hopper.stance_motor == "replay") for s in sims]
    settings[:, _loop.C_PREDICT_FIRST] = 1.0
    seen = np.stack([s.seen_factors(steps, seed + i) for i, s in enumerate(sims)])

    def stacked(arrays):
        width = max(a.size for a in arrays)
        out = np.zeros((len(arrays), width))
        for i, a in enumerate(arrays):
            out[i, :a.size] = a
        return out

    P = np.stack([s.p for s in sims])
    AUX = stacked([s.aux[:int(s.p[H.REPLAY_AT])] for s in sims])
    PASSIVE = np.stack([s.passive_row for s in sims])
    PAUX = stacked([s.passive.aux for s in sims])
    records = np.full((n, steps, _loop.R_WIDTH), np.nan)
    count = np.zeros(n, np.int64)
    status = np.zeros(n, np.int64)
    states = np.stack([s.state_row() for s in sims])
    _loop.batch_kernel(n, _loop.HopperBatch(P, AUX, PASSIVE, PAUX, settings, states, seen, int(steps),
                                            float(rtol), float(atol), records, count, status))
    st = records[..., _loop.R_STATUS]
    st = np.where(np.isnan(st), int(StepStatus.NOT_RUN), st).astype(np.int8)
    data = {name: (("run", "step"), records[..., col], {"units": unit}) for name, col, unit in _STEP_FIELDS}
    data["status"] = (("run", "step"), st)
    data["steps"] = ("run", (st == int(StepStatus.OK)).sum(axis=1))
    data["final_status"] = ("run", status.astype(np.int8))
    return xr.Dataset(data, coords={"run": np.arange(n), "step": np.arange(steps),
                                    "start_apex_height": ("run", y), "start_speed": ("run", v)},
                      attrs={"models": repr(hoppers[0]) if single else f"{len(hoppers)} hoppers"})


@dataclass(frozen=True)
class _FlightStart:
    """The state a flight starts from: the COM, the leg angle and its rate."""

    x: float
    z: float
    vx: float
    vz: float
    theta: float
    theta_rate: float
    from_apex: bool = False

    def kicked(self, delta_energy, mass, index):
        vx2 = self.vx * self.vx + 2 * delta_energy / mass
        if vx2 <= 0:
            raise ValueError(f"energy_kick removes more than the kinetic energy at step {index}")
        return dataclasses.replace(self, vx=math.sqrt(vx2))


def _checked_kick(energy_kick, steps):
    """``energy_kick`` as ``(step, ΔE)`` if its step is an apex of the run (0 to steps - 1) and
    its ΔE a finite energy; a kick the run would never reach, or that is not a number, is
    refused."""
    if energy_kick is None:
        return None
    try:
        step, delta = energy_kick
    except (TypeError, ValueError):
        raise ValueError(f"energy_kick must be (step, ΔE in J); got {energy_kick!r}") from None
    top = steps - 1 if isinstance(steps, (int, np.integer)) and not isinstance(steps, bool) else None
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 0 or \
            (top is not None and step > top):
        raise ValueError(f"energy_kick's step must be an apex of the run, an integer in [0, {top}] "
                         f"(steps = {steps}); got {step!r}")
    return int(step), float(check_finite("energy_kick's ΔE (J)", delta))


def _compiled_controller(controller) -> bool:
    """Whether the compiled loop implements this controller (exactly these classes)."""
    return type(controller) in (PID, FixedLiftoff)


#: the finest trajectory record ``run()`` takes (× sqrt(L0/g)): a stance's sampling buffers hold
#: 10 sqrt(L0/g) / dt samples, about 100 MB at this
FINEST_DT = 1e-5


class _Simulation:
    """One run's set-up, the phases of a step, and the records they leave."""

    def __init__(self, hopper, apex_height, speed, steps, x0, dt, sensing_error, rtol, atol,
                 batch=False):
        if not isinstance(hopper, ControlledHopper):
            raise ValueError(f"hopper must be a leglab.ControlledHopper; got {hopper!r}")
        L0, g = hopper.leg.rest_length, hopper.gravity
        check_positive("speed", speed, "m/s")
        under = float(hopper.terrain.height(x0))  # (checked before anything is packed)
        if not apex_height - under >= hopper.touchdown_length * math.sin(hopper.angle_of_attack):
            raise ValueError(f"apex_height must be >= the touchdown height above the ground "
                             f"({under + hopper.touchdown_length * math.sin(hopper.angle_of_attack):.6g}"
                             f" m); got {apex_height:.6g} m")
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise ValueError(f"steps must be an integer >= 1; got {steps!r}")
        self.sensing_error = check_interval("sensing_error", sensing_error, 0.0, 1.0, closed="left")
        dt = math.sqrt(L0 / g) / 200 if dt is None else \
            check_interval("dt", dt, math.sqrt(L0 / g) * FINEST_DT, math.inf, closed="left", unit="s",
                           hint="sqrt(L0/g)/1e5: a stance sampled finer needs buffers of over 100 MB")
        self.hopper, self.rtol, self.atol, self.dt = hopper, rtol, atol, dt
        self.passive_step = passive_step

        p = self.p = hopper._row()
        table = hopper.leg.table()
        self.t_limit = 50 * math.sqrt(L0 / g)
        # the stance motor's table has its own spacing, whatever the record's dt; the stance is
        # sampled at it, or where dt is finer, at it divided by a power of two (the table then
        # takes every stride-th sample: the same times, to the bit, so the same run)
        self.dt_table = REPLAY_DT * math.sqrt(L0 / g)
        self.table_stride = 1
        while self.dt_table / self.table_stride > dt:
            self.table_stride *= 2
        self.dt_stance = self.dt_table / self.table_stride
        cap = _loop.replay_capacity(L0, g, self.dt_stance)
        n_buf = 1 if batch else cap
        self.buf_t, self.buf_y = np.empty(n_buf), np.empty((n_buf, 4))  # (the COM's state: no hip work)
        self.passive_buf = np.empty((n_buf, 4))
        leg_part = table if table is not None else np.zeros(0)
        terrain_part = hopper.terrain.table()
        # aux: the leg's table, the terrain's, then room for the stance motor's table
        # (a batch's kernel makes the table's room for each run itself)
        self.aux = np.concatenate([leg_part, terrain_part, np.zeros(1 if batch else H.REPLAY_COLUMNS * cap)])
        p[H.N_TERRAIN] = hopper.terrain.x.size
        p[H.TERRAIN_AT] = leg_part.size
        p[H.REPLAY_AT] = leg_part.size + terrain_part.size
        if table is not None:
            p[H.LEG + TAB_AUX_START] = 0.0
        self.ws = None if batch else k.workspace()  # (the Python loop's; a batch's kernel has its own)
        self.ground0 = ground0 = float(D.terrain_height(p, self.aux, x0))  # (the kernels' own)

        # first predictions from the passive runner
        self.passive = passive = hopper.passive()
        self.passive_row = passive._engine_row().copy()  # (its lift-off length is set per step)
        self.passive_ws = None if batch else workspace()
        self.start = (x0, apex_height, speed)
        if not batch:  # (a batch predicts all its first steps at once: run_batch)
            first = passive_step(passive, apex_height - ground0, speed) if self.predicts() else None
            self.predict(math.nan if first is None else first.stance_time,
                         math.nan if first is None else first.flight_time)
        if hopper.stance_motor == "replay" and not batch:  # the first stance replays the passive runner's
            self._replay_passive(apex_height - ground0, speed, hopper.touchdown_length)
        hopper.controller.reset(float(hopper.energy(apex_height, speed)))
        self.rows, self.samples = [], []
        self.status = StepStatus.OK
        self.time0 = 0.0

    def predicts(self):
        """Whether the passive runner predicts the first step (its start apex is above the
        runner's touchdown height)."""
        return self.start[1] - self.ground0 >= self.passive.touchdown_height

    def predict(self, stance_time, flight_time):
        """The first step's predicted durations: the passive runner's from the start apex;
        where it has none (NaN), the leg spring's half period and the fall from L0 and back."""
        hopper = self.hopper
        L0 = hopper.leg.rest_length
        self.t_stance = stance_time if np.isfinite(stance_time) else \
            math.pi * math.sqrt(hopper.mass / max(hopper.leg.k10, 1e-9))
        self.t_flight = flight_time if np.isfinite(flight_time) else 2 * math.sqrt(2 * L0 / hopper.gravity)

    def seen_factors(self, steps, seed):
        """The factor on the apex speed the controller sees at each step (sensing error)."""
        if not self.sensing_error:
            return np.ones(steps)
        return 1 + self.sensing_error * np.random.default_rng(seed).uniform(-1, 1, steps)

    def apex(self, index, state, seen_factor):
        """The apex of this flight (closed form), the energy there and the controller's
        lift-off length; the predicted phase durations with the model predictor."""
        hopper, g = self.hopper, self.hopper.gravity
        t_apex = max(state.vz, 0.0) / g
        apex_x = state.x + state.vx * t_apex
        # (t * t, as the compiled loop has it: a Python float's ** 2 is C's pow(), at times an ulp
        # from the product, and the two loops then part after some steps)
        apex_y = state.z + state.vz * t_apex - 0.5 * g * t_apex * t_apex
        vx = state.vx
        energy = float(hopper.energy(apex_y, vx))
        seen = vx * seen_factor
        l_lo = float(hopper.controller.liftoff_length(float(hopper.energy(apex_y, seen)), hopper))
        check_interval("liftoff_length", l_lo, hopper.leg.min_length, hopper.leg.rest_length,
                       closed="right", unit="m", hint="the controller's output must lie in the leg's range")
        if hopper.predictor == "model" and apex_y - self.ground0 >= self.passive.touchdown_height:
            pred = self.passive_step(self.passive.replace(liftoff_length=l_lo), apex_y - self.ground0, vx)
            if pred.status is StepStatus.OK:
                self.t_stance, self.t_flight = pred.stance_time, pred.flight_time
        if hopper.stance_motor == "model":
            self._replay_passive(apex_y - self.ground0, vx, l_lo)
        return {"x": apex_x, "y": apex_y, "vx": vx, "energy": energy, "l_lo": l_lo,
                "from_apex": state.from_apex}

    def _replay_passive(self, apex_height, speed, l_lo):
        """The stance motor's table from the passive runner's stance from this apex (kept
        unchanged where the passive runner has no stance from it)."""
        if not apex_height >= self.passive.touchdown_height:
            return
        n = _loop.passive_stance(Runner(self.passive_row, self.passive.aux, float(self.rtol), float(self.atol)),
                                 float(apex_height), float(speed), float(l_lo), np.empty(OUT_WIDTH),
                                 Samples(float(self.dt_table), self.buf_t, self.passive_buf), self.passive_ws)
        if n > 0:
            _loop.set_replay(self.p, self.aux, self.buf_t, self.passive_buf, n, 1)

    def _motor(self, times):
        """Motor angles and rates at ``times`` of the current phase (NumPy arrays)."""
        angle, rate = np.empty(times.size), np.empty(times.size)
        k.commands_at(self.p, self.aux, times, angle, rate)
        return angle, rate

    def flight(self, index, state, apex):
        """Flight from lift-off (or the start apex) to touchdown: the touchdown (COM, foot,
        leg angle, flight time), or None after a fall."""
        hopper, p, g = self.hopper, self.p, self.hopper.gravity
        x, z, vx, vz = state.x, state.z, state.vx, state.vz
        p[H.PHASE] = H.FLIGHT
        p[H.X0], p[H.Z0], p[H.VX0], p[H.VZ0] = x, z, vx, vz
        p[H.L_LO] = apex["l_lo"]
        # from the start apex the leg is already at α0: no swing (and no motor rate)
        p[H.T_SWING] = 0.0 if state.from_apex else hopper.swing_fraction * self.t_flight
        p[H.T_STANCE] = self.t_stance
        y0 = np.array([state.theta, state.theta_rate, 0.0, 0.0, 0.0])
        with compile_notice(k.integrate_phase, "the controlled hopper"):
            outcome, t_fl, n = k.integrate_phase(p, self.aux, y0, self.t_limit, self.rtol, self.atol,
                                                 self.dt, self.buf_t, self.buf_y, self.ws)
        yf = self.ws.y_end.copy()
        tt = self.buf_t[:n].copy()
        th, lens = np.empty(n), np.empty(n)
        k.flight_legs_at(p, self.aux, tt, self.buf_y[:n, 0].copy(), th, lens)
        cmd, _ = self._motor(tt)
        zero = np.zeros(n)
        self.samples.append(dict(time=self.time0 + tt, x=x + vx * tt, y=z + vz * tt - 0.5 * g * tt**2,
                                 vx=np.full(n, vx), vy=vz - g * tt, leg_length=lens, leg_angle=th,
                                 motor_angle=cmd, leg_force=zero, spring_force=zero, damper_force=zero,
                                 phase=np.zeros(n, int), step=np.full(n, index)))
        code = _loop.flight_status(p, outcome, t_fl)
        if code != int(StepStatus.OK):
            self.status = StepStatus(code)
            self._record(index, apex, math.nan, t_fl, math.nan)
            return None
        theta_td = float(k.flight_leg_angle(p, self.aux, t_fl, yf[0]))
        length_td = float(D.flight_length(p, t_fl))
        xc, zc = x + vx * t_fl, z + vz * t_fl - 0.5 * g * t_fl * t_fl
        foot_x = xc + length_td * math.cos(theta_td)
        self.time0 += t_fl
        return {"com": (xc, zc, vx, vz - g * t_fl), "foot": (foot_x, float(D.terrain_height(p, self.aux, foot_x))),
                "theta": theta_td, "time": t_fl}

    def stance(self, index, apex, touchdown):
        """Stance from touchdown to lift-off: the next flight's start, or None after a fall."""
        hopper, p = self.hopper, self.p
        (xc, zc, vx, vz), (foot_x, foot_z) = touchdown["com"], touchdown["foot"]
        p[H.PHASE] = H.STANCE
        p[H.X_FOOT], p[H.Z_FOOT] = foot_x, foot_z
        p[H.THETA_TD] = touchdown["theta"]
        s0 = np.array([xc - foot_x, zc - foot_z, vx, vz, 0.0])
        outcome, t_st, n = k.integrate_phase(p, self.aux, s0, self.t_limit, self.rtol, self.atol,
                                             self.dt_stance, self.buf_t, self.buf_y, self.ws)
        ys = self.ws.y_end.copy()
        full_t, full_s = self.buf_t[:n].copy(), self.buf_y[:n].copy()
        every = max(int(self.dt / self.dt_stance * (1 + 1e-12)), 1)  # the record: at most dt apart, and the end
        keep = np.unique(np.r_[np.arange(0, n, every), n - 1]) if n else np.zeros(0, int)
        st, tt = full_s[keep], full_t[keep]
        L = np.hypot(st[:, 0], st[:, 1])
        rate = (st[:, 0] * st[:, 2] + st[:, 1] * st[:, 3]) / L
        th = np.arctan2(st[:, 1], -st[:, 0])
        th_rate = (st[:, 1] * st[:, 2] - st[:, 0] * st[:, 3]) / L**2
        cmd, cmd_rate = self._motor(tt)
        on = float(hopper.stance_motor != "off")
        damper_rate = cmd_rate - th_rate if hopper.damper == "relative" else -th_rate
        self.samples.append(dict(time=self.time0 + tt, x=foot_x + st[:, 0], y=foot_z + st[:, 1],
                                 vx=st[:, 2], vy=st[:, 3], leg_length=L, leg_angle=th, motor_angle=cmd,
                                 leg_force=axial_force(p[H.LEG:H.LEG + LEG_WIDTH], self.aux, L, rate),
                                 spring_force=on * hopper.rotational_stiffness * (cmd - th) / L,
                                 damper_force=on * hopper.rotational_damping * damper_rate / L,
                                 phase=np.ones(tt.size, int), step=np.full(tt.size, index)))
        self.time0 += t_st
        if outcome == k.LIFTOFF and hopper.stance_motor == "replay":  # the next stance replays this
            _loop.set_replay(p, self.aux, self.buf_t, self.buf_y, n, self.table_stride)
        if outcome != k.LIFTOFF:
            self.status = StepStatus(_loop.stance_status(outcome, float(ys[0])))
            self._record(index, apex, t_st, touchdown["time"], math.nan)
            return None
        self._record(index, apex, t_st, touchdown["time"], float(ys[4]), StepStatus.OK)
        if hopper.predictor == "last":
            self.t_stance = t_st
            if not apex["from_apex"]:
                self.t_flight = touchdown["time"]
        # lift-off: the next flight, the leg leaving at its kinematic angle and rate
        length2 = ys[0] * ys[0] + ys[1] * ys[1]
        return _FlightStart(foot_x + ys[0], foot_z + ys[1], ys[2], ys[3], math.atan2(ys[1], -ys[0]),
                            (ys[1] * ys[2] - ys[0] * ys[3]) / length2)

    def settings(self, until_x, energy_kick):
        """The compiled loop's settings row (``leglab.control._loop``)."""
        hopper, L0 = self.hopper, self.hopper.leg.rest_length
        c = np.zeros(_loop.C_WIDTH)
        ctl = hopper.controller
        if type(ctl) is PID:
            c[_loop.C_PID] = 1.0
            c[_loop.C_KP], c[_loop.C_KI], c[_loop.C_KD] = ctl.kp, ctl.ki, ctl.kd
            c[_loop.C_LOWER], c[_loop.C_UPPER] = ctl.lower * L0, ctl.upper * L0
            c[_loop.C_SETPOINT] = float(hopper.energy(self.start[1], self.start[2])) \
                if ctl.setpoint is None else ctl.setpoint
        else:
            length = hopper.touchdown_length if ctl.length is None else ctl.length
            c[_loop.C_FIXED] = check_interval("liftoff_length", length, hopper.leg.min_length, L0,
                                              closed="right", unit="m",
                                              hint="the controller's output must lie in the leg's range")
        c[_loop.C_SWING] = hopper.swing_fraction
        c[_loop.C_PREDICT_MODEL] = float(hopper.predictor == "model")
        c[_loop.C_MOTOR_MODEL] = float(hopper.stance_motor == "model")
        c[_loop.C_REPLAY_LAST] = float(hopper.stance_motor == "replay")
        c[_loop.C_UNTIL_X] = math.inf if until_x is None else until_x
        c[_loop.C_KICK_STEP] = -1 if energy_kick is None else energy_kick[0]
        c[_loop.C_KICK_ENERGY] = 0.0 if energy_kick is None else energy_kick[1]
        c[_loop.C_GROUND0] = self.ground0
        c[_loop.C_DT_STANCE] = self.dt_table  # (the compiled loop records no trajectory)
        c[_loop.C_T_LIMIT] = self.t_limit
        c[_loop.C_PASSIVE_TD] = self.passive.touchdown_height
        c[_loop.C_REST_LENGTH] = hopper.leg.rest_length
        return c

    def start_from(self, state):
        """Start from a lift-off (:class:`HopperState`) instead of the apex: the PID's memory,
        the predicted durations and the stance motor's table from it."""
        self.lift_off = state
        self.t_stance, self.t_flight = float(state.stance_time), float(state.flight_time)
        ctl = self.hopper.controller
        if isinstance(ctl, PID):
            ctl._integral = float(state.integral)
            ctl._previous = None if state.previous is None else float(state.previous)
        if self.hopper.stance_motor == "replay":
            if state.replay is None:
                raise ValueError("start has no replay table, and this hopper's stance motor replays")
            times, angles, rates = (np.asarray(a, float) for a in state.replay)
            n = times.size
            room = (self.aux.size - int(self.p[H.REPLAY_AT])) // H.REPLAY_COLUMNS
            if not 2 <= n <= room or angles.size != n or rates.size != n:
                raise ValueError(f"start.replay must hold 2 to {room} samples of times, angles and rates "
                                 f"alike; got {times.size}, {angles.size}, {rates.size}")
            write_replay_table(self.p, self.aux, times, angles, rates)

    def state_row(self):
        """The compiled loop's start state (``_loop.S_*``): the start apex, or a lift-off."""
        s = np.zeros(_loop.S_WIDTH)
        start = getattr(self, "lift_off", None)
        if start is None:
            x0, y0, v0 = self.start
            s[_loop.S_X], s[_loop.S_Z], s[_loop.S_VX] = x0, y0, v0
            s[_loop.S_THETA], s[_loop.S_FROM_APEX] = self.hopper.angle_of_attack, 1.0
        else:
            s[_loop.S_X], s[_loop.S_Z], s[_loop.S_VX], s[_loop.S_VZ] = start.x, start.z, start.vx, start.vz
            s[_loop.S_THETA], s[_loop.S_THETA_RATE] = start.leg_angle, start.leg_rate
            s[_loop.S_INTEGRAL] = start.integral
            if start.previous is not None:
                s[_loop.S_PREVIOUS], s[_loop.S_HAVE_PREVIOUS] = start.previous, 1.0
        s[_loop.S_T_STANCE], s[_loop.S_T_FLIGHT] = self.t_stance, self.t_flight
        return s

    def loop(self, settings, seen, p=None, aux=None, passive_row=None):
        """The compiled closed loop's :class:`~leglab.control._loop.Loop` of this run (on
        other copies of the hopper's row, tables or passive row where given)."""
        return _loop.Loop(self.p if p is None else p, self.aux if aux is None else aux,
                          self.passive_row if passive_row is None else passive_row, self.passive.aux,
                          settings, seen, float(self.rtol), float(self.atol))

    def compiled(self, steps, until_x, energy_kick, seen):
        """The whole run in the compiled loop: the per-step table, no trajectory."""
        records = np.full((steps, _loop.R_WIDTH), np.nan)
        state = self.state_row()
        with compile_notice(_loop.closed_loop, "the controlled hopper's closed loop"):
            n, status = _loop.closed_loop(self.loop(self.settings(until_x, energy_kick), seen), state,
                                          int(steps), records)
        if status == _loop.KICK_TOO_LARGE:
            raise ValueError(f"energy_kick removes more than the kinetic energy at step {energy_kick[0]}")
        self.status = StepStatus(status)
        done = records[:n]
        columns = {name: done[:, col] for name, col, _ in _STEP_FIELDS}
        columns["status"] = done[:, _loop.R_STATUS].astype(np.int64)
        return self.result(columns)

    def _record(self, index, apex, t_st, t_fl, work, status=None):
        self.rows.append(_row(index, apex["x"], apex["y"], apex["vx"], apex["energy"], apex["l_lo"],
                              t_st, t_fl, work, self.status if status is None else status))

    def result(self, columns=None) -> HopperRun:
        """The run's HopperRun: its steps from ``columns`` (each field's values, the compiled
        loop's records) or from the Python loop's rows."""
        import xarray as xr

        rows, samples = self.rows, self.samples
        if columns is None:
            columns = {name: np.array([r[name] for r in rows]) for name, _, _ in _STEP_FIELDS}
            columns["status"] = np.array([r["status"] for r in rows], dtype=np.int64)
        units = [(name, unit) for name, _, unit in _STEP_FIELDS] + [("status", "")]
        steps_ds = xr.Dataset(
            {name: ("step", columns[name], {"units": u}) for name, u in units},
            coords={"step": np.arange(columns["status"].size)},
            attrs={"final_status": self.status.name, "model": repr(self.hopper)})
        if not samples:  # (the compiled loop's: a copy of one made once, cheaper than a new one)
            return HopperRun(steps_ds, _no_trajectory().copy(deep=True), self.status, self.hopper)
        fields = {key: np.concatenate([s[key] for s in samples]) for key in samples[0]}
        units = {"x": "m", "y": "m", "vx": "m/s", "vy": "m/s", "leg_length": "m", "leg_angle": "rad",
                 "motor_angle": "rad", "leg_force": "N", "spring_force": "N", "damper_force": "N"}
        traj = xr.Dataset({key: ("time", v, {"units": units.get(key, "")})
                           for key, v in fields.items() if key != "time"},
                          coords={"time": ("time", fields["time"], {"units": "s"})})
        return HopperRun(steps_ds, traj, self.status, self.hopper)


#: the steps' fields: name, column of the compiled loop's records, unit (and the status apart,
#: an integer)
_STEP_FIELDS = (("apex_x", _loop.R_APEX_X, "m"), ("apex_height", _loop.R_APEX_Y, "m"),
                ("speed", _loop.R_SPEED, "m/s"), ("energy", _loop.R_ENERGY, "J"),
                ("liftoff_length", _loop.R_L_LO, "m"), ("stance_time", _loop.R_T_ST, "s"),
                ("flight_time", _loop.R_T_FL, "s"), ("hip_work", _loop.R_WORK, "J"))


@functools.cache
def _no_trajectory():
    """The trajectory of a run without one: no samples, the time coordinate only."""
    import xarray as xr

    return xr.Dataset(coords={"time": ("time", np.zeros(0), {"units": "s"})})


def _row(index, apex_x, apex_y, vx, energy, l_lo, t_st, t_fl, work, status):
    return {"apex_x": apex_x, "apex_height": apex_y, "speed": vx, "energy": energy, "liftoff_length": l_lo,
            "stance_time": t_st, "flight_time": t_fl, "hip_work": work, "status": int(status)}


@register("rough_ground", ControlledHopper)
def _rough_ground_runs(hopper, y0, v0, sigma, trials, max_steps, seed, patch):
    """:func:`leglab.rough_ground`'s runs of a controlled hopper: one :func:`run` per trial over
    random patch terrain (steps, the statuses of the falls, whether Ctrl-C stopped them, and the
    cap they ran to)."""

    L0 = hopper.leg.rest_length
    patch = L0 if patch is None else float(check_positive("patch", patch, "m"))
    rng = np.random.default_rng(seed)
    steps = np.empty(trials, np.int32)
    status = np.zeros(trials, np.int8)
    reach = max_steps * 4.0 * L0 + 2.0  # longer than any run's path
    x = np.arange(0.5 * L0, reach, patch)
    t = 0
    try:
        for t in range(trials):
            z = np.clip(rng.normal(0.0, sigma, x.size), -0.5 * hopper.touchdown_length,
                        0.5 * hopper.touchdown_length)
            terrain = Terrain.steps(x, np.diff(np.r_[0.0, z]))
            result = run(hopper.replace(terrain=terrain), y0, v0, steps=max_steps)
            done = int((result.steps["status"].values == 0).sum())  # steps completed
            steps[t] = max_steps if result.survived and done >= max_steps else min(done, max_steps - 1)
            status[t] = 0 if result.survived else result.status.value
    except KeyboardInterrupt:  # Ctrl-C: the runs finished so far
        return steps[:t], status[:t], True, max_steps
    return steps, status, False, max_steps
