"""The controlled hopper: passive limit, energy balance, energy control, terrain, studies."""

import math

import numpy as np
import pytest

import leglab
from leglab.control import FixedLiftoff, PID, ControlledHopper, Terrain, closest_seed_hopper, run, seed_hopper
from leglab.control import studies

LEG = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)


def test_passive_configuration_reproduces_the_passive_runner():
    """Leg placed exactly at α0 (ideal, instantaneous swing), no hip torque in stance, no
    retraction, L_lo = L_td = L0, no controller: the same apexes as leglab.step."""
    hopper = ControlledHopper(LEG, math.radians(65), touchdown_length=0.16, retraction=0.0, swing_fraction=1e-9,
                              stance_motor="off", ideal_swing=True, controller=None)
    result = run(hopper, 0.16, 1.5, steps=8)
    passive = leglab.SpringMass(LEG, 0.5, math.radians(65))
    y, v = 0.16, 1.5
    for k in range(8):
        assert result.steps.apex_height.values[k] == pytest.approx(y, abs=1e-9)
        assert result.steps.speed.values[k] == pytest.approx(v, abs=1e-9)
        r = leglab.step(passive, y, v)
        y, v = r.apex_height, r.speed
        assert result.steps.stance_time.values[k] == pytest.approx(r.stance_time, abs=1e-9)


def test_the_hoppers_passive_runner_is_the_checked_spring_mass_made_once():
    """The passive runner a hopper predicts with is the SpringMass of its leg, mass, angle,
    touchdown length and gravity, field for field, though made without its checks, and made
    once per hopper (a hopper made from it by replace() makes its own)."""
    hopper = closest_seed_hopper(touchdown_length=0.15, gravity=9.7)
    runner = hopper.passive()
    assert runner == leglab.SpringMass(hopper.leg, hopper.mass, hopper.angle_of_attack,
                                       touchdown_length=0.15, gravity=9.7)
    assert runner is hopper.passive()
    other = hopper.replace(angle_of_attack=math.radians(70))
    assert other.passive().angle_of_attack == math.radians(70)
    assert hopper.passive().angle_of_attack == hopper.angle_of_attack


READINGS = [(motor, damper) for motor in ("replay", "sweep", "model", "off")
            for damper in ("relative", "leg")]


@pytest.mark.parametrize("motor, damper", READINGS)
def test_energy_balance_closes(motor, damper):
    """Change of apex energy = hip work in stance + elastic energy at touchdown - at lift-off,
    for every reading of the stance motor and the damper."""
    hopper = closest_seed_hopper(stance_motor=motor, damper=damper)
    result = run(hopper, 0.155, 1.0, steps=12)
    s, tr = result.steps, result.trajectory
    assert s.sizes["step"] >= 4
    for k in range(s.sizes["step"] - 1):
        stance = tr.where((tr.phase == 1) & (tr.step == k), drop=True)
        l_td, l_lo = float(stance.leg_length[0]), float(stance.leg_length[-1])
        assert l_lo == pytest.approx(float(s.liftoff_length[k]), abs=1e-12)
        elastic = float(LEG.potential_energy(l_td) - LEG.potential_energy(min(l_lo, 0.16)))
        change = float(s.energy[k + 1] - s.energy[k])
        assert change == pytest.approx(float(s.hip_work[k]) + elastic, abs=1e-9)


@pytest.mark.parametrize("offset", [-0.02, 0.02])
def test_pid_brings_energy_to_its_set_point_from_above_and_below(offset):
    """With the hip passive in stance (the configuration where lift-off length is the only
    energy input), the seed's PID gains bring the apex energy to the set point."""
    start = (0.155, 1.0)
    e0 = float(ControlledHopper(LEG, math.radians(74)).energy(*start))
    target = e0 + offset
    hopper = ControlledHopper(LEG, math.radians(74), controller=PID(setpoint=target), ideal_swing=True,
                              stance_motor="off")
    result = run(hopper, *start, steps=40)
    assert result.survived
    energy = result.steps.energy.values
    assert abs(energy[-1] - target) < 2.5e-3
    assert abs(energy[-1] - target) < 0.2 * abs(energy[0] - target)


def test_replay_motor_does_no_net_work_in_steady_state():
    """The closest reading of the seed: once the gait repeats, the motor replays the leg's own
    stance, so the hip does no net work (≤ 1e-6 J) and its forces stay far below the leg's
    (≤ 3 %, seed Fig. 3.7), with the energy held."""
    result = run(closest_seed_hopper(), 0.155, 1.0, steps=200)
    assert result.survived
    s, tr = result.steps, result.trajectory
    assert abs(float(s.hip_work[-1])) <= 1e-6
    last = tr.where((tr.phase == 1) & (tr.step == s.sizes["step"] - 1), drop=True)
    hip = np.abs(last.spring_force + last.damper_force)
    assert float(hip.max()) <= 0.03 * float(np.abs(last.leg_force).max())
    assert float(np.ptp(s.energy.values[-50:])) <= 5e-3  # the seed's claim: energy held to 5 mJ


def test_first_stance_replays_the_passive_runner():
    """The first stance replays the passive runner's own stance: no hip torque, no work."""
    result = run(closest_seed_hopper(), 0.155, 1.0, steps=1)
    assert abs(float(result.steps.hip_work[0])) <= 1e-9


def test_seed_table_values_do_not_run():
    """Seed Table 3.3 unchanged (70°, k_rot 1, 2.15 % preload): every reading falls within a
    few steps (docs/hopper.md)."""
    for motor, damper in READINGS:
        result = run(seed_hopper(stance_motor=motor, damper=damper), 0.155, 1.0, steps=30)
        assert not result.survived and result.steps.sizes["step"] <= 6


def test_compression_limit_is_a_fall_of_its_own():
    hopper = closest_seed_hopper(min_length=0.15, controller=None)  # (little compression allowed)
    result = run(hopper, 0.155, 1.0, steps=3)
    assert result.status is leglab.StepStatus.OVERCOMPRESSED
    assert "compression limit" in result.status.message


def test_step_study_runs_through_the_step_down():
    """Seed Table 3.3 terrain: -1.5 cm at x = 5 m, +1.5 cm at x = 10 m.  The closest reading
    passes the step down and falls at the step up (docs/hopper.md)."""
    result = studies.step_study()
    x = result.steps.apex_x.values
    assert x[-1] >= 10.0 - 0.5
    assert result.status is leglab.StepStatus.LIFTOFF_DOWNWARD


def test_terrain_under_the_foot():
    ground = Terrain.steps([1.0], [0.02], edge=1e-3)
    assert float(ground.height(0.5)) == 0.0 and float(ground.height(2.0)) == pytest.approx(0.02)
    assert float(ground.height(1.0005)) == pytest.approx(0.01)
    profile = Terrain([0.0, 1.0, 2.0], [0.0, 0.1, 0.0])
    assert float(profile.height(1.5)) == pytest.approx(0.05)


def test_equal_profiles_are_equal_terrains_and_hoppers():
    """Terrains compare by their knots (they compared by identity: two flat grounds, and so two
    hoppers made alike, or a hopper and its pickled copy, were unequal)."""
    import pickle

    assert Terrain.steps([1.0], [0.02]) == Terrain.steps([1.0], [0.02])
    assert hash(Terrain.flat()) == hash(Terrain.flat())
    assert Terrain.steps([1.0], [0.02]) != Terrain.steps([1.0], [0.03])
    assert Terrain.flat() != Terrain([0.0, 1.0], [0.0, 0.0])
    assert closest_seed_hopper() == closest_seed_hopper()
    hopper = closest_seed_hopper(terrain=Terrain.steps([0.5], [-0.01]))
    assert pickle.loads(pickle.dumps(hopper)) == hopper
    assert hopper != closest_seed_hopper()


def test_sensing_error_matches_seed_fig_3_6():
    """Seed §3.4.2: +3 % error on β gives about 1.07 N (10.8 %) leg-force error near β = 122°."""
    beta, err, rel = studies.sensing_error_curve()
    k = int(np.argmax(err))
    assert beta[k] == pytest.approx(122.0, abs=1.0)
    assert err[k] == pytest.approx(1.07, abs=0.02)
    assert rel[k] == pytest.approx(0.108, abs=0.002)


def test_results_and_figures(tmp_path):
    import matplotlib.pyplot as plt

    import leglab.plot as lp

    result = run(closest_seed_hopper(), 0.155, 1.0, steps=4)
    leglab.save(result.steps, tmp_path / "steps.nc")
    assert leglab.load(tmp_path / "steps.nc").identical(result.steps)
    tr, steps = result.trajectory, result.steps
    # Fig. 3.4: the COM's path with the apexes on it, then energy, speed and apex height by step
    path, apexes = lp.hopper_overview(result).axes[0].lines
    np.testing.assert_array_equal(path.get_ydata(), tr.y.values)
    np.testing.assert_array_equal(apexes.get_xdata(), steps.apex_x.values)
    np.testing.assert_allclose(np.interp(steps.apex_x.values, tr.x.values, tr.y.values),
                               steps.apex_height.values, atol=2e-4)  # (the apexes lie on the path)
    for ax, name in zip(plt.gcf().axes[1:], ("energy", "speed", "apex_height")):
        np.testing.assert_array_equal(ax.lines[0].get_ydata(), steps[name].values)
    # Fig. 3.3: one flight's commanded length and the motor's and the leg's angles, in degrees
    flight = tr.where((tr.phase == 0) & (tr.step == 1), drop=True)
    length, angles = lp.swing_commands(result, step=1).axes
    assert length.lines[0].get_xdata()[0] == 0.0
    np.testing.assert_array_equal(length.lines[0].get_ydata(), 1e3 * flight.leg_length.values)
    np.testing.assert_array_equal(angles.lines[1].get_ydata(), np.degrees(flight.leg_angle.values))
    # Fig. 3.7: one stance's forces
    stance = tr.where((tr.phase == 1) & (tr.step == 1), drop=True)
    (ax,) = lp.hopper_stance_forces(result, step=1).axes
    for line, name in zip(ax.lines, ("leg_force", "spring_force", "damper_force")):
        np.testing.assert_array_equal(line.get_ydata(), stance[name].values)
    assert stance.leg_force.values.max() > 1.0  # (a stance that pushes)
    plt.close("all")


@pytest.mark.parametrize("make, match", [
    (lambda: PID(lower=0.95, upper=0.9), r"lower and upper must satisfy 0 < lower < upper <= 1"),
    (lambda: ControlledHopper(LEG, 1.2, swing_fraction=0.0), r"swing_fraction must be in \(0, 1\]; got 0\.0"),
    (lambda: ControlledHopper(LEG, 1.2, touchdown_length=0.2), r"touchdown_length must be in \(0, 0\.16\] m; got 0\.2"),
    (lambda: ControlledHopper(LEG, 70.0), r"angle_of_attack must be in \(0, 1\.5708\) rad; got 70\.0 \(degrees\?"),
    (lambda: Terrain([0.0, 1.0, 1.0], [0.0, 0.0, 0.1]), r"must be a function of x: x must be strictly increasing"),
    (lambda: ControlledHopper(LEG, 1.2, terrain=Terrain.steps([1.0], [0.2])), r"terrain steps must be lower than the leg"),
    (lambda: ControlledHopper(LEG, 1.2, predictor="oracle"), r"predictor must be one of 'last', 'model'; got 'oracle'"),
    (lambda: ControlledHopper(LEG, 1.2, damper="series"), r"damper must be one of 'relative', 'leg'; got 'series'"),
    (lambda: ControlledHopper(LEG, 1.2, stance_motor="hold"),
     r"stance_motor must be one of 'replay', 'sweep', 'model', 'off'; got 'hold'"),
    (lambda: ControlledHopper(LEG, 1.2, min_length=0.16), r"min_length must be in \[0, 0\.1536\) m"),
    (lambda: ControlledHopper(LEG, 1.2, controller=object()), r"controller must have reset\(\) and liftoff_length\(\)"),
    (lambda: run(seed_hopper(), 0.1, 1.0), r"apex_height must be >= the touchdown height"),
    (lambda: run(seed_hopper(), 0.155, 1.0, dt=1e-8),
     r"dt must be in \[1\.2771e-06, inf\) s; got 1e-08 \(sqrt\(L0/g\)/1e5: a stance sampled finer"),
    (lambda: run(seed_hopper(controller=FixedLiftoff(0.2)), 0.155, 1.0), r"liftoff_length must be in \(0, 0\.16\] m; got 0\.2"),
])
def test_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("motor, damper", READINGS)
def test_matches_independent_scipy_implementation(motor, damper):
    """The full controlled model (swing dynamics, hip torque in stance, PID) against the
    same equations written with solve_ivp in tests/reference_hopper.py, for every reading
    (its replayed stances from SciPy's dense output)."""
    from reference_hopper import scipy_hopper

    hopper = closest_seed_hopper(stance_motor=motor, damper=damper)
    ours = run(hopper, 0.155, 1.0, steps=4, dt=1.0).steps.apex_height.values
    ref = scipy_hopper(hopper, 0.155, 1.0, 4)
    np.testing.assert_allclose(ours, ref, atol=5e-9)


CLOSED_LOOP_CASES = [(f"{m}/{d}", closest_seed_hopper(stance_motor=m, damper=d), {}) for m, d in READINGS] + [
    ("model predictor", closest_seed_hopper(predictor="model"), {}),
    ("sensing error", closest_seed_hopper(), {"sensing_error": 0.02, "seed": 3}),
    ("steps", closest_seed_hopper(terrain=Terrain.steps([2.0, 4.0], [-0.01, 0.005])), {"until_x": 5.0}),
    ("energy kick", closest_seed_hopper(), {"energy_kick": (10, -0.02)}),
    ("fixed lift-off", closest_seed_hopper(controller=FixedLiftoff()), {}),
    ("own set point", closest_seed_hopper(controller=PID(setpoint=1.0)), {}),
]


@pytest.mark.parametrize("name, hopper, options", CLOSED_LOOP_CASES, ids=[c[0] for c in CLOSED_LOOP_CASES])
def test_compiled_closed_loop_equals_the_python_loop(name, hopper, options):
    """The whole loop compiled (trajectory=False) and the Python step loop that calls the
    controller object give the same steps: apexes to 1e-12 m (measured: bit for bit)."""
    python = run(hopper, 0.155, 1.0, steps=40, **options)
    compiled = run(hopper, 0.155, 1.0, steps=40, trajectory=False, **options)
    assert compiled.status is python.status
    a, b = python.steps, compiled.steps
    assert a.sizes == b.sizes
    for name in ("apex_height", "speed", "energy", "liftoff_length", "hip_work", "stance_time"):
        np.testing.assert_allclose(b[name].values, a[name].values, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(b.status.values, a.status.values)


def test_batches_of_hoppers_equal_single_runs():
    """Different hoppers and starts in one batch on the threads: each run equals run()."""
    from leglab.control import run_batch

    hoppers = [closest_seed_hopper(angle_of_attack=math.radians(a), stance_motor=m)
               for a, m in ((73.0, "replay"), (74.0, "replay"), (74.5, "off"), (75.0, "sweep"))] * 10
    speeds = np.linspace(0.95, 1.05, len(hoppers))
    ds = run_batch(hoppers, 0.155, speeds, steps=25)
    assert ds.sizes == {"run": 40, "step": 25}
    for i in (0, 1, 2, 3, 17, 39):
        single = run(hoppers[i], 0.155, float(speeds[i]), steps=25, trajectory=False)
        n = single.steps.sizes["step"]
        np.testing.assert_array_equal(ds.apex_height.values[i, :n], single.steps.apex_height.values)
        assert int(ds.final_status[i]) == int(single.status)
        assert int(ds.steps[i]) == int((single.steps.status.values == 0).sum())
        assert np.all(ds.status.values[i, n:] == leglab.StepStatus.NOT_RUN)
    # at other tolerances the kernel's first prediction is a passive step of its own
    # (leglab.step's tolerances), not the first replayed stance
    ds = run_batch(hoppers[:4], 0.155, speeds[:4], steps=10, rtol=1e-9, atol=1e-11)
    for i in range(4):
        single = run(hoppers[i], 0.155, float(speeds[i]), steps=10, trajectory=False, rtol=1e-9, atol=1e-11)
        n = single.steps.sizes["step"]
        np.testing.assert_array_equal(ds.apex_height.values[i, :n], single.steps.apex_height.values)


def test_batch_refuses_a_python_controller_and_a_kick_too_large():
    from leglab.control import run_batch

    class Mine(PID):
        pass

    with pytest.raises(ValueError, match=r"run_batch runs the built-in controllers \(PID, FixedLiftoff\) only"):
        run_batch([closest_seed_hopper(controller=Mine())], 0.155, 1.0)
    with pytest.raises(ValueError, match="energy_kick removes more than the kinetic energy at step 2"):
        run(closest_seed_hopper(), 0.155, 1.0, steps=5, energy_kick=(2, -1.0), trajectory=False)


def test_a_flight_that_shrinks_to_nothing_is_a_fall_of_its_own():
    """A design found by the design search bounces on its leg after a 4 cm step down, each
    flight and stance about 0.7 of the last (a Zeno sequence: without an end it ran on in
    flights of 1e-100 s).  The run ends as NO_FLIGHT once a flight is under 1e-3
    sqrt(L_td/g), in the Python and the compiled loop alike."""
    pid = PID(kp=0.051499119186773905, ki=0.008521631453186273, kd=0.09738524965941907)
    hopper = closest_seed_hopper(angle_of_attack=1.3235772098207097, touchdown_length=0.14807697801589967,
                                 rotational_stiffness=1.8361213514581323,
                                 rotational_damping=0.010674459361471236,
                                 swing_fraction=0.7453665539622307, controller=pid,
                                 terrain=Terrain.steps([5.0], [-0.04]))
    python = run(hopper, 0.155, 1.0, steps=400, until_x=10.0)
    compiled = run(hopper, 0.155, 1.0, steps=400, until_x=10.0, trajectory=False)
    assert python.status is compiled.status is leglab.StepStatus.NO_FLIGHT
    s = python.steps
    flights = s.flight_time.values
    assert flights[-1] < 1e-3 * math.sqrt(hopper.touchdown_length / 9.81) < flights[-2]
    assert np.all(flights[-8:-1] < flights[-9:-2])  # shrinking step after step
    np.testing.assert_array_equal(s.apex_height.values, compiled.steps.apex_height.values)



def _flight_from_liftoff(hopper, z0, vz0, theta0, rate0, ts, sample_dt=0.0):
    """One flight of ``hopper`` from a lift-off (COM at x = 0 with speed 1 m/s, the leg's
    angle and rate, the swing over ``ts``) on the hopper's phase kernel: the workspace,
    the outcome and the touchdown time (and with ``sample_dt``, the record's times and
    states)."""
    from leglab.control import _kernels as k
    from leglab.control import _layout as H
    from leglab.control.hopper import _Simulation

    sim = _Simulation(hopper, 0.155, 1.0, 1, 0.0, None, 0.0, 1e-10, 1e-12)  # (its row and tables)
    p, aux = sim.p.copy(), sim.aux
    p[H.PHASE] = H.FLIGHT
    p[H.X0], p[H.Z0], p[H.VX0], p[H.VZ0] = 0.0, z0, 1.0, vz0
    p[H.T_SWING] = ts
    ws = k.workspace()
    buf_t, buf_y = np.empty(1000), np.empty((1000, 5))
    outcome, t_td, n = k.integrate_phase(p, aux, np.array([theta0, rate0, 0.0, 0.0, 0.0]), 1.0, 1e-10,
                                         1e-12, sample_dt, buf_t, buf_y, ws)
    if sample_dt:
        return ws, outcome, t_td, buf_t[:n], buf_y[:n]
    return ws, outcome, t_td


def _scipy_flight(hopper, z0, vz0, theta0, rate0, ts):
    """The same flight with solve_ivp at rtol 1e-13, the swing and the rest integrated as two
    pieces (no step crosses the kink): the touchdown time and leg angle, and the leg's angle
    and rate as a function of time."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    a0, g, l_td, l_ret = hopper.angle_of_attack, hopper.gravity, hopper.touchdown_length, hopper.retraction
    kr, dr, relative = hopper.rotational_stiffness, hopper.rotational_damping, hopper.damper == "relative"

    def length(t):
        return l_td - l_ret * math.sin(math.pi * t / ts) if t <= ts else l_td

    def rhs(swing):
        def f(t, s):
            angle, rate = (a0 + (math.pi - 2 * a0) * (1 - t / ts), -(math.pi - 2 * a0) / ts) if swing else (a0, 0.0)
            moment = kr * (angle - s[0]) + dr * ((rate if relative else 0.0) - s[1])
            return [s[1], moment / (hopper.leg_mass * length(t) ** 2 / 3)]
        return f

    swing = solve_ivp(rhs(True), (0.0, ts), [theta0, rate0], method="DOP853", rtol=1e-13, atol=1e-15,
                      dense_output=True)
    rest = solve_ivp(rhs(False), (ts, 1.0), swing.y[:, -1], method="DOP853", rtol=1e-13, atol=1e-15,
                     dense_output=True)

    def leg(t):
        return swing.sol(t) if t <= ts else rest.sol(t)

    def angle(t):
        return leg(t)[0]

    def clearance(t):
        return z0 + vz0 * t - 0.5 * g * t * t - length(t) * math.sin(angle(t))

    grid = np.linspace(0.005, 1.0, 4001)
    first = np.flatnonzero(np.diff(np.sign([clearance(t) for t in grid])) < 0)[0]
    t_td = brentq(clearance, grid[first], grid[first + 1], xtol=1e-16)
    return t_td, angle(t_td), leg


LIFTOFFS = [(0.14, 0.45, 1.86, 5.2, 0.057), (0.14, 0.5, 1.86, 5.2, 0.057), (0.15, 0.5, 1.9, 3.0, 0.05)]


@pytest.mark.parametrize("damper", ["relative", "leg"])
@pytest.mark.parametrize("liftoff", LIFTOFFS)
def test_the_swing_is_its_taylor_series(damper, liftoff):
    """The swing's equation is linear in the leg, with the inertia m_leg L(t)²/3 and the motor's
    angle in closed form: it is taken by its Taylor series, step by step, and the rest of the
    flight in closed form.  The flight's touchdown matches SciPy integrating the swing and the
    rest as two pieces at rtol 1e-13 to 2e-14 s and 1e-13 rad (measured: at most 1e-15 s and
    1e-14 rad; the Runge–Kutta swing at rtol 1e-10 was within 1.2e-13 s), and every
    sample of the record (every 1 ms from the start, the touchdown's last) to 1e-12 rad and
    1e-10 rad/s.  The series takes at most 12 steps (8 here), none rejected."""
    from leglab.engine import driver

    hopper = closest_seed_hopper(damper=damper)
    ws, outcome, t_td, times, states = _flight_from_liftoff(hopper, *liftoff, sample_dt=1e-3)
    t_ref, angle_ref, leg = _scipy_flight(hopper, *liftoff)
    assert outcome == 0  # touchdown
    assert abs(t_td - t_ref) < 2e-14
    assert abs(ws.y_end[0] - angle_ref) < 1e-13
    assert ws.scalars[driver.S_N_STEPS] <= 12
    assert ws.scalars[driver.S_N_REJECTED] == 0
    assert times[-1] == t_td and times.size == int(t_td / 1e-3) + 2
    expected = np.array([leg(t) for t in times]).T
    np.testing.assert_allclose(states[:, 0], expected[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(states[:, 1], expected[1], rtol=0, atol=1e-10)


def test_a_swing_whose_series_overflows_is_a_failed_step():
    """A leg of 1e-300 kg on its hip spring: the swing's coefficients overflow at once (to
    infinity, then NaN), and the series has no step.  The flight ends as a failed step (the
    driver's rule for a step size that underflows) at its start, instead of going on with NaN."""
    from leglab.control import _kernels as k
    from leglab.control import _layout as H
    from leglab.control.hopper import _Simulation

    hopper = closest_seed_hopper()
    sim = _Simulation(hopper, 0.155, 1.0, 1, 0.0, None, 0.0, 1e-10, 1e-12)
    p, aux = sim.p.copy(), sim.aux
    p[H.PHASE] = H.FLIGHT
    p[H.X0], p[H.Z0], p[H.VX0], p[H.VZ0] = 0.0, 0.14, 1.0, 0.45
    p[H.T_SWING] = 0.057
    p[H.LEG_MASS] = 1e-300
    ws = k.workspace()
    outcome, t_end, _ = k.integrate_phase(p, aux, np.array([1.86, 5.2, 0.0, 0.0, 0.0]), 1.0, 1e-10, 1e-12,
                                          0.0, np.empty(1), np.empty((1, 5)), ws)
    assert outcome == k.STEP_FAILED
    assert t_end == 0.0


#: the leg's damping against its critical damping 2 sqrt(k_rot I) after the swing: under,
#: just under (C and S from their series for most of the flight, the circular form after),
#: critical (the series throughout) and over (the hyperbolic form)
DAMPINGS = [0.4, 0.999, 1.0, 3.0]


@pytest.mark.parametrize("damper", ["relative", "leg"])
@pytest.mark.parametrize("ratio", DAMPINGS)
def test_the_flight_after_the_swing_is_the_damped_oscillator_in_closed_form(ratio, damper):
    """Past the swing the motor holds α0 and the leg has its touchdown length: the leg is a
    damped oscillator with constant coefficients, taken in closed form.  A flight with no
    swing, its leg started off α0 and moving, matches SciPy integrating ``I θ'' = k_rot (α0 - θ)
    - d_rot θ'`` at rtol 1e-13: the touchdown to 1e-13 s, the leg's angle there to 1e-12 rad,
    and every sample of the record to 1e-12 rad and 1e-10 rad/s (the samples every 1 ms from
    the start, the touchdown's last)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    from leglab.control import _kernels as k
    from leglab.control import _layout as H
    from leglab.control.hopper import _Simulation
    from leglab.engine import driver

    base = closest_seed_hopper(damper=damper)
    inertia = base.leg_mass * base.touchdown_length ** 2 / 3
    hopper = base.replace(rotational_damping=ratio * 2 * math.sqrt(base.rotational_stiffness * inertia))
    a0, g, l_td = hopper.angle_of_attack, hopper.gravity, hopper.touchdown_length
    kr, dr = hopper.rotational_stiffness, hopper.rotational_damping
    z0, vz0, theta0, rate0 = 0.2, 0.3, a0 + 0.15, -4.0
    sim = _Simulation(hopper, 0.155, 1.0, 1, 0.0, None, 0.0, 1e-10, 1e-12)
    p, aux = sim.p.copy(), sim.aux
    p[H.PHASE] = H.FLIGHT
    p[H.X0], p[H.Z0], p[H.VX0], p[H.VZ0] = 0.0, z0, 1.0, vz0
    p[H.T_SWING] = 0.0
    ws, buf_t, buf_y = k.workspace(), np.empty(1000), np.empty((1000, 4))
    ws.scalars[driver.S_N_STEPS] = 99.0  # (a previous phase's count)
    outcome, t_td, n = k.integrate_phase(p, aux, np.array([theta0, rate0, 0.0, 0.0, 0.0]), 1.0, 1e-10,
                                         1e-12, 1e-3, buf_t, buf_y, ws)

    ref = solve_ivp(lambda t, s: [s[1], (kr * (a0 - s[0]) - dr * s[1]) / inertia], (0.0, 1.0),
                    [theta0, rate0], method="DOP853", rtol=1e-13, atol=1e-15, dense_output=True)

    def clearance(t):
        return z0 + vz0 * t - 0.5 * g * t * t - l_td * math.sin(ref.sol(t)[0])

    grid = np.linspace(0.0, 1.0, 4001)
    first = np.flatnonzero(np.diff(np.sign([clearance(t) for t in grid])) < 0)[0]
    t_ref = brentq(clearance, grid[first], grid[first + 1], xtol=1e-16)
    assert outcome == k.TOUCHDOWN
    assert ws.scalars[driver.S_N_STEPS] == 0  # (no integrator step at all)
    assert abs(t_td - t_ref) < 1e-13
    assert abs(ws.y_end[0] - ref.sol(t_ref)[0]) < 1e-12
    assert n == int(t_td / 1e-3) + 2 and buf_t[n - 1] == t_td
    np.testing.assert_array_equal(buf_t[:n - 1], np.arange(n - 1) * 1e-3)
    expected = ref.sol(buf_t[:n])
    np.testing.assert_allclose(buf_y[:n, 0], expected[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(buf_y[:n, 1], expected[1], rtol=0, atol=1e-10)


def test_a_leg_held_up_lets_the_com_reach_the_ground_first():
    """The flight's other event, in the closed form: a leg pointing up (θ = -1 rad) on a hip
    spring too weak to bring it down in time leaves the COM to fall on the ground, at the
    ballistic time sqrt(2 z0/g) (from rest), a fall (GROUND) and not a touchdown."""
    from leglab.control import _kernels as k
    from leglab.control import _layout as H
    from leglab.control.hopper import _Simulation

    hopper = closest_seed_hopper(rotational_stiffness=1e-6, rotational_damping=0.0)
    sim = _Simulation(hopper, 0.155, 1.0, 1, 0.0, None, 0.0, 1e-10, 1e-12)
    p, aux = sim.p.copy(), sim.aux
    p[H.PHASE] = H.FLIGHT
    p[H.X0], p[H.Z0], p[H.VX0], p[H.VZ0] = 0.0, 0.2, 1.0, 0.0
    p[H.T_SWING] = 0.0
    ws = k.workspace()
    outcome, t_end, _ = k.integrate_phase(p, aux, np.array([-1.0, 0.0, 0.0, 0.0, 0.0]), 1.0, 1e-10, 1e-12,
                                          0.0, np.empty(1), np.empty((1, 4)), ws)
    assert outcome == k.GROUND
    assert t_end == pytest.approx(math.sqrt(2 * 0.2 / 9.81), rel=1e-14)


@pytest.mark.parametrize("stride", [1, 7, 60])
def test_the_replay_tables_angles_are_each_samples_atan2(stride):
    """The stance motor's table takes a sample's leg angle from the rotation since an anchor
    sample (a short arctangent series) rather than atan2: every angle equals atan2(z, -x)
    to 2 ulp, at the table's own spacing (the series throughout), every 7th sample (the
    series near the anchors, atan2 farther off) and every 60th (a rotation past the series'
    limit: atan2); the rates are (z vx - x vz) / r², the samples' COMs follow, and the
    lift-off's sample ends the table."""
    from leglab.control import _layout as H
    from leglab.control._loop import SERIES_LIMIT, set_replay
    from leglab.control.hopper import _Simulation

    sim = _Simulation(closest_seed_hopper(), 0.155, 1.0, 1, 0.0, None, 0.0, 1e-10, 1e-12)
    n0 = int(sim.p[H.REPLAY_N])
    assert n0 > 200  # (the first stance's table: the passive runner's stance, sampled)
    every = np.r_[np.arange(0, n0 - 1, stride), n0 - 1]
    t, states = sim.buf_t[every], sim.passive_buf[every]
    x, z = states[:, 0], states[:, 1]
    p, aux = sim.p.copy(), sim.aux.copy()
    set_replay(p, aux, sim.buf_t, sim.passive_buf, n0, stride)
    n, o = int(p[H.REPLAY_N]), int(p[H.REPLAY_AT])
    assert n == every.size
    angles, rates = aux[o + n:o + 2 * n], aux[o + 2 * n:o + 3 * n]
    rotation = np.abs(np.diff(np.arctan2(z, -x)))
    assert (rotation[:-1].max() > math.atan(SERIES_LIMIT)) == (stride == 60)
    np.testing.assert_array_equal(aux[o:o + n], t)
    np.testing.assert_allclose(angles, np.arctan2(z, -x), rtol=0, atol=2 * np.spacing(np.pi))
    assert (stride == 60) == np.array_equal(angles, np.arctan2(z, -x))  # (the series ran, off by an ulp)
    np.testing.assert_allclose(rates, (z * states[:, 2] - x * states[:, 3]) / (x * x + z * z), rtol=1e-15)
    np.testing.assert_array_equal(aux[o + 3 * n:o + 4 * n], x)
    np.testing.assert_array_equal(aux[o + 4 * n:o + 5 * n], z)
    assert p[H.REPLAY_DT] == t[1] - t[0]


@pytest.mark.parametrize("offset", [0.0, 1e-3, 8e-3, 0.02, 0.5])
def test_the_stance_takes_its_leg_angle_near_the_replayed_sample(offset):
    """In stance the replaying motor's hip moment needs the leg's angle; the stance takes it as
    the angle of the table's sample that begins the piece plus the rotation from that sample's
    leg, by a short arctangent series (no atan2 per evaluation; a stance's leg stays within
    about 0.004 of its sample's).  Over a whole stance, and with the leg turned off the table's
    by ``offset`` rad (beyond NEAR_LIMIT, atan2 itself), it equals atan2(z, -x) to 2 ulp; with no
    sample to start from (the sweep) it is atan2."""
    from leglab.control import _layout as H
    from leglab.control._dynamics import NEAR_LIMIT, leg_angle_near, replay_angle
    from leglab.control.hopper import _Simulation

    sim = _Simulation(closest_seed_hopper(), 0.155, 1.0, 1, 0.0, None, 0.0, 1e-10, 1e-12)
    n, o = int(sim.p[H.REPLAY_N]), int(sim.p[H.REPLAY_AT])
    times = np.linspace(-1e-3, sim.aux[o + n - 1] + 2e-3, 997)  # (before, in and past the table)
    r = np.hypot(sim.passive_buf[:n, 0], sim.passive_buf[:n, 1])
    angles = np.interp(times, sim.aux[o:o + n], sim.aux[o + n:o + 2 * n]) + offset
    length = np.interp(times, sim.aux[o:o + n], r)
    x, z = -length * np.cos(angles), length * np.sin(angles)
    near, used_series = np.empty(times.size), 0
    for i, t in enumerate(times):
        _, _, ref, ref_x, ref_z = replay_angle(sim.p, sim.aux, t)
        near[i] = leg_angle_near(ref, ref_x, ref_z, x[i], z[i])
        cross, dot = ref_z * x[i] - ref_x * z[i], ref_x * x[i] + ref_z * z[i]
        used_series += abs(cross) <= NEAR_LIMIT * dot
    np.testing.assert_allclose(near, np.arctan2(z, -x), rtol=0, atol=2 * np.spacing(np.pi))
    expected = "all" if offset < 5e-3 else ("none" if offset > 0.015 else "some")
    assert expected == ("all" if used_series == times.size else "none" if used_series == 0 else "some")
    assert leg_angle_near(0.0, 0.0, 0.0, x[5], z[5]) == math.atan2(z[5], -x[5])


def test_the_record_s_sampling_leaves_the_run_unchanged():
    """The stance motor's table keeps its own spacing whatever the trajectory's ``dt``: a
    record finer than the table samples the stance at the table's spacing divided by a power
    of two, and the table takes the samples at its own times, so the run is the same to the
    bit (before, the table took the record's spacing, and the apexes moved by 1e-10 m)."""
    hopper = closest_seed_hopper()
    T = math.sqrt(hopper.leg.rest_length / hopper.gravity)
    base = run(hopper, 0.155, 1.0, steps=30)
    compiled = run(hopper, 0.155, 1.0, steps=30, dt=T / 1000, trajectory=False)
    for dt in (T / 800, T / 1000, 1e-4):
        fine = run(hopper, 0.155, 1.0, steps=30, dt=dt)
        assert np.diff(fine.trajectory.time.values[fine.trajectory.phase.values == 1][:3]).max() <= dt * (1 + 1e-9)
        np.testing.assert_array_equal(fine.steps.apex_height.values, base.steps.apex_height.values)
        np.testing.assert_array_equal(fine.steps.hip_work.values, base.steps.hip_work.values)
    np.testing.assert_array_equal(compiled.steps.apex_height.values, base.steps.apex_height.values)
