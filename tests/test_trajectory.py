"""Trajectories: closed-form flight, events on the interpolant, energy along the path."""

import math

import numpy as np
import pytest

import leglab
from reference import reference_for

G = 9.81


@pytest.fixture(scope="module")
def cheetah_traj():
    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1, preload=0.02)
    runner = leglab.SpringMass(leg, 0.5, math.radians(70))
    return runner, leglab.simulate(runner, 0.1531, 1.545, steps=3)


def test_flight_samples_follow_closed_form(cheetah_traj):
    runner, tr = cheetah_traj
    first = (tr.phase == 0) & (tr.step == 0) & (tr.time < tr.time[tr.phase == 1][0])
    t = tr.time[first]
    np.testing.assert_allclose(tr.y[first], 0.1531 - 0.5 * G * t**2, atol=1e-14)
    np.testing.assert_allclose(tr.x[first], 1.545 * t, atol=1e-14)


def test_event_residuals(cheetah_traj):
    runner, tr = cheetah_traj
    for k in range(3):
        s = tr.stance(k)
        assert abs(s.leg_length[0] - runner.touchdown_length) < 1e-14   # touchdown
        assert abs(s.leg_length[-1] - runner.liftoff_length) < 1e-13    # lift-off on the interpolant
        assert np.all(s.leg_length[1:-1] < runner.liftoff_length)


def test_energy_along_trajectory(cheetah_traj):
    runner, tr = cheetah_traj
    stance = tr.phase == 1
    elastic = np.zeros_like(tr.time)
    elastic[stance] = runner.leg.potential_energy(np.minimum(tr.leg_length[stance], 0.16))
    energy = runner.mass * (0.5 * (tr.vx**2 + tr.vy**2) + G * tr.y) + elastic
    assert np.ptp(energy) / energy[0] < 1e-9


def test_stance_matches_reference_and_time_increases(cheetah_traj):
    runner, tr = cheetah_traj
    assert np.all(np.diff(tr.time) > 0)
    ref = reference_for(runner, 0.1531, 1.545)
    assert tr.stance(0).time[-1] == pytest.approx(ref["stance_time"], abs=1e-10)
    assert tr.statuses == (leglab.StepStatus.OK,) * 3


def test_to_xarray_and_plots(cheetah_traj):
    import matplotlib.pyplot as plt

    _, tr = cheetah_traj
    ds = tr.to_xarray()
    assert ds["force_y"].attrs["units"] == "N" and ds.sizes["time"] == tr.time.size
    fig = tr.plot()
    assert len(fig.axes) == 3
    s = tr.stance(0)
    vertical = fig.axes[0].lines[0]  # seed Fig. 2.14: vertical force over the first stance
    np.testing.assert_array_equal(vertical.get_ydata(), s.force_y)
    ax = tr.plot_path()
    flight, stance = ax.lines[:2]
    np.testing.assert_array_equal(flight.get_xdata(), tr.x)
    np.testing.assert_array_equal(flight.get_ydata(), tr.y)
    np.testing.assert_array_equal(np.isfinite(stance.get_ydata()), tr.phase == 1)
    plt.close("all")


def test_damped_trajectory_reports_the_force_it_integrated():
    """Forces recomputed from the sampled state by the damped law, written out here; and
    Newton's law: the sampled acceleration (finite differences of the dense output)
    equals that force over the mass."""
    k, d, m = 20e3, 300.0, 80.0
    runner = leglab.SpringMass(leglab.Damped(leglab.Telescopic(1.0, k), d), m, math.radians(68))
    s = leglab.simulate(runner, 1.0, 5.0, dt=1e-4).stance(0)
    foot_x = s.x[0] + math.cos(math.radians(68))
    rx, ry = s.x - foot_x, s.y
    L = np.hypot(rx, ry)
    rate = (rx * s.vx + ry * s.vy) / L
    force = k * (1.0 - L) - d * rate
    np.testing.assert_allclose(s.force_x, force * rx / L, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(s.force_y, force * ry / L, rtol=1e-12, atol=1e-9)
    assert force[-1] == pytest.approx(0.0, abs=1e-6)  # unilateral contact: it ends unloaded
    assert np.all(force[1:-1] > 0)
    inner = slice(1, -2)  # equal spacing (the last sample is the event)
    ax = (s.vx[2:-1] - s.vx[:-3]) / (s.time[2:-1] - s.time[:-3])
    np.testing.assert_allclose(ax, s.force_x[inner] / m, rtol=1e-5, atol=1e-3)


def test_fall_is_recorded():
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 500.0), 80.0, math.radians(68))
    tr = leglab.simulate(runner, 1.0, 1.0, steps=5)
    assert tr.statuses == (leglab.StepStatus.FELL_SLOWED,)
    assert abs(tr.y[-1]) < 1e-12  # ended on the ground event
