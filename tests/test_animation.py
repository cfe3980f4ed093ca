"""Animations: frame count and duration of the written files, and the drawn leg where the
trajectory puts it (read back from the figure's artists)."""

import math

import numpy as np
import pytest
from PIL import Image

import leglab

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
PANTO = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
CHEETAH = leglab.SpringMass(PANTO, 0.5, math.radians(65))


def test_gif_frames_duration_and_foot(tmp_path):
    traj = leglab.simulate(SLIP, 1.0, 5.0, steps=2)
    anim = traj.animate(tmp_path / "slip.gif", fps=20)
    duration = traj.time[-1] - traj.time[0]
    expected = int(math.floor(duration * 20)) + 1
    with Image.open(tmp_path / "slip.gif") as gif:
        assert gif.n_frames == expected
        total = 0
        for k in range(gif.n_frames):
            gif.seek(k)
            total += gif.info["duration"]
    assert total / 1000 == pytest.approx(expected / 20, abs=0.02 * expected / 20 + 0.01)
    frames = anim.leglab_frames
    stance = np.flatnonzero(frames["stance"])
    assert stance.size > 2
    for k in stance[[0, stance.size // 2, -1]]:
        anim.leglab_draw(k)
        xs, ys = anim.leglab_artists["leg"].get_data()
        t = frames["time"][k]
        # the foot from the trajectory itself: the leg runs along the ground force
        x, y, L = (np.interp(t, traj.time, v) for v in (traj.x, traj.y, traj.leg_length))
        fx, fy = (np.interp(t, traj.time, v) for v in (traj.force_x, traj.force_y))
        f = math.hypot(fx, fy)
        assert xs[-1] == pytest.approx(x - L * fx / f, abs=2e-3)
        assert ys[-1] == pytest.approx(y - L * fy / f, abs=2e-3)
        assert abs(ys[-1]) < 2e-3  # on the ground


def test_pantograph_drawn_with_its_segments(tmp_path):
    traj = leglab.simulate(CHEETAH, 0.1473, 1.581, steps=1)
    anim = leglab.animate(traj, tmp_path / "cheetah.gif", speed=0.5)
    frames = anim.leglab_frames
    for k in (0, int(np.flatnonzero(frames["stance"])[2])):
        anim.leglab_draw(k)
        xs, ys = anim.leglab_artists["leg"].get_data()
        pts = np.column_stack([xs, ys])
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        np.testing.assert_allclose(seg, [PANTO.j / 2, PANTO.h, PANTO.j / 2], rtol=1e-9)
        assert np.linalg.norm(pts[-1] - pts[0]) == pytest.approx(frames["length"][k], rel=1e-9)


def test_mp4_from_a_hopper_run(tmp_path):
    import imageio_ffmpeg

    from leglab.control import studies
    from leglab.control.hopper import run

    result = run(studies.closest_seed_hopper(), *studies.START, steps=2)
    anim = result.animate(tmp_path / "hopper.mp4", fps=25)
    n, _ = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "hopper.mp4"))
    assert n == len(anim.leglab_frames["time"])


def test_bad_input(tmp_path):
    traj = leglab.simulate(SLIP, 1.0, 5.0)
    with pytest.raises(ValueError, match="path must end in .gif or .mp4"):
        leglab.animate(traj, tmp_path / "a.avi")
    with pytest.raises(ValueError, match="speed must be > 0; got 0"):
        leglab.animate(traj, tmp_path / "a.gif", speed=0)
    with pytest.raises(ValueError, match="animate takes a leglab.Trajectory or a HopperRun"):
        leglab.animate("run", tmp_path / "a.gif")
