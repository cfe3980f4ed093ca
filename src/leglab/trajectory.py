"""Full trajectories: time series of the COM, the leg and its force over several steps."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import compile_notice
from .engine import step as _k
from .engine._layout import LEG, OUT_APEX, OUT_SPEED, OUT_STANCE_TIME, OUT_TD_ANGLE, OUT_WIDTH
from .engine.stance import workspace
from .engine.status import StepStatus
from .legs._laws import axial_force
from .stepping import DEFAULT_ATOL, DEFAULT_RTOL, _check_tolerances, _prepare

__all__ = ["Trajectory", "simulate"]

FLIGHT = 0
STANCE = 1


@dataclass(frozen=True)
class Trajectory:
    """Sampled motion of a runner (SI units; arrays of equal length).

    ``phase`` is 0 in flight and 1 in stance; ``step`` numbers the steps from 0;
    ``statuses`` holds one :class:`StepStatus` per simulated step.
    """

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    leg_length: np.ndarray
    force_x: np.ndarray
    force_y: np.ndarray
    phase: np.ndarray
    step: np.ndarray
    statuses: tuple[StepStatus, ...]
    attrs: dict
    model: object = None  # the runner simulated (for its leg's geometry in animations)

    def _animation_runner(self):
        """The runner drawn (:func:`leglab.animate`): its leg's geometry, its mass."""
        return self.model

    def _animation_samples(self) -> dict:
        """Per-sample body, leg angle and length, ground force, step and phase for
        :func:`leglab.animate`: the foot where it landed in stance, the leg at its angle of
        attack in flight (retracting from the apex on)."""
        t, x, y = self.time, self.x, self.y
        length = self.leg_length
        stance = self.phase == 1
        foot_x = np.full(t.size, np.nan)
        angle = np.empty(t.size)
        alpha0 = self.model.angle_of_attack if self.model is not None else math.radians(68)
        omega = self.model.retraction_speed if self.model is not None else 0.0
        # stance: the foot stays where it landed, x + sqrt(L² - y²) at the first stance sample
        starts = np.flatnonzero(stance & ~np.r_[False, stance[:-1]])
        for s in starts:
            e = s
            while e < t.size and stance[e] and self.step[e] == self.step[s]:
                e += 1
            foot_x[s:e] = x[s] + math.sqrt(max(length[s] ** 2 - y[s] ** 2, 0.0))
        angle[stance] = np.arctan2(y[stance], foot_x[stance] - x[stance])
        # flight: the leg at its angle of attack, retracting from the apex on
        flight = ~stance
        apex_time = np.zeros(t.size)
        for k in np.unique(self.step):
            on = self.step == k
            top = np.flatnonzero(on & flight)
            if top.size:
                apex_time[on] = t[top[np.argmin(np.abs(self.vy[top]))]]
        angle[flight] = alpha0 + omega * np.maximum(t[flight] - apex_time[flight], 0.0)
        return dict(t=t, x=x, y=y, length=length, angle=angle, fx=self.force_x, fy=self.force_y,
                    step=self.step, phase=self.phase)

    def __repr__(self):
        from . import _repr as R

        steps = len(self.statuses)
        return R.block(
            f"Trajectory: {steps} step{'s' if steps != 1 else ''} ({', '.join(s.name for s in self.statuses[:6])}"
            f"{', ...' if steps > 6 else ''}), {self.time.size} samples over {R.number(self.time[-1] if self.time.size else 0, 's')}",
            [f"x  {R.values(self.x, 'm')}", f"y  {R.values(self.y, 'm')}",
             f"vx {R.values(self.vx, 'm/s')}", f"leg_length {R.values(self.leg_length, 'm')}",
             "(.to_xarray(), .plot(), .animate())"])

    def to_xarray(self):
        """The trajectory as an :class:`xarray.Dataset` indexed by time."""
        import xarray as xr

        spec = {
            "x": ("m", "horizontal COM position"), "y": ("m", "COM height"),
            "vx": ("m/s", "horizontal COM speed"), "vy": ("m/s", "vertical COM speed"),
            "leg_length": ("m", "virtual-leg length (rest length in flight)"),
            "force_x": ("N", "horizontal ground reaction force (the integrated leg force, "
                        "damping included)"),
            "force_y": ("N", "vertical ground reaction force"),
            "phase": ("", "0 flight, 1 stance"), "step": ("", "step index"),
        }
        data = {name: ("time", getattr(self, name), {"units": u, "long_name": ln})
                for name, (u, ln) in spec.items()}
        attrs = dict(self.attrs)
        attrs["statuses"] = ",".join(s.name for s in self.statuses)
        return xr.Dataset(data, coords={"time": ("time", self.time, {"units": "s"})}, attrs=attrs)

    def stance(self, index: int = 0) -> Trajectory:
        """The samples of stance number ``index`` only, time from touchdown."""
        mask = (self.phase == STANCE) & (self.step == index)
        if not mask.any():
            raise ValueError(f"index must name a completed stance in 0..{int(self.step.max())}; got {index}")
        t0 = self.time[mask][0]
        fields = {name: getattr(self, name)[mask] for name in
                  ("x", "y", "vx", "vy", "leg_length", "force_x", "force_y", "phase", "step")}
        return Trajectory(time=self.time[mask] - t0, statuses=self.statuses, attrs=self.attrs,
                          model=self.model, **fields)

    def plot(self, **kwargs):
        """Seed Fig. 2.14: vertical force, horizontal force and leg length over the first stance."""
        from .plot import stance_forces

        return stance_forces([self.stance(0)], **kwargs)

    def animate(self, path, **kwargs):
        """Write an animation (GIF or MP4, by suffix) of the run: :func:`leglab.animate`."""
        from .animation import animate

        return animate(self, path, **kwargs)

    def plot_path(self, ax=None):
        """COM path in the sagittal plane, stance highlighted."""
        from .plot import com_path

        return com_path(self, ax=ax)


def simulate(model, apex_height, speed, steps: int = 1, *, dt: float | None = None,
             rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL, **start) -> Trajectory:
    """Simulate ``steps`` steps from an apex and sample the motion every ``dt``.

    Flight samples come from the closed form, stance samples from the
    integrator's dense output; touchdown and lift-off are always sampled.

    Parameters
    ----------
    model : SpringMass, or a model that registers its own simulation
        (:class:`leglab.Quadruped`: a :class:`~leglab.quadruped.trajectory.QuadrupedTrajectory`,
        its other apex coordinates as keywords, ``pitch=`` and ``pitch_rate=``)
    apex_height, speed : float
        Start apex (m, m/s).
    steps : int
        Number of steps; the simulation stops early at a fall.
    dt : float, optional
        Sampling interval (s); default ``sqrt(L0/g)/400``.

    Examples
    --------
    >>> import numpy as np, leglab
    >>> runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> traj = leglab.simulate(runner, 1.0, 5.0, steps=2)
    >>> traj.statuses
    (<StepStatus.OK: 0>, <StepStatus.OK: 0>)
    """
    from .model import implementation

    own = implementation("simulate", model)
    if own is not None:
        tolerances = {k: v for k, v in (("rtol", rtol), ("atol", atol))
                      if v != {"rtol": DEFAULT_RTOL, "atol": DEFAULT_ATOL}[k]}  # (else the model's)
        return own(model, apex_height, speed, steps, dt=dt, **tolerances, **start)
    if start:
        raise ValueError(f"simulate takes no {', '.join(sorted(start))} for a {type(model).__name__} "
                         "(its start is the apex height and speed)")
    _check_tolerances(rtol, atol)
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be an integer >= 1; got {steps!r}")
    from ._validate import check_positive

    for name, value, unit in (("apex_height", apex_height, "m"), ("speed", speed, "m/s")):
        check_positive(name, value, unit, scalar=True)
    rows, aux, y0, v0, _, scalar = _prepare(model, apex_height, speed)
    if not scalar:
        raise ValueError("simulate takes one SpringMass and a scalar start state")
    row = rows[0]
    g, L0 = model.gravity, model.leg.rest_length
    if dt is None:
        dt = math.sqrt(L0 / g) / 400
    dt = check_positive("dt", dt, "s", scalar=True)
    cap = int(_k.STANCE_TIME_LIMIT * math.sqrt(L0 / g) / dt) + 3
    buf_t = np.empty(cap)
    buf_y = np.empty((cap, 4))
    out = np.empty(OUT_WIDTH)
    ws = workspace()

    chunks: list[dict] = []
    statuses: list[StepStatus] = []
    t_start, x_apex, y, v = 0.0, 0.0, float(y0[0]), float(v0[0])

    def flight(t0, x0, z0, vx, vz, duration, index, *, first, last):
        # touchdown and lift-off samples belong to the stance, apexes to one flight only,
        # so that time increases strictly
        n = max(int(duration / dt), 1)
        tt = np.linspace(0.0, duration, n + 1)[slice(0 if first else 1, None if last else -1)]
        chunks.append(dict(time=t0 + tt, x=x0 + vx * tt, y=z0 + vz * tt - 0.5 * g * tt**2,
                           vx=np.full_like(tt, vx), vy=vz - g * tt, leg_length=np.full_like(tt, L0),
                           force_x=np.zeros_like(tt), force_y=np.zeros_like(tt),
                           phase=np.full(tt.shape, FLIGHT), step=np.full(tt.shape, index)))

    for index in range(steps):
        with compile_notice(_k.step_kernel, "single steps"):
            status, n = _k.step_kernel(row, aux, y, v, rtol, atol, out, dt, buf_t, buf_y, ws)
        status = StepStatus(status)
        statuses.append(status)
        if status in (StepStatus.APEX_BELOW_TOUCHDOWN, StepStatus.LEG_PAST_VERTICAL):
            break
        alpha = out[OUT_TD_ANGLE]
        y_td = model.touchdown_length * math.sin(alpha)
        t_down = math.sqrt(2 * (y - y_td) / g)
        flight(t_start, x_apex, y, v, 0.0, t_down, index, first=index == 0, last=False)
        foot = x_apex + v * t_down + model.touchdown_length * math.cos(alpha)
        s = buf_y[:n].copy()  # the buffer is reused by the next step
        length = np.hypot(s[:, 0], s[:, 1])
        force = axial_force(row[LEG:], aux, length, (s[:, 0] * s[:, 2] + s[:, 1] * s[:, 3]) / length)
        t_td = t_start + t_down
        chunks.append(dict(time=t_td + buf_t[:n], x=foot + s[:, 0], y=s[:, 1], vx=s[:, 2], vy=s[:, 3],
                           leg_length=length, force_x=force * s[:, 0] / length,
                           force_y=force * s[:, 1] / length, phase=np.full(n, STANCE),
                           step=np.full(n, index)))
        if status is not StepStatus.OK:
            break
        lo = s[-1]
        t_lo = t_td + out[OUT_STANCE_TIME]
        flight(t_lo, foot + lo[0], lo[1], lo[2], lo[3], lo[3] / g, index, first=False, last=True)
        t_start = t_lo + lo[3] / g
        x_apex = foot + lo[0] + lo[2] * lo[3] / g
        y, v = out[OUT_APEX], out[OUT_SPEED]

    fields = {k: np.concatenate([c[k] for c in chunks]) if chunks else np.empty(0)
              for k in ("time", "x", "y", "vx", "vy", "leg_length", "force_x", "force_y", "phase", "step")}
    attrs = {"leglab_model": repr(model), "apex_height": float(y0[0]), "speed": float(v0[0])}
    return Trajectory(statuses=tuple(statuses), attrs=attrs, model=model, **fields)
