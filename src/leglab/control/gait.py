"""Periodic gaits of the controlled hopper: fixed points of its closed loop's step map.

A step of the controlled hopper maps one lift-off to the next.  What the next step depends
on is more than the COM: the leg's angle and rate at lift-off, the phase durations the swing
and the stance motor are timed by, the PID's sum and last error, and, with the replaying
stance motor, the whole leg-angle trajectory of the last stance.  That trajectory enters as
its samples on the table's own time grid (``k·dt`` from touchdown, the last sample at the
lift-off time), continued beyond the lift-off along the last rate, as the motor plays it;
the grid has a fixed number of points, so the state has a fixed size however long the
stance.  A gait is a fixed point ``P(u) = u`` of this map; its multipliers are the
eigenvalues of the Jacobian of ``P`` there, the table's directions included: those of the
closed loop.  Coordinates that the next step does not depend on give zero multipliers.

The map is the compiled closed loop itself (``leglab.control._loop.closed_loop``, one step),
so a gait found here repeats under :func:`leglab.control.run`.  The Jacobian is never formed:
Newton-Krylov (``scipy.optimize.newton_krylov``) needs only its products with the Krylov
directions, differences of the map along each, which are smooth where a single table sample's
effect on the next step (about 1e-8) is below the map's noise; the largest multipliers come
from ARPACK (``scipy.sparse.linalg.eigs``) on central differences along its Arnoldi
directions, and ``multiplier_error`` from repeating that at twice the step.  See
docs/model.md §4.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_finite, check_interval, check_positive
from ..model import Quantity, SectionMap, register
from ..engine.status import StepStatus
from ..engine.step import OK
from . import _layout as H
from . import _loop
from .controllers import PID
from .hopper import (PID_FIELDS, ControlledHopper, HopperState, _compiled_controller, _Simulation,
                     replay_table, run, value_of, with_values, write_replay_table)

__all__ = ["HopperGait", "find_hopper_gait", "continue_hopper_gait", "HOPPER_PARAMETERS"]

#: step of the central differences along a direction (scaled coordinates)
DIFFERENCE_STEP = 1e-6
#: a scaled residual below this (times the loop's rtol) is a converged gait: the map's own
#: noise is some tens of rtol
RESIDUAL_TOL = 100.0
#: a residual that Newton does not reduce further, below this (times rtol), is the map's
#: noise floor: also converged
NOISE_TOL = 1e4
#: the residual (scaled) of a trial state from which the hopper falls: Newton's line search
#: backs off from it
FALL_RESIDUAL = 1e3
#: the table's grid holds this many more points than the guess's stance needs
GRID_MARGIN = 1.25
#: where Newton does not converge from the guess, it starts again from the guess moved on by
#: this many of the hopper's own steps (their contraction takes out the fast directions, and
#: Newton's next try starts in another place of a basin that, next to a fold, is narrow)
RETRY_STEPS = 3

#: the parameters continue_hopper_gait follows: the hopper's fields and the PID's gains
HOPPER_PARAMETERS = ("angle_of_attack", "rotational_stiffness", "rotational_damping", "swing_fraction",
                     "touchdown_length", "retraction", "leg_mass") + PID_FIELDS


@dataclass(frozen=True)
class HopperGait:
    """A periodic gait of the controlled hopper (or why none was found from the guess).

    Attributes
    ----------
    hopper : ControlledHopper
        The hopper, its PID's set point fixed (the guess's energy where it had none).
    state : HopperState
        The gait's lift-off: start :func:`leglab.control.run` there with ``start=``.
    apex_height, speed, energy : float
        The apex after that lift-off (m, m/s, J).
    period : int
        Steps per period.
    multipliers : ndarray of complex
        The largest eigenvalues of the closed loop's step map at the gait (``multipliers=``
        of them, by ARPACK), largest modulus first; the others are smaller than the last.
    coordinates : tuple of str
        The state's coordinates (lengths scaled by L0, times by sqrt(L0/g), ...).
    multiplier_error : float
        The largest change of the leading half of the multipliers at twice the difference
        step.
    residual : float
        Largest scaled component of ``P(u) - u`` at the result.
    iterations : int
        Newton iterations taken.
    status : str
        ``"converged"``, ``"not_converged"`` or ``"fell"`` (the map is not defined near the
        guess: the hopper falls).
    """

    hopper: ControlledHopper = field(repr=False)
    state: HopperState | None = field(repr=False)
    apex_height: float
    speed: float
    energy: float
    period: int
    multipliers: np.ndarray = field(repr=False)
    coordinates: tuple = field(repr=False)
    multiplier_error: float
    residual: float
    iterations: int
    status: str
    rtol: float = field(default=1e-12, repr=False)
    atol: float = field(default=1e-14, repr=False)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def spectral_radius(self) -> float:
        """Largest multiplier modulus (NaN if not converged)."""
        return float(np.abs(self.multipliers[0])) if self.multipliers.size else math.nan

    @property
    def stable(self) -> bool:
        """All multipliers inside the unit circle (False if not converged)."""
        return self.converged and self.spectral_radius < 1.0

    def to_dataset(self):
        """The gait as an ``xarray.Dataset`` (save it with :func:`leglab.save`): the
        multipliers (real and imaginary parts), the state's coordinates (scaled) and the
        gait's numbers as attributes."""
        import xarray as xr

        from .._version import __version__

        m = self.multipliers
        data = {"multiplier_real": ("multiplier", m.real, {"units": "1", "long_name": "multiplier, real part"}),
                "multiplier_imag": ("multiplier", m.imag, {"units": "1", "long_name": "multiplier, imaginary part"}),
                "multiplier_modulus": ("multiplier", np.abs(m), {"units": "1", "long_name": "multiplier, modulus"})}
        attrs = {"apex_height": self.apex_height, "speed": self.speed, "energy": self.energy,
                 "period": self.period, "status": self.status, "stable": int(self.stable),
                 "spectral_radius": self.spectral_radius, "multiplier_error": self.multiplier_error,
                 "residual": self.residual, "iterations": self.iterations, "model": repr(self.hopper),
                 "leglab_version": __version__}
        if self.state is not None:
            st = self.state
            attrs |= {"liftoff_" + k: float(getattr(st, k)) for k in
                      ("z", "vx", "vz", "leg_angle", "leg_rate", "stance_time", "flight_time", "integral")}
            if st.replay is not None:
                times, angles, rates = st.replay
                data |= {"replay_angle": ("replay_time", angles, {"units": "rad"}),
                         "replay_rate": ("replay_time", rates, {"units": "rad/s"})}
        ds = xr.Dataset(data, attrs=attrs)
        if self.state is not None and self.state.replay is not None:
            ds = ds.assign_coords(replay_time=("replay_time", self.state.replay[0], {"units": "s"}))
        return ds

    def run(self, steps: int = 20, **kwargs):
        """Run the hopper from the gait's lift-off (:func:`leglab.control.run`)."""
        if self.state is None:
            raise ValueError(f"this gait has no state (status {self.status!r})")
        kwargs.setdefault("rtol", self.rtol)
        kwargs.setdefault("atol", self.atol)
        return run(self.hopper, start=self.state, steps=steps, **kwargs)


def _fixed_setpoint(hopper, energy):
    """The hopper with its PID's set point fixed at ``energy`` where it had none."""
    ctl = hopper.controller
    if isinstance(ctl, PID) and ctl.setpoint is None:
        return hopper.replace(controller=dataclasses.replace(ctl, setpoint=float(energy)))
    return hopper


class _StepMap:
    """The closed loop's one-step map on a fixed-size state vector (scaled coordinates)."""

    def __init__(self, hopper, sim, rows, grid, period=1):
        self.hopper, self.sim, self.period = hopper, sim, period
        self.p, self.aux, self.passive, self.paux, self.c = rows
        L0, g, m = hopper.leg.rest_length, hopper.gravity, hopper.mass
        T, V = math.sqrt(L0 / g), math.sqrt(g * L0)
        names = ["z", "vx", "vz", "leg_angle", "leg_rate", "stance_time", "flight_time"]
        scales = [L0, V, V, 1.0, 1.0 / T, T, T]
        ctl = hopper.controller
        self.pid = isinstance(ctl, PID)
        self.integral = self.pid and ctl.ki != 0.0  # (with ki = 0 the sum acts on nothing)
        if self.pid:
            names += ["integral", "previous"] if self.integral else ["previous"]
            scales += [m * g * L0] * (2 if self.integral else 1)
        self.replay = hopper.stance_motor == "replay"
        self.grid = grid  # points of the table's grid
        self.dt = sim.dt_table
        if self.replay:
            names += ["replay_end"] + [f"replay_angle_{i}" for i in range(grid)] + \
                     [f"replay_rate_{i}" for i in range(grid)]
            scales += [T] + [1.0] * grid + [1.0 / T] * grid
        self.names, self.scales = tuple(names), np.array(scales)
        self.ground = float(hopper.terrain.height(0.0))
        self.seen = np.ones(period)
        self.records = np.empty((period, _loop.R_WIDTH))

    # the state vector <-> the loop's state row and table
    def pack(self, s, times, angles, rates):
        u = [s[_loop.S_Z] - self.ground, s[_loop.S_VX], s[_loop.S_VZ], s[_loop.S_THETA],
             s[_loop.S_THETA_RATE], s[_loop.S_T_STANCE], s[_loop.S_T_FLIGHT]]
        if self.pid:
            u += [s[_loop.S_INTEGRAL], s[_loop.S_PREVIOUS]] if self.integral else [s[_loop.S_PREVIOUS]]
        if self.replay:
            n = times.size
            k = np.arange(self.grid)
            on = k < n - 1  # the samples before the lift-off lie on the grid, k·dt
            if (~on).sum() < 1:
                return None  # (the stance outgrew the grid)
            a = np.where(on, angles[np.minimum(k, n - 1)], angles[-1] + rates[-1] * (k * self.dt - times[-1]))
            r = np.where(on, rates[np.minimum(k, n - 1)], rates[-1])
            u = np.concatenate([u, [times[-1]], a, r])
        return np.asarray(u, float) / self.scales

    def unpack(self, u):
        """The loop's state row and the stance motor's table (or None) for a state vector."""
        v = u * self.scales
        s = np.zeros(_loop.S_WIDTH)
        s[_loop.S_Z], s[_loop.S_VX], s[_loop.S_VZ] = v[0] + self.ground, v[1], v[2]
        s[_loop.S_THETA], s[_loop.S_THETA_RATE] = v[3], v[4]
        s[_loop.S_T_STANCE], s[_loop.S_T_FLIGHT] = v[5], v[6]
        i = 7
        if self.pid:
            if self.integral:
                s[_loop.S_INTEGRAL] = v[i]
                i += 1
            s[_loop.S_PREVIOUS], s[_loop.S_HAVE_PREVIOUS] = v[i], 1.0
            i += 1
        if not self.replay:
            return s, None
        t_end = v[i]
        a, r = v[i + 1:i + 1 + self.grid], v[i + 1 + self.grid:]
        k = int(np.count_nonzero(np.arange(self.grid) * self.dt < t_end))  # grid samples before it
        if not 1 <= k < self.grid:
            return s, "outside"
        end_angle = a[k] - r[k] * (k * self.dt - t_end)
        times = np.r_[np.arange(k) * self.dt, t_end]
        return s, (times, np.r_[a[:k], end_angle], np.r_[r[:k], r[k]])

    def state(self, u) -> HopperState:
        s, table = self.unpack(u)
        return HopperState(0.0, s[_loop.S_Z], s[_loop.S_VX], s[_loop.S_VZ], s[_loop.S_THETA],
                           s[_loop.S_THETA_RATE], s[_loop.S_T_STANCE], s[_loop.S_T_FLIGHT],
                           s[_loop.S_INTEGRAL], s[_loop.S_PREVIOUS] if self.pid else None,
                           None if table is None else tuple(np.array(x) for x in table))

    def __call__(self, u):
        """P(u) (``period`` steps), or None where the hopper falls (or the state leaves the
        grid)."""
        s, table = self.unpack(u)
        if isinstance(table, str) or not np.all(np.isfinite(s)):
            return None
        p, aux = self.p.copy(), self.aux.copy()
        if table is not None:
            if H.REPLAY_COLUMNS * table[0].size > aux.size - int(p[H.REPLAY_AT]):
                return None
            write_replay_table(p, aux, *table)
        count, status = _loop.closed_loop(self.sim.loop(self.c, self.seen, p, aux, self.passive.copy()),
                                          s, self.period, self.records)
        if count != self.period or status != OK:
            return None
        return self.pack(s, *replay_table(p, aux)) if self.replay else self.pack(s, None, None, None)

    def residual(self, u):
        """P(u) - u, or None where the hopper falls."""
        Pu = self(u)
        return None if Pu is None else Pu - u

    def operator(self, u, base, h=DIFFERENCE_STEP):
        """The Jacobian of P at u as a linear operator: central differences along each
        direction, a step of ``h`` (scaled coordinates)."""
        from ..stability.gaits import difference_operator

        return difference_operator(self, u, base, h)


def _map_for(hopper, apex_height, speed, start, rtol, atol, grid=None, period=1):
    """The hopper with a fixed set point, its step map, and the start's state vector (the
    lift-off after the first step from the apex, or ``start``)."""
    if start is not None:
        _, apex_height, speed = start.apex(hopper.gravity)
    hopper = _fixed_setpoint(hopper, hopper.energy(apex_height, speed))
    sim = _Simulation(hopper, float(apex_height), float(speed), 1, 0.0, None, 0.0, rtol, atol)
    c = sim.settings(None, None)
    if start is None:
        s = sim.state_row()
        count, status = _loop.closed_loop(sim.loop(c, np.ones(1)), s, 1, np.empty((1, _loop.R_WIDTH)))
        if count != 1 or status != OK:
            return hopper, None, None, StepStatus(status if status >= 0 else int(StepStatus.NOT_RUN))
    else:
        sim.start_from(start)
        s = sim.state_row()
    rows = (sim.p, sim.aux, sim.passive_row, sim.passive.aux, c)
    n = int(sim.p[H.REPLAY_N])
    if grid is None:
        grid = int(math.ceil(GRID_MARGIN * n)) + 4
    step_map = _StepMap(hopper, sim, rows, grid, period)
    table = replay_table(sim.p, sim.aux) if step_map.replay else (None, None, None)
    u = step_map.pack(s, *table)
    return hopper, step_map, u, StepStatus.OK


def _newton(step_map, u, max_iterations, rtol):
    """Newton-Krylov on P(u) - u (:func:`leglab.stability.gaits.newton_krylov_solve`, the one
    Newton of large section states): (u, residual, iterations, status)."""
    from ..stability.gaits import newton_krylov_solve

    return newton_krylov_solve(step_map.residual, u, max_iterations, RESIDUAL_TOL * rtol,
                               NOISE_TOL * rtol, FALL_RESIDUAL)


def find_hopper_gait(hopper: ControlledHopper, apex_height: float | None = None,
                     speed: float | None = None, *, start: HopperState | None = None, period: int = 1,
                     max_iterations: int = 30, multipliers: int = 12, rtol: float = 1e-12,
                     atol: float = 1e-14, _grid=None) -> HopperGait:
    """A periodic gait of the controlled hopper near a guess, by Newton's method on the closed
    loop's step map (:func:`leglab.find_gait` calls this for a ``ControlledHopper``).

    Parameters
    ----------
    hopper : ControlledHopper
        On flat ground, with a built-in controller (:class:`~leglab.PID` or
        :class:`~leglab.control.FixedLiftoff`).  A PID without a set point gets the guess's
        apex energy as its set point (the gait's hopper says so).
    apex_height, speed : float
        The guess's apex (m, m/s); Newton starts from the lift-off after the first step
        from it.  Or:
    start : HopperState
        A lift-off to start from (a neighbouring gait's state, say).
    period : int
        Steps per period: a fixed point of the ``period``-step map.
    max_iterations : int
        Newton iterations before giving up.
    multipliers : int
        How many of the largest multipliers to compute.
    rtol, atol : float
        The closed loop's tolerances, at most 1e-11: the map's noise (some tens of rtol)
        must stay below what Newton-Krylov's differences resolve (at rtol 1e-10 it does
        not converge).

    Returns
    -------
    HopperGait
        Newton starts from the lift-off after the first step from the guess; where it does not
        converge, it tries once more from :data:`RETRY_STEPS` steps of the hopper further on.
        A guess from which neither converges returns a gait whose status says so.

    Examples
    --------
    >>> import leglab
    >>> from leglab.control import closest_seed_hopper
    >>> gait = leglab.find_gait(closest_seed_hopper(), 0.155, 1.0)
    >>> gait.status, gait.stable, round(gait.apex_height, 4)
    ('converged', True, 0.1584)
    """
    if not isinstance(hopper, ControlledHopper):
        raise ValueError(f"hopper must be a leglab.ControlledHopper; got {hopper!r}")
    if not _compiled_controller(hopper.controller):
        raise ValueError(f"gaits of the controlled hopper need a built-in controller (PID, FixedLiftoff); "
                         f"got {hopper.controller!r}")
    if hopper.terrain.largest_rise != 0.0:
        z = hopper.terrain.z
        raise ValueError("gaits of the controlled hopper need flat ground; this terrain has steps "
                         f"(heights {np.min(z):g} to {np.max(z):g} m)")
    check_interval("rtol", rtol, 1e-14, 1e-11, closed="both",
                   hint="the gait's Newton needs the closed loop this tight")
    check_interval("atol", atol, 1e-16, 1e-11, closed="both")
    for name, value in (("max_iterations", max_iterations), ("multipliers", multipliers), ("period", period)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1; got {value!r}")
    if start is None:
        if apex_height is None or speed is None:
            raise ValueError("find_gait needs a guess: apex_height and speed (or start=)")
        apex_height = float(check_finite("apex_height", apex_height))
        speed = float(check_positive("speed", speed, "m/s"))
    elif not isinstance(start, HopperState):
        raise ValueError(f"start must be a leglab.control.HopperState; got {start!r}")
    hopper, step_map, u, first = _map_for(hopper, apex_height, speed, start, rtol, atol, _grid, int(period))
    if step_map is None:
        raise ValueError(f"the hopper's first step from apex_height = {apex_height:.6g} m, speed = "
                         f"{speed:.6g} m/s falls ({first.name}): no gait can start there")
    u0 = u
    u, residual, iterations, status = _newton(step_map, u0, max_iterations, rtol)
    if status != "converged":
        moved = _stepped(step_map, u0, RETRY_STEPS)
        if moved is not None:
            retry = _newton(step_map, moved, max_iterations, rtol)
            if retry[3] == "converged" or retry[1] < residual:
                u, residual, status = retry[0], retry[1], retry[3]
            iterations += retry[2]
    return _gait(hopper, step_map, u, residual, iterations, status, multipliers, rtol, atol)


@register("find_gait", ControlledHopper)
def _hopper_gait(hopper, apex_height, speed, *, period=1, max_iterations=30, jacobian="variational",
                 **coordinates):
    """:func:`leglab.find_gait` of a controlled hopper: :func:`find_hopper_gait`."""
    if jacobian != "variational":
        raise ValueError("a ControlledHopper's gaits take their Jacobian from differences of the "
                         "closed loop; leave jacobian at its default")
    if coordinates:
        raise ValueError(f"{sorted(coordinates)[0]} is not a coordinate of a hopper's section "
                         "(apex_height, speed)")
    return find_hopper_gait(hopper, apex_height, speed, period=period, max_iterations=max_iterations)


def _stepped(step_map, u, n):
    """``P^n(u)``: the state ``n`` periods on, or None where the hopper falls on the way."""
    for _ in range(n):
        u = step_map(u)
        if u is None:
            return None
    return u


def _leading(step_map, u, k, h):
    """The ``k`` largest multipliers (:func:`leglab.stability.gaits.leading_multipliers` on the
    step map's difference operator), largest first."""
    from ..stability.gaits import leading_multipliers

    return leading_multipliers(step_map.operator(u, step_map(u), h), k)


def _gait(hopper, step_map, u, residual, iterations, status, k, rtol, atol):
    from ..stability.gaits import MapFell

    error = math.nan
    multipliers = np.zeros(0, complex)
    if status == "converged":
        try:
            multipliers = _leading(step_map, u, k, DIFFERENCE_STEP)
            other = _leading(step_map, u, k, 2 * DIFFERENCE_STEP)  # (the error estimate)
            if multipliers.size and other.size:
                error = float(max(np.min(np.abs(other - m)) for m in multipliers[:max(1, k // 2)]))
        except MapFell:
            status = "fell"
    if status == "converged":
        state = step_map.state(u)
        x, y, v = state.apex(hopper.gravity)
        energy = float(hopper.energy(y, v))
    else:
        multipliers, state, y, v, energy = np.zeros(0, complex), None, math.nan, math.nan, math.nan
    return HopperGait(hopper, state, float(y), float(v), energy, step_map.period, multipliers,
                      step_map.names, error, float(residual), int(iterations), status, rtol, atol)


class _LoopModel:
    """The hopper's closed loop as a :class:`leglab.Model` whose section is its whole state:
    the step map's scaled vector (the COM and leg at lift-off, the phase durations, the PID's
    memory, the replayed stance's table on one fixed grid).  Its gaits are the hopper's; the
    generic continuation (:func:`leglab.continue_gait`) follows them through it, with the
    Jacobian applied along each direction (the vector has hundreds of coordinates)."""

    section_is_state = True
    conservative = False

    def __init__(self, hopper, state, grid, rtol, atol):
        _, self.map, _, _ = _map_for(hopper, None, None, state, rtol, atol, grid, 1)
        self.hopper, self.state, self.grid, self.rtol, self.atol = hopper, state, self.map.grid, rtol, atol
        self.section = tuple(Quantity(n, "1", f"{n} (scaled)") for n in self.map.names)
        self.parameters = {name: q for name, q in hopper.parameters.items() if name in HOPPER_PARAMETERS}

    def __eq__(self, other):
        return isinstance(other, _LoopModel) and self.hopper == other.hopper and self.grid == other.grid

    def __hash__(self):
        return hash(self.grid)

    def __repr__(self):
        return f"closed loop of {self.hopper!r}"

    def replace(self, **changes):
        return _LoopModel(with_values(self.hopper, changes), self.state, self.grid, self.rtol, self.atol)

    def value(self, name):
        return float(value_of(self.hopper, name))

    def vector(self, state):
        """A lift-off's state vector on this grid."""
        _, _, u, _ = _map_for(self.hopper, None, None, state, self.rtol, self.atol, self.grid, 1)
        return u

    def section_map(self, states, *, steps=1):
        states = np.atleast_2d(np.asarray(states, float))
        out = np.full(states.shape, np.nan)
        status = np.full(states.shape[0], OK, np.int8)
        for i, u in enumerate(states):
            nxt = _stepped(self.map, u, int(steps))
            if nxt is None:
                status[i] = StepStatus.NOT_RUN
            else:
                out[i] = nxt
        return SectionMap(out, status, np.where(status == OK, steps, 0))

    def observables(self, u):
        x, y, v = self.map.state(u).apex(self.hopper.gravity)
        return {"apex_height": (float(y), {"units": "m", "long_name": "apex height after the lift-off"}),
                "speed": (float(v), {"units": "m/s", "long_name": "apex speed"}),
                "energy": (float(self.hopper.energy(y, v)), {"units": "J", "long_name": "apex energy"})}


@register("continue_gait", HopperGait)
def _continue_hopper(gait, model, parameter, stop, *, step=0.05, max_points=200,
                     switch_period_doubling=True, turn_folds=None, multipliers=None):
    """:func:`leglab.continue_gait` of a controlled hopper's gait: the generic continuation on
    the closed loop's whole state (:class:`_LoopModel`); ``model`` is the gait's own hopper
    (or None)."""
    from ..stability.continuation import Bifurcation, _section_family, follow_family
    from ..stability.gaits import Gait

    if model is not None and model is not gait.hopper and model != gait.hopper:
        raise ValueError("model must be the gait's own hopper (gait.hopper) or None; got another "
                         f"model: {model!r}")
    if not gait.converged:
        raise ValueError(f"gait must be a converged HopperGait; got {gait!r}")
    if parameter not in HOPPER_PARAMETERS:
        raise ValueError(f"parameter must be one of {', '.join(map(repr, HOPPER_PARAMETERS))}; "
                         f"got {parameter!r}")
    if turn_folds is not None and not isinstance(turn_folds, (bool, np.bool_)):
        raise ValueError(f"turn_folds must be True, False or None; got {turn_folds!r}")
    count = max(len(gait.multipliers), 1) if multipliers is None else multipliers
    loop = _LoopModel(gait.hopper, gait.state, None, gait.rtol, gait.atol)
    x = loop.vector(gait.state)
    start_gait = Gait(loop, gait.apex_height, gait.speed, gait.period, gait.multipliers,
                      np.zeros(gait.multipliers.size, bool), gait.multiplier_error, gait.residual, 0,
                      "converged", coordinates=x)
    fam, start, stop, held, attrs = _section_family(start_gait, loop, parameter, stop, count)
    q = gait.hopper.parameters[parameter]
    attrs = {"units": q.unit, "long_name": q.description}
    branch = follow_family(fam, start_gait, start, stop, held, attrs, step=step,
                           max_points=max_points, switch_period_doubling=switch_period_doubling,
                           turn_folds=turn_folds is None or bool(turn_folds))
    bifurcations = tuple(Bifurcation(b.kind, b.parameter, b.value, _hopper_gait_at(b.gait, count) or b.gait)
                         for b in branch.bifurcations)
    points = branch.points
    points.attrs["folds"] = [b.value for b in bifurcations if b.kind == "fold"]
    points.attrs["crossings"] = [b.value for b in bifurcations]
    points.attrs["model"] = repr(gait.hopper)
    return type(branch)(points, bifurcations)


def _hopper_gait_at(gait, multipliers):
    """A bifurcation's gait of the loop model as the hopper's :class:`HopperGait` (Newton on the
    plain step map from its state confirms it); None where it does not converge."""
    loop = gait.model
    try:
        g = find_hopper_gait(loop.hopper, start=loop.map.state(gait.coordinates), period=gait.period,
                             max_iterations=3, multipliers=multipliers, rtol=loop.rtol, atol=loop.atol,
                             _grid=loop.grid)
    except ValueError:
        return None
    return g if g.converged else None


def continue_hopper_gait(gait: HopperGait, parameter: str, stop: float, *, step: float = 0.05,
                         max_points: int = 200, turn_folds: bool = True, **options):
    """Follow a hopper gait along one parameter: :func:`leglab.continue_gait` of the gait
    (pseudo-arclength on the closed loop's whole state, through folds unless ``turn_folds``
    is False; folds, period doublings and Neimark-Sacker points located; the period-2 branch
    at a period doubling).

    ``parameter`` is one of ``HOPPER_PARAMETERS``: the hopper's ``angle_of_attack`` (rad),
    ``rotational_stiffness``, ``rotational_damping``, ``swing_fraction``,
    ``touchdown_length``, ``retraction``, ``leg_mass``, or the PID's ``kp``, ``ki``, ``kd``
    and ``setpoint`` (J: the gait's energy, where ``ki`` is not 0).  Returns the
    :class:`leglab.Branch`; its points also carry the attributes ``folds`` and
    ``crossings`` (the parameter values of the folds, and of every located bifurcation: where
    a multiplier crosses the unit circle).
    """
    from ..stability.continuation import continue_gait

    return continue_gait(gait, gait.hopper, parameter, stop, step=step, max_points=max_points,
                         turn_folds=turn_folds, **options)
