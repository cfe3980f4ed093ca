"""Animations of a runner: the body, the leg with its real geometry, the ground, the
ground-reaction force, time and step counter.  Written with matplotlib's animation writers:
Pillow for GIF, the ffmpeg binary of the ``imageio-ffmpeg`` wheel for MP4 (nothing is
downloaded at run time).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["animate", "frames_of"]


def leg_points(leg, hip, length, angle):
    """The leg's drawn joints, hip to foot, for a virtual leg of ``length`` at ``angle``
    (from the forward horizontal, the foot below): a list of (x, y) points, and the spring's
    two ends (or None)."""
    from .legs import Damped, Pantograph, TwoSegment

    if isinstance(leg, Damped):
        leg = leg.leg
    hx, hy = hip
    vx, vy = length * math.cos(angle), -length * math.sin(angle)  # hip -> foot
    foot = (hx + vx, hy + vy)
    if isinstance(leg, Pantograph):
        beta = float(leg.knee_angle(min(max(length, leg.min_length), leg.rest_length)))
        phi = math.asin(min(1.0, leg.h * math.sin(beta) / max(length, 1e-12)))
        ua = angle + phi
        u = (math.cos(ua), -math.sin(ua))
        l1 = l3 = 0.5 * leg.j
        k1 = (hx + l1 * u[0], hy + l1 * u[1])
        ankle = (foot[0] - l3 * u[0], foot[1] - l3 * u[1])
        s1 = (k1[0] - leg.i * u[0], k1[1] - leg.i * u[1])
        return [hip, k1, ankle, foot], (s1, ankle)
    if isinstance(leg, TwoSegment):
        l1, l2 = leg.thigh_length, leg.shank_length
        L = min(max(length, abs(l1 - l2) + 1e-9), l1 + l2 - 1e-12)
        # the knee ahead of the hip-foot line, by the law of cosines
        a = math.acos((l1 ** 2 + L ** 2 - l2 ** 2) / (2 * l1 * L))
        ka = angle - a
        knee = (hx + l1 * math.cos(ka), hy - l1 * math.sin(ka))
        return [hip, knee, foot], None
    return [hip, foot], (hip, foot)


#: the legs' colours wherever a quadruped is drawn
FRONT_COLOUR, HIND_COLOUR = "tab:red", "tab:blue"


def quadruped_pose(ax, trajectory, k, *, alpha=1.0, spring=True):
    """Draw the body and both legs of a quadruped's ``trajectory`` at sample ``k`` on ``ax``
    (the legs with their geometry: :func:`leg_points`); returns the artists drawn."""
    q = trajectory.model
    (fx, fz), (hx, hz) = trajectory.hips()
    artists = ax.plot([hx[k], fx[k]], [hz[k], fz[k]], "-", color="k", lw=3, alpha=alpha,
                      solid_capstyle="round", zorder=5)
    artists += ax.plot([trajectory.x[k]], [trajectory.z[k]], "o", color="k", ms=4, alpha=alpha, zorder=6)
    for end, hip, colour in (("front", (fx[k], fz[k]), FRONT_COLOUR), ("hind", (hx[k], hz[k]), HIND_COLOUR)):
        leg = getattr(q, f"{end}_leg")
        foot = getattr(trajectory, f"{end}_foot")[k]
        if np.isfinite(foot):  # standing: from the hip to its foot
            length = math.hypot(hip[0] - foot, hip[1])
            angle = math.atan2(hip[1], foot - hip[0])
        else:  # held at its touchdown length and its angle (retracting from the apex)
            length = getattr(q, f"{end}_touchdown_length")
            angle = trajectory.held_angle(end, k)
        pts, coil = leg_points(leg, hip, length, angle)
        artists += ax.plot([p[0] for p in pts], [p[1] for p in pts], "-o", color=colour, lw=1.5, ms=2,
                           alpha=alpha, zorder=4)
        if spring and coil is not None:
            artists += ax.plot(*_spring(*coil), "-", color="tab:orange", lw=0.8, alpha=alpha, zorder=4)
    return artists


def _spring(p, q, turns=6, width=0.06):
    """A zigzag between p and q (its middle half), as (xs, ys)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    n = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-12)
    s = np.linspace(0.25, 0.75, 2 * turns + 1)
    off = np.zeros_like(s)
    off[1:-1:2], off[2:-1:2] = 1.0, -1.0
    w = width * np.linalg.norm(d)
    pts = p + np.outer(s, d) + np.outer(off * w, n)
    pts = np.vstack([p, pts, q])
    return pts[:, 0], pts[:, 1]


def frames_of(source, *, fps: float = 30.0, speed: float = 1.0):
    """The animation's frames: dict of per-frame arrays (time, body, leg angle, length, force,
    step, phase), resampled from the source at ``fps`` frames per second of video."""
    if not callable(getattr(source, "_animation_samples", None)):
        raise ValueError(f"animate takes a leglab.Trajectory or a HopperRun; got {source!r}")
    data = source._animation_samples()
    t = data["t"]
    if t.size < 2:
        raise ValueError("the trajectory has fewer than two samples: nothing to animate")
    duration = (t[-1] - t[0]) / speed
    n = int(math.floor(duration * fps + 1e-9)) + 1
    times = t[0] + np.arange(n) * speed / fps
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 1)
    out = {"time": times}
    for key in ("x", "y", "length", "angle", "fx", "fy"):
        out[key] = np.interp(times, t, data[key])
    for key in ("step", "phase"):
        out[key] = data[key][idx]
    # the foot stays put in stance: interpolating x and the angle separately would let it slide
    stance = out["phase"] == 1
    return out | {"stance": stance, "duration": duration}


def animate(source, path, *, fps: float = 30.0, speed: float = 1.0, model=None,
            terrain=None, dpi: int = 80):
    """Write an animation of a runner to ``path`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    source : Trajectory, QuadrupedTrajectory or HopperRun
        From :func:`leglab.simulate` (the runner's or the quadruped's leg geometry is taken
        from it: a quadruped is drawn with its body and both legs) or
        :func:`leglab.control.hopper.run`.
    fps : float
        Frames per second of the video.
    speed : float
        Playback speed: 1 is real time, 0.25 four times slower.
    model : SpringMass or ControlledHopper, optional
        The runner, when the source does not carry it.

    Returns
    -------
    matplotlib.animation.FuncAnimation
        The animation (already written); ``anim.leglab_frames`` holds its frame data.
    """
    from matplotlib import animation
    import matplotlib.pyplot as plt

    path = Path(path)
    if path.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"path must end in .gif or .mp4; got {str(path)!r}")
    from ._validate import check_integer, check_positive

    check_positive("fps", fps, "frames/s", scalar=True)
    check_positive("speed", speed, "", scalar=True)
    check_integer("dpi", dpi, 1)
    if callable(getattr(source, "hips", None)):  # a QuadrupedTrajectory: the body and both legs
        return _animate_quadruped(source, path, fps=fps, speed=speed, dpi=dpi)
    frames = frames_of(source, fps=fps, speed=speed)
    runner = model if model is not None else source._animation_runner()
    leg = runner.leg if runner is not None else None
    terrain = terrain if terrain is not None else getattr(runner, "terrain", None)
    mass = runner.mass if runner is not None else 1.0
    L0 = leg.rest_length if leg is not None else float(np.max(frames["length"]))
    g = 9.81
    fig, ax = plt.subplots(figsize=(6, 4.2))
    fig.subplots_adjust(left=0.04, right=0.98, bottom=0.13, top=0.97)
    ax.set_aspect("equal")
    ax.set_ylim(-0.15 * L0, 2.0 * L0)
    ax.set_xlabel("x [m]")
    ax.set_yticks([])
    xs = np.linspace(frames["x"].min() - 2 * L0, frames["x"].max() + 2 * L0, 800)
    ground = terrain.height(xs) if terrain is not None else np.zeros_like(xs)
    ax.fill_between(xs, ground, -L0, color="0.85", zorder=0)
    ax.plot(xs, ground, color="0.3", lw=1)
    body = plt.Circle((0, 0), 0.08 * L0, color="tab:blue", zorder=5)
    ax.add_patch(body)
    (leg_line,) = ax.plot([], [], "-o", color="k", lw=2, ms=3, zorder=4)
    (spring_line,) = ax.plot([], [], "-", color="tab:orange", lw=1.2, zorder=4)
    arrow = ax.annotate("", xy=(0, 0), xytext=(0, 0),
                        arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.5), zorder=6)
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top", fontsize="small")
    scale = 0.4 * L0 / (mass * g)  # m per N: body weight is 0.4 L0 long

    def draw(k):
        hip = (frames["x"][k], frames["y"][k])
        pts, spring = leg_points(leg, hip, frames["length"][k], frames["angle"][k]) \
            if leg is not None else ([hip, hip], None)
        leg_line.set_data([p[0] for p in pts], [p[1] for p in pts])
        if spring is not None:
            spring_line.set_data(*_spring(*spring))
        body.center = hip
        foot = pts[-1]
        if frames["stance"][k]:
            arrow.xy = (foot[0] + scale * frames["fx"][k], foot[1] + scale * frames["fy"][k])
            arrow.set_position(foot)
            arrow.set_visible(True)
        else:
            arrow.set_visible(False)
        ax.set_xlim(hip[0] - 1.6 * L0, hip[0] + 1.6 * L0)
        label.set_text(f"t = {frames['time'][k]:.3f} s   step {int(frames['step'][k]) + 1}"
                       + (f"   ({speed:g}× real time)" if speed != 1 else ""))
        return leg_line, spring_line, body, arrow, label

    anim = animation.FuncAnimation(fig, draw, frames=len(frames["time"]), interval=1000 / fps,
                                   blit=False)
    _save(anim, path, fps, dpi)
    anim.leglab_frames = frames
    anim.leglab_draw = draw
    anim.leglab_artists = {"leg": leg_line, "spring": spring_line, "body": body, "force": arrow}
    plt.close(fig)
    return anim


def _save(anim, path, fps, dpi):
    """Write ``anim`` to ``path``: Pillow for GIF, the wheel's ffmpeg for MP4."""
    import matplotlib
    from matplotlib import animation

    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        import imageio_ffmpeg

        matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
        writer = animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    anim.save(path, writer=writer, dpi=dpi)


def _animate_quadruped(tr, path, *, fps, speed, dpi):
    """The quadruped's animation: its body and both legs (their geometry), the ground, the
    time, the section and the phase."""
    from matplotlib import animation
    import matplotlib.pyplot as plt

    if tr.time.size < 2:
        raise ValueError("the trajectory has fewer than two samples: nothing to animate")
    duration = (tr.time[-1] - tr.time[0]) / speed
    times = tr.time[0] + np.arange(int(math.floor(duration * fps + 1e-9)) + 1) * speed / fps
    index = np.clip(np.searchsorted(tr.time, times), 0, tr.time.size - 1)
    q = tr.model
    L = max(q.front_touchdown_length, q.hind_touchdown_length)
    span = q.front_distance + q.hind_distance + 2 * L
    fig, ax = plt.subplots(figsize=(6, 3.6))
    fig.subplots_adjust(left=0.04, right=0.98, bottom=0.15, top=0.97)
    ax.set_aspect("equal")
    ax.set_ylim(-0.1 * L, max(float(tr.z.max()) + q.front_distance + 0.2 * L, 1.6 * L))
    ax.set_xlabel("x [m]")
    ax.set_yticks([])
    xs = np.array([tr.x.min() - span, tr.x.max() + span])
    ax.fill_between(xs, 0.0, -L, color="0.85", zorder=0)
    ax.axhline(0.0, color="0.3", lw=1)
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top", fontsize="small")
    drawn = []

    def draw(j):
        for artist in drawn:
            artist.remove()
        k = int(index[j])
        drawn[:] = quadruped_pose(ax, tr, k)
        ax.set_xlim(tr.x[k] - 0.6 * span, tr.x[k] + 0.6 * span)
        label.set_text(f"t = {times[j]:.3f} s   section {int(tr.apex[k]) + 1}   "
                       f"{tr.phase_name(k)}   θ = {math.degrees(tr.pitch[k]):+.1f}°"
                       + (f"   ({speed:g}× real time)" if speed != 1 else ""))
        return drawn + [label]

    anim = animation.FuncAnimation(fig, draw, frames=times.size, interval=1000 / fps, blit=False)
    _save(anim, path, fps, dpi)
    anim.leglab_frames = {"time": times, "index": index, "duration": duration}
    anim.leglab_draw = draw
    plt.close(fig)
    return anim
