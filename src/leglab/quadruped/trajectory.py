"""The quadruped's motion over its strides, sampled: the body, both legs and their forces
(for figures, animations and the pitch amplitude of a gait)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import compile_notice
from .._validate import check_integer, check_positive, check_tolerances
from ..engine.status import StepStatus
from ..legs._laws import LEG_WIDTH, axial_force
from ..model import register
from . import _layout as Q
from .model import SECTION_ATOL, SECTION_RTOL, Quadruped

__all__ = ["QuadrupedTrajectory", "simulate_quadruped"]

#: the phases' names, by their codes
PHASES = {Q.FLIGHT: "flight", Q.HIND: "H", Q.FRONT: "F", Q.BOTH: "HF"}


@dataclass(frozen=True)
class QuadrupedTrajectory:
    """The sampled motion of a :class:`Quadruped` (SI units, radians; arrays of equal length).

    ``phase`` holds the phase's code at each sample (0 flight, 1 hind stance, 2 front, 3 both:
    :data:`PHASES`); ``front_foot`` / ``hind_foot`` the standing foot's x (NaN in the air);
    ``front_force`` / ``hind_force`` each leg's axial force (0 in the air); ``apex`` the
    section (apex) each sample follows, ``since_apex`` the time since it (the retraction's
    clock); ``status`` what ended the run (OK: it ran every section asked).
    """

    time: np.ndarray
    x: np.ndarray
    z: np.ndarray
    pitch: np.ndarray
    vx: np.ndarray
    vz: np.ndarray
    pitch_rate: np.ndarray
    phase: np.ndarray
    front_foot: np.ndarray
    hind_foot: np.ndarray
    front_length: np.ndarray
    hind_length: np.ndarray
    front_force: np.ndarray
    hind_force: np.ndarray
    apex: np.ndarray
    since_apex: np.ndarray
    sections: int
    status: StepStatus
    model: Quadruped

    def hips(self):
        """The hips' positions: ((front x, front z), (hind x, hind z)), arrays each."""
        q, c, s = self.model, np.cos(self.pitch), np.sin(self.pitch)
        return ((self.x + q.front_distance * c, self.z + q.front_distance * s),
                (self.x - q.hind_distance * c, self.z - q.hind_distance * s))

    def held_angle(self, end: str, k: int) -> float:
        """The angle (rad, from the ground) at which the ``end`` ("front" or "hind") leg is held
        in the air at sample ``k``: its touchdown angle, retracting from the apex."""
        q = self.model
        return getattr(q, f"{end}_angle") + getattr(q, f"{end}_retraction_speed") * float(self.since_apex[k])

    def phase_name(self, k: int) -> str:
        """The phase at sample ``k``: "flight", "H", "F" or "HF"."""
        return PHASES[int(self.phase[k])]

    @property
    def pitch_amplitude(self) -> float:
        """Half the pitch's range over the run (rad)."""
        return 0.5 * float(np.ptp(self.pitch)) if self.pitch.size else math.nan

    def to_xarray(self):
        """The trajectory as an :class:`xarray.Dataset` indexed by time."""
        import xarray as xr

        spec = {"x": ("m", "COM x"), "z": ("m", "COM height"), "pitch": ("rad", "body pitch θ, nose up"),
                "vx": ("m/s", "COM horizontal speed"), "vz": ("m/s", "COM vertical speed"),
                "pitch_rate": ("rad/s", "pitch rate ω"),
                "phase": ("1", "phase: 0 flight, 1 hind stance, 2 front stance, 3 both"),
                "front_foot": ("m", "standing front foot's x (NaN in the air)"),
                "hind_foot": ("m", "standing hind foot's x (NaN in the air)"),
                "front_length": ("m", "front leg's length"), "hind_length": ("m", "hind leg's length"),
                "front_force": ("N", "front leg's axial force"), "hind_force": ("N", "hind leg's axial force"),
                "apex": ("1", "the sections (apexes) passed"),
                "since_apex": ("s", "time since the last apex (the retraction's clock)")}
        data = {n: ("time", getattr(self, n), {"units": u, "long_name": d}) for n, (u, d) in spec.items()}
        return xr.Dataset(data, coords={"time": ("time", self.time, {"units": "s"})},
                          attrs={"model": repr(self.model), "status": self.status.name,
                                 "sections": self.sections})

    def plot(self, **kwargs):
        """The gait figure (:func:`leglab.plot.quadruped_stride`)."""
        from ..plot import quadruped_stride

        return quadruped_stride(self, **kwargs)

    def animate(self, path, **kwargs):
        """Write an animation (GIF or MP4, by suffix): :func:`leglab.animate`."""
        from ..animation import animate

        return animate(self, path, **kwargs)

    def __repr__(self):
        return (f"QuadrupedTrajectory: {self.sections} section(s), {self.status.name}, "
                f"{self.time.size} samples over {self.time[-1] if self.time.size else 0:.4g} s, "
                f"pitch amplitude {math.degrees(self.pitch_amplitude):.3g}°")


def simulate_quadruped(quadruped: Quadruped, apex_height, speed, steps: int = 1, *, pitch=0.0,
                       pitch_rate=0.0, dt: float | None = None, rtol: float = SECTION_RTOL,
                       atol: float = SECTION_ATOL) -> QuadrupedTrajectory:
    """Simulate ``steps`` sections (apex to apex) from an apex and sample the motion every
    ``dt`` (default sqrt(L0/g)/400) and at every event; the same compiled strides as
    :meth:`Quadruped.section_map`, so the trajectory ends where the section map says.

    Examples
    --------
    >>> import leglab
    >>> traj = leglab.simulate(leglab.scout_quadruped(), 0.366, 1.097, pitch=0.0, pitch_rate=-3.649)
    >>> traj.status.name, round(float(traj.z[-1]), 3)
    ('OK', 0.366)
    """
    from ._kernels import TRACE_WIDTH, traced
    from ..model import check_section_map

    q = quadruped
    check_integer("steps", steps, 1)
    start = np.array([apex_height, pitch, speed, pitch_rate], float)
    states, steps = check_section_map(q, start[None, :], steps)
    rtol, atol = check_tolerances(rtol, atol)
    L = max(q.front_touchdown_length, q.hind_touchdown_length)
    if dt is None:
        dt = math.sqrt(L / q.gravity) / 400
    dt = check_positive("dt", dt, "s", scalar=True)
    stance_cap = int(40.0 * math.sqrt(L / q.gravity) / dt) + 3
    capacity = steps * (Q.MAX_PHASES * 2 + 2 * stance_cap + 8)
    row, aux = q._row(), q._aux
    with compile_notice(traced, "the quadruped's traced strides"):
        trace, n, count, status = traced(row, aux, states[0], int(steps), float(rtol), float(atol),
                                         float(dt), int(capacity), int(stance_cap))
    tr = trace[:n]
    t, x, z, th, vx, vz, w, code, foot_f, foot_h, apex, clock = (tr[:, k] for k in range(TRACE_WIDTH))
    c, s = np.cos(th), np.sin(th)
    legs = {}
    for end, d, foot, slot in (("front", q.front_distance, foot_f, Q.LEG_F),
                               ("hind", -q.hind_distance, foot_h, Q.LEG_H)):
        standing = np.isfinite(foot)
        rx = x + d * c - np.where(standing, foot, 0.0)
        hz = z + d * s
        length = np.where(standing, np.hypot(rx, hz), getattr(q, f"{end}_touchdown_length"))
        rate = (rx * (vx - d * w * s) + hz * (vz + d * w * c)) / length
        force = np.zeros(n)
        if standing.any():
            force[standing] = axial_force(row[slot:slot + LEG_WIDTH], aux, length[standing], rate[standing])
        legs[end] = (length, force)
    return QuadrupedTrajectory(t, x, z, th, vx, vz, w, code.astype(np.int8), foot_f, foot_h,
                               legs["front"][0], legs["hind"][0], legs["front"][1], legs["hind"][1],
                               apex.astype(np.int64), clock, int(count), StepStatus(int(status)), q)


@register("simulate", Quadruped)
def _simulate(model, apex_height, speed, steps=1, *, dt=None, pitch=0.0, pitch_rate=0.0, **tolerances):
    return simulate_quadruped(model, apex_height, speed, steps, pitch=pitch, pitch_rate=pitch_rate,
                              dt=dt, **tolerances)
