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
import warnings
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_finite, check_interval, check_positive
from ..model import register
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
        from scipy.sparse.linalg import LinearOperator

        def matvec(v):
            v = np.ravel(v)
            nv = float(np.linalg.norm(v))
            if nv == 0.0:
                return np.zeros_like(v)
            plus, minus = self(u + (h / nv) * v), self(u - (h / nv) * v)
            if plus is None and minus is None:
                raise _Fell
            if plus is None or minus is None:  # (one-sided next to a fall)
                return (plus - base if minus is None else base - minus) * (nv / h)
            return (plus - minus) * (nv / (2 * h))

        return LinearOperator((u.size, u.size), matvec=matvec, dtype=float)


class _Fell(Exception):
    """The hopper falls where the step map was evaluated."""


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
    """Newton-Krylov on P(u) - u: (u, residual, iterations, status).

    First SciPy's ``newton_krylov`` (GMRES inside, its line search), which converges from
    most guesses; where it does not (its line search, finding no decrease, takes the full step,
    which may land where the hopper falls), :func:`_damped_newton` from the same guess.
    """
    from scipy.optimize import NoConvergence, newton_krylov

    first = step_map.residual(u)
    if first is None:
        return u, math.inf, 0, "fell"
    tol = RESIDUAL_TOL * rtol
    r0 = float(np.max(np.abs(first)))
    if r0 < tol:
        return u, r0, 0, "converged"
    counter = {"n": 0}

    def count(x, f):
        counter["n"] += 1

    try:
        x = newton_krylov(lambda v: _or_fall(step_map.residual(v), v.size), u, f_tol=tol, maxiter=max_iterations, rdiff=1e-7, method="gmres",
                          inner_maxiter=100, callback=count)
    except NoConvergence as e:
        x = np.asarray(e.args[0], float)
    except ValueError:  # (a Krylov solve that returned nothing)
        x = None
    last = None if x is None else step_map.residual(x)
    if last is not None and float(np.max(np.abs(last))) < NOISE_TOL * rtol:
        return x, float(np.max(np.abs(last))), counter["n"], "converged"
    return _damped_newton(step_map, u, max_iterations, rtol)


def _damped_newton(step_map, u, max_iterations, rtol):
    """Newton-Krylov on P(u) - u with a halving step: (u, residual, iterations, status).

    The linear solves are SciPy's (``scipy.optimize.KrylovJacobian``: GMRES on differences of
    the map along each Krylov direction, which are smooth where single coordinates of the
    replayed table are not); the step is halved until the residual's norm falls (at most 14
    times), and a trial step from which the hopper falls counts as no decrease.
    """
    from scipy.optimize import KrylovJacobian

    residual = step_map.residual
    F = residual(u)
    if F is None:
        return u, math.inf, 0, "fell"
    tol = RESIDUAL_TOL * rtol
    for it in range(max_iterations + 1):
        r = float(np.max(np.abs(F)))
        if r < tol:
            return u, r, it, "converged"
        if it == max_iterations:
            break
        J = KrylovJacobian(rdiff=1e-7, method="gmres", inner_maxiter=100)
        J.setup(u, F, lambda v: _or_fall(residual(v), v.size))
        try:
            delta = -J.solve(F, tol=0.1 * float(np.linalg.norm(F)))
        except (ValueError, np.linalg.LinAlgError):
            break
        norm = float(np.linalg.norm(F))
        lam = 1.0
        while lam > 1e-4:
            trial = u + lam * delta
            Ft = residual(trial)
            if Ft is not None and float(np.linalg.norm(Ft)) < (1 - 1e-4 * lam) * norm:
                break
            lam *= 0.5
        else:
            break
        u, F = trial, Ft
    r = float(np.max(np.abs(F)))
    return u, r, it, "converged" if r < NOISE_TOL * rtol else "not_converged"


def _or_fall(F, size):
    """A residual for the Krylov differences: where a perturbed state falls, a large one (the
    direction's products are then meaningless, and the line search backs off)."""
    return np.full(size, FALL_RESIDUAL) if F is None else F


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


@register("continue_gait", HopperGait)
def _continue_hopper(gait, model, parameter, stop, *, step=0.05, max_points=200, turn_folds=None):
    """:func:`leglab.continue_gait` of a controlled hopper's gait: :func:`continue_hopper_gait`
    (``model`` is the gait's own hopper; another one is refused)."""
    if model is not None and model is not gait.hopper and model != gait.hopper:
        raise ValueError("model must be the gait's own hopper (gait.hopper) or None; got another "
                         f"model: {model!r}")
    return continue_hopper_gait(gait, parameter, stop, step=step, max_points=max_points,
                                turn_folds=bool(turn_folds))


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
    """The ``k`` largest multipliers (ARPACK on the difference operator), largest first."""
    from scipy.sparse.linalg import ArpackNoConvergence, eigs

    base = step_map(u)
    k = min(k, u.size - 2)
    try:
        lam = eigs(step_map.operator(u, base, h), k=k, which="LM", tol=1e-8, maxiter=50 * u.size,
                   v0=np.ones(u.size), return_eigenvectors=False)
    except ArpackNoConvergence as e:
        lam = e.eigenvalues
    lam = np.asarray(lam, complex)
    return lam[np.lexsort((-lam.imag, -np.abs(lam)))]


def _gait(hopper, step_map, u, residual, iterations, status, k, rtol, atol):
    error = math.nan
    multipliers = np.zeros(0, complex)
    if status == "converged":
        try:
            multipliers = _leading(step_map, u, k, DIFFERENCE_STEP)
            other = _leading(step_map, u, k, 2 * DIFFERENCE_STEP)  # (the error estimate)
            if multipliers.size and other.size:
                error = float(max(np.min(np.abs(other - m)) for m in multipliers[:max(1, k // 2)]))
        except _Fell:
            status = "fell"
    if status == "converged":
        state = step_map.state(u)
        x, y, v = state.apex(hopper.gravity)
        energy = float(hopper.energy(y, v))
    else:
        multipliers, state, y, v, energy = np.zeros(0, complex), None, math.nan, math.nan, math.nan
    return HopperGait(hopper, state, float(y), float(v), energy, step_map.period, multipliers,
                      step_map.names, error, float(residual), int(iterations), status, rtol, atol)


class _ArcMap:
    """The pseudo-arclength corrector's equations on ``w = (u, μ~)``: the step map's
    ``P(u; μ) - u`` at ``μ = origin + scale · μ~`` and ``t · (w - predicted) = 0`` (``t`` the
    branch's unit secant), so that Newton's method follows the branch through a fold, where
    ``μ`` alone cannot parametrise it."""

    def __init__(self, gait, parameter, origin, scale):
        self.hopper, self.parameter, self.origin, self.scale = gait.hopper, parameter, origin, scale
        self.state, self.period, self.rtol, self.atol = gait.state, gait.period, gait.rtol, gait.atol
        _, step_map, _, _ = _map_for(gait.hopper, None, None, gait.state, gait.rtol, gait.atol,
                                     None, gait.period)
        self.grid = step_map.grid  # one table grid for every μ: the states are comparable
        self.tangent = self.predicted = None
        self._maps = {}

    def value(self, m):
        return self.origin + self.scale * float(m)

    def step_map(self, m):
        """The step map at ``μ~ = m`` (None where the hopper is not valid there)."""
        if m not in self._maps:
            if len(self._maps) > 8:
                self._maps.clear()
            try:
                hopper = with_values(self.hopper, {self.parameter: self.value(m)})
                _, sm, _, _ = _map_for(hopper, None, None, self.state, self.rtol, self.atol,
                                       self.grid, self.period)
            except ValueError:
                sm = None
            self._maps[m] = sm
        return self._maps[m]

    def point(self, gait):
        """A gait's ``w`` (its state on this map's grid)."""
        _, _, u, _ = _map_for(gait.hopper, None, None, gait.state, self.rtol, self.atol, self.grid,
                              self.period)
        return np.append(u, (float(value_of(gait.hopper, self.parameter)) - self.origin) / self.scale)

    def gait(self, w, multipliers):
        """The gait at a converged ``w``, with its multipliers (None where Newton on the
        plain step map at that ``μ`` does not confirm it)."""
        sm = self.step_map(float(w[-1]))
        try:
            g = find_hopper_gait(sm.hopper, start=sm.state(w[:-1]), period=self.period,
                                 max_iterations=3, multipliers=multipliers, rtol=self.rtol,
                                 atol=self.atol, _grid=self.grid)
        except ValueError:
            return None
        return g if g.converged else None

    def residual(self, w):
        sm = self.step_map(float(w[-1]))
        r = None if sm is None else sm.residual(w[:-1])
        return None if r is None else np.append(r, self.tangent @ (w - self.predicted))


def _fold_at(values, arc):
    """Where the parameter turns between points (a fold): the vertex of the parabola through
    the three points around each turn, in arclength."""
    folds = []
    for i in range(1, len(values) - 1):
        d0, d1 = values[i] - values[i - 1], values[i + 1] - values[i]
        if d0 * d1 < 0:
            s, v = arc[i - 1:i + 2], values[i - 1:i + 2]
            a, b, c = np.polyfit(s, v, 2)
            folds.append(float(c - b * b / (4 * a)) if a != 0 else float(v[1]))
    return folds


#: a continued point may lie off the line through the last two by at most this fraction of
#: the distance it moved (plus BRANCH_SLACK in scaled units): farther, it is another gait
BRANCH_TOLERANCE = 0.5
BRANCH_SLACK = 1e-6


def _on_branch(found, value, gait):
    """Whether ``gait`` at ``value`` continues the branch ``found`` (secant check on the apex
    in units of L0 and sqrt(g L0)): Newton from the last gait may land on a neighbouring one,
    near a fold above all, and the step is then halved instead."""
    if len(found) < 2:
        return True
    (v0, g0), (v1, g1) = found[-2], found[-1]
    h = gait.hopper
    scale = np.array([h.leg.rest_length, math.sqrt(h.gravity * h.leg.rest_length)])
    a0 = np.array([g0.apex_height, g0.speed]) / scale
    a1 = np.array([g1.apex_height, g1.speed]) / scale
    a = np.array([gait.apex_height, gait.speed]) / scale
    predicted = a1 + (a1 - a0) * (value - v1) / (v1 - v0)
    moved = np.linalg.norm(a1 - a0) * abs((value - v1) / (v1 - v0))
    return bool(np.linalg.norm(a - predicted) <= BRANCH_TOLERANCE * moved + BRANCH_SLACK)


#: the arclength corrector's point must lie within about 25° of the secant's direction from
#: the last point: a larger turn (around a fold in one step, or onto another branch) halves
#: the step instead
ARC_COSINE = 0.9


def _along_arc(found, parameter, start, stop, first, max_points, min_step, max_iterations, ws):
    """Pseudo-arclength continuation from the last two points of ``found`` (appended to it):
    a secant predictor and Newton-Krylov on :class:`_ArcMap`'s equations, the arclength
    halved after a failure or a turn from the secant of more than ``ARC_COSINE``, and grown
    by 1.5 after a success (up to 4 times the first).
    Returns how the branch ends: ``"reached"`` (the gait at ``stop`` itself), ``"returned"``
    (back past the start value, after a fold), ``"ended"`` (the arclength fell below
    ``min_step`` of the first) or ``"max_points"``.  Each point's ``w`` is appended to
    ``ws`` (for the folds' arclength)."""
    arc = _ArcMap(found[-1][1], parameter, start, abs(stop - start))
    w0, w1 = arc.point(found[-2][1]), arc.point(found[-1][1])
    ws += [w0, w1]
    ds = float(np.linalg.norm(w1 - w0))
    ds_first = ds
    k = max(len(found[-1][1].multipliers), 1)
    while len(found) < max_points:
        t = (w1 - w0) / np.linalg.norm(w1 - w0)
        arc.tangent, arc.predicted = t, w1 + ds * t
        w, _, _, status = _newton(arc, arc.predicted.copy(), max_iterations, arc.rtol)
        g = None
        if status == "converged" and (w - w1) @ t >= ARC_COSINE * np.linalg.norm(w - w1):
            g = arc.gait(w, k)  # (a point that turns off the secant by more is refused)
        value = arc.value(w[-1]) if g is not None else math.nan
        if g is not None and (value - stop) * first >= 0:  # past the stop: the gait there
            last = found[-1][1]
            try:
                g = find_hopper_gait(with_values(last.hopper, {parameter: stop}), start=last.state,
                                     period=last.period, max_iterations=max_iterations,
                                     multipliers=k, rtol=last.rtol, atol=last.atol)
            except ValueError:
                g = None
            if g is not None and g.converged:
                found.append((stop, g))
                ws.append(arc.point(g))
                return "reached"
            g = None
        if g is None:
            ds /= 2
            if ds < min_step * ds_first:
                return "ended"
            continue
        if (value - start) * first < 0:
            return "returned"
        found.append((value, g))
        ws.append(w)
        w0, w1 = w1, w
        ds = min(ds * 1.5, 4 * ds_first)
    return "max_points"


def continue_hopper_gait(gait: HopperGait, parameter: str, stop: float, *, step: float = 0.05,
                         max_points: int = 200, min_step: float = 1e-3, max_iterations: int = 15,
                         turn_folds: bool = False):
    """Follow a hopper gait along one parameter, from the gait's value to ``stop``.

    Natural-parameter continuation: each point's Newton starts from the last gait's state;
    where it fails, or lands off the branch (farther from the secant through the last two
    points than half the distance moved: another gait), the step is halved, and the branch
    ends where the step falls below ``min_step`` of the first (the gait ceases to exist,
    folds back or the hopper falls).
    Where the largest multiplier crosses the unit circle the crossing is located by linear
    interpolation of ``|λ|max - 1`` between the two points around it.

    Parameters
    ----------
    gait : HopperGait
        A converged gait (:func:`leglab.find_gait` of a ``ControlledHopper``).
    parameter : str
        One of ``HOPPER_PARAMETERS``: the hopper's ``angle_of_attack`` (rad),
        ``rotational_stiffness``, ``rotational_damping``, ``swing_fraction``,
        ``touchdown_length``, ``retraction``, ``leg_mass``, or the PID's ``kp``, ``ki``, ``kd``
        and ``setpoint`` (J: the gait's energy, where ``ki`` is not 0).
    stop : float
        The value to continue to (SI units, radians).
    step : float
        First step, as a fraction of ``|stop - start|`` (grown by 1.5 after each success, up
        to that, and halved after each failure).
    max_points : int
        Points on the branch at most.
    min_step : float
        The branch ends where the step falls below this fraction of the first.
    turn_folds : bool
        Follow the branch through folds: after its first two points, pseudo-arclength
        continuation (a secant predictor in the state and the parameter, Newton-Krylov on
        the step map with the arclength condition), so that the branch turns where the
        parameter reaches an extreme and goes on, on the other gait (Keller's method; e.g.
        Kuznetsov, *Elements of Applied Bifurcation Theory*, §10.2).  The branch then also
        ends where it comes back past its start value (``end="returned"``).

    Returns
    -------
    xarray.Dataset
        Along ``point``: the parameter, ``apex_height``, ``speed``, ``energy``,
        ``spectral_radius``, ``stable``, ``residual``; attributes ``parameter``, ``end``
        (``"reached"``, ``"ended"``, ``"max_points"``, ``"returned"`` or ``"interrupted"``),
        ``crossings`` (parameter values where the spectral radius crosses 1) and ``folds``
        (where the parameter turns, with ``turn_folds``: the vertex of the parabola through
        the three points around the turn).  Stopped with Ctrl-C, it returns what it has.
    """
    import xarray as xr

    if not isinstance(gait, HopperGait) or not gait.converged:
        raise ValueError(f"gait must be a converged HopperGait; got {gait!r}")
    if parameter not in HOPPER_PARAMETERS:
        raise ValueError(f"parameter must be one of {', '.join(map(repr, HOPPER_PARAMETERS))}; "
                         f"got {parameter!r}")
    stop = float(check_finite("stop", stop))
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) or max_points < 2:
        raise ValueError(f"max_points must be an integer >= 2; got {max_points!r}")
    if not isinstance(turn_folds, (bool, np.bool_)):
        raise ValueError(f"turn_folds must be True or False; got {turn_folds!r}")
    step = float(check_finite("step", step))
    if not 0 < step <= 1:
        raise ValueError(f"step must be in (0, 1] (a fraction of |stop - start|); got {step:.6g}")
    start = float(value_of(gait.hopper, parameter))
    with_values(gait.hopper, {parameter: stop})  # (a stop outside the valid range is refused now)
    first = step * (stop - start)
    if first == 0.0:
        raise ValueError(f"stop equals the gait's {parameter} ({start:g})")
    found = [(start, gait)]
    value, step, end = start, first, "reached"
    ws = []  # with turn_folds: each point's (state, parameter), for the folds' arclength
    try:
        while (stop - value) * first > 1e-12 * abs(first) and len(found) < max_points:
            if turn_folds and len(found) >= 2:
                end = _along_arc(found, parameter, start, stop, first, max_points, min_step,
                                 max_iterations, ws)
                value = found[-1][0]
                break
            trial = value + step if (stop - value - step) * first > 0 else stop
            try:
                hopper = with_values(found[-1][1].hopper, {parameter: trial})
                last = found[-1][1]
                g = find_hopper_gait(hopper, start=last.state, period=last.period,
                                     max_iterations=max_iterations,
                                     multipliers=max(len(last.multipliers), 1), rtol=last.rtol,
                                     atol=last.atol)
            except ValueError:
                g = None
            if g is not None and g.converged and _on_branch(found, trial, g):
                found.append((trial, g))
                value = trial
                step = min(abs(step) * 1.5, abs(first)) * np.sign(first)
            else:
                step /= 2
                if abs(step) < min_step * abs(first):
                    end = "ended"
                    break
        if end == "reached" and (stop - value) * first > 1e-12 * abs(first):
            end = "max_points"
    except KeyboardInterrupt:
        from .._warnings import InterruptedSweepWarning

        end = "interrupted"
        warnings.warn(f"continuation interrupted after {len(found)} points: returning the branch so far",
                      InterruptedSweepWarning, stacklevel=2)
    values = np.array([v for v, _ in found])
    rho = np.array([g.spectral_radius for _, g in found])
    folds = []
    if len(ws) == len(found) >= 3:
        length = np.r_[0.0, np.cumsum([np.linalg.norm(b - a) for a, b in zip(ws, ws[1:])])]
        folds = _fold_at(values, length)
    crossings = [float(values[i] + (values[i + 1] - values[i]) * (1 - rho[i]) / (rho[i + 1] - rho[i]))
                 for i in range(len(found) - 1) if (rho[i] - 1) * (rho[i + 1] - 1) < 0]
    data = {"apex_height": ("point", [g.apex_height for _, g in found], {"units": "m"}),
            "speed": ("point", [g.speed for _, g in found], {"units": "m/s"}),
            "energy": ("point", [g.energy for _, g in found], {"units": "J"}),
            "spectral_radius": ("point", rho),
            "stable": ("point", [g.stable for _, g in found]),
            "residual": ("point", [g.residual for _, g in found])}
    return xr.Dataset(data, coords={"point": np.arange(len(found)), parameter: ("point", values)},
                      attrs={"parameter": parameter, "end": end, "crossings": crossings,
                             "folds": folds,
                             "model": repr(gait.hopper)})
