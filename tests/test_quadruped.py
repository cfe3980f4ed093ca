"""The bounding quadruped (leglab.Quadruped): against an independent SciPy reference
(tests/reference_quadruped.py), its energy, the pronk as the one-leg runner, its gaits and
their continuation, and bad input."""

import math

import numpy as np
import pytest

import leglab
from leglab import StepStatus
from reference_quadruped import reference_sections

SCOUT = leglab.scout_quadruped()
LEG = leglab.Telescopic(1.0, 10e3)
#: the pronk of two equal leg pairs at equal angles, and the runner on one leg twice as stiff
PRONK = leglab.Quadruped(LEG, LEG, 80.0, 20.0, 0.5, 0.5, math.radians(68), math.radians(68))
RUNNER = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))


def _starts(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.33, 0.40, n), rng.uniform(-0.05, 0.05, n),
                            rng.uniform(0.8, 2.0, n), rng.uniform(-3.0, 3.0, n)])


@pytest.mark.parametrize("model, starts", [
    (SCOUT, _starts(30, 3)),
    # the pronk's leg pairs, a little out of phase: pronks, bounds, single and double stances
    (PRONK, np.vstack([[1.0, 0.0, 5.0, 0.0],
                       np.column_stack([np.full(12, 1.0), np.linspace(-0.02, 0.02, 12), np.full(12, 5.0),
                                        np.linspace(0.3, -0.3, 12)])])),
    # each leg retracting at its own speed from the apex
    (SCOUT.replace(front_retraction_speed=0.5, hind_retraction_speed=0.3), _starts(24, 5)),
], ids=["scout", "pronk", "retraction"])
def test_strides_equal_an_independent_scipy_reference(model, starts):
    """Random apexes over two apexes: the same count, the same apexes to 1e-9, through every
    kind of phase; the falls at the same apex."""
    sequences, compared = set(), 0
    for s in starts:
        ref = reference_sections(model, s, 2)
        k = ref["count"]
        if k == 0:
            assert model.section_map([s]).steps[0] == 0
            continue
        got = model.section_map([s], steps=k)
        assert got.steps[0] == k
        np.testing.assert_allclose(got.states[0], ref["apex"], rtol=0, atol=1e-9)
        if k < 2:  # it fell after k: so does leglab
            assert model.section_map([s], steps=2).status[0] != StepStatus.OK
        sequences.add(model.contact_sequence(s, 1))
        compared += 1
    assert compared >= 8
    SEEN.update(sequences)


SEEN: set = set()


def test_the_reference_saw_every_kind_of_phase():
    """(after the two above) flights, hind, front and double stances, in several orders"""
    phases = {p for seq in SEEN for p in seq.split(", ")}
    assert phases == {"flight", "H", "F", "HF"} and len(SEEN) >= 3, SEEN


@pytest.mark.parametrize("quadruped", [SCOUT, leglab.cheetah_quadruped(
    leg=leglab.Pantograph.from_k10(1000.0, rest_length=0.16, nu2=0.5, d14=0.1, preload=0.0215))],
    ids=["scout", "cheetah-preloaded"])
def test_an_elastic_quadruped_keeps_its_energy(quadruped):
    found = 0
    L0 = quadruped.front_leg.rest_length
    for s in _starts(40, 5) * np.array([L0 / 0.323, 1.0, 1.0, 1.0]):
        out = quadruped.section_map([s], steps=1)
        if np.isfinite(out.states[0, 0]):
            e0, e1 = quadruped.energy(*s), quadruped.energy(*out.states[0])
            assert abs(e1 - e0) <= 1e-9 * e0
            found += 1
    assert found >= 5


def test_the_pronk_is_the_runner_on_one_leg_twice_as_stiff():
    """θ = ω = 0, equal hips, legs and angles: both legs stand and lift off together, and the
    body is the one-leg runner's point mass (to 1e-10 over three strides; the pitch, which
    rounding alone starts, stays below 1e-10)."""
    got = PRONK.section_map([[1.0, 0.0, 5.0, 0.0]], steps=3)
    ref = leglab.steps_to_fall(RUNNER, 1.0, 5.0, max_steps=3, rtol=1e-12, atol=1e-14)
    assert got.steps[0] == ref.steps == 3
    assert abs(got.states[0, 0] - ref.apex_height) < 1e-10 and abs(got.states[0, 2] - ref.speed) < 1e-10
    assert abs(got.states[0, 1]) < 1e-10 and abs(got.states[0, 3]) < 1e-10
    assert PRONK.contact_sequence([1.0, 0.0, 5.0, 0.0]) == "flight, HF, flight"


@pytest.fixture(scope="module")
def bound():
    return leglab.find_gait(SCOUT, apex_height=0.366, speed=1.097, pitch=0.0, pitch_rate=-3.65)


def test_a_bound_of_scout_is_a_fixed_point_with_a_trivial_multiplier(bound):
    assert bound.converged and bound.residual < 1e-9
    x = bound.coordinates
    np.testing.assert_allclose(SCOUT.section_map([x]).states[0], x, atol=1e-9)
    assert bound.trivial.sum() == 1 and abs(bound.multipliers[bound.trivial][0] - 1) < 1e-6
    assert bound.contact_sequence == "flight, F, HF, H, flight"
    assert not bound.stable  # (Scout II's passive bound at 73° is unstable: |μ|max 3.6)


def test_continuation_of_the_bound_in_the_dimensionless_inertia(bound):
    """Along J = I / (m d_f d_h) (I moves): every point a gait at the held energy."""
    J = SCOUT.dimensionless_inertia
    branch = leglab.continue_gait(bound, SCOUT, "dimensionless_inertia", J * 1.1, max_points=12)
    assert len(branch) >= 3
    e0 = float(SCOUT.energy(*bound.coordinates))
    for point in range(len(branch)):
        row = branch.points.isel(point=point)
        model = SCOUT.replace(dimensionless_inertia=float(row.dimensionless_inertia))
        x = np.array([float(row[n]) for n in ("apex_height", "pitch", "speed", "pitch_rate")])
        np.testing.assert_allclose(model.section_map([x]).states[0], x, atol=1e-8)
        assert abs(float(model.energy(*x)) - e0) < 1e-8 * e0


def test_maps_of_the_touchdown_angles_run_through_the_interface():
    ds = leglab.stability_map(SCOUT, {"front_angle": np.radians([71.0, 73.0]),
                                      "hind_angle": np.radians([71.0, 73.0])},
                              apex_height=0.366, speed=1.097, start={"pitch": 0.0, "pitch_rate": -3.65},
                              max_steps=5, progress=False)
    assert ds["steps"].shape == (2, 2) and int(ds["steps"].sel(front_angle=np.radians(73.0),
                                                               hind_angle=np.radians(73.0))) >= 1
    # steps are counted at a step's tolerances, as the runner's maps count them
    assert ds.attrs["option_rtol"] == 1e-10 and ds.attrs["option_atol"] == 1e-12
    q = SCOUT.replace(front_angle=np.radians(71.0), hind_angle=np.radians(73.0))
    direct = q.section_map([[0.366, 0.0, 1.097, -3.65]], steps=5, rtol=1e-10, atol=1e-12)
    assert int(ds["steps"].values[0, 1]) == int(direct.steps[0])
    np.testing.assert_array_equal(ds["final_speed"].values[0, 1], direct.states[0, 2])


@pytest.mark.parametrize("make, match", [
    (lambda: SCOUT.replace(pitch_inertia=-1.0), r"pitch_inertia must be > 0"),
    (lambda: SCOUT.replace(front_angle=math.radians(95)), r"front_angle"),
    (lambda: SCOUT.replace(hind_touchdown_length=0.5), r"hind_touchdown_length must be in"),
    (lambda: SCOUT.replace(tail=1.0), r"'tail' is not a parameter of this quadruped"),
    (lambda: SCOUT.replace(angle=1.2, front_angle=1.1), r"give angle \(both legs\) or front_angle"),
    (lambda: leglab.Quadruped(SCOUT.front_leg, "leg", 1, 1, 1, 1, 1, 1), r"hind_leg must be a leglab leg"),
])
def test_bad_input_is_refused_by_name(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_a_start_whose_feet_are_below_the_ground_is_refused():
    low = SCOUT.section_map([[0.30, 0.0, 1.0, 0.0]])  # (its hips at 0.30 m; its legs reach 0.309)
    assert low.steps[0] == 0 and low.status[0] == StepStatus.APEX_BELOW_TOUCHDOWN
    with pytest.raises(ValueError, match=r"falls \(APEX_BELOW_TOUCHDOWN after 0 of 1 sections\): no gait can start there"):
        leglab.find_gait(SCOUT, apex_height=0.30, speed=1.0, pitch=0.0, pitch_rate=0.0)


def test_the_pronk_is_stable_only_in_a_window_of_pitch_inertia():
    """The seed's reduction: the Cheetah-scale pronk is the one-leg runner with half the mass
    (the same apex; the runner's multiplier among its own) at every J, and stable only where
    the pitch's multiplier is inside the unit circle, J between about 1.01 and 1.43."""
    from leglab.quadruped.studies import pronk_reduction

    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    runner = leglab.SpringMass(leg, 0.5, math.radians(65))
    g = leglab.find_gait(runner, 0.147, float(runner.speed_at(0.147, runner.energy(0.16, 1.5))))
    ds = pronk_reduction(leglab.cheetah_quadruped(leg=leg), g,
                         [0.6, 0.9, 1.1, 1.3, 1.6])
    np.testing.assert_allclose(ds.apex_height.values, g.apex_height, atol=1e-9)
    np.testing.assert_allclose(ds.runner_multiplier.values, g.multipliers[~g.trivial][0].real, atol=1e-5)
    assert ds.stable.values.tolist() == [0, 0, 1, 1, 0]
    assert 1.0 < ds.attrs["stable_from"] < 1.1 and 1.3 < ds.attrs["stable_to"] < 1.6


def test_step_and_steps_to_fall_take_the_quadruped():
    one = leglab.step(SCOUT, 0.366, 1.097, pitch=0.0, pitch_rate=-3.65)
    ten = leglab.steps_to_fall(SCOUT, 0.366, 1.097, max_steps=10, pitch=0.0, pitch_rate=-3.65)
    assert one.steps == 1 and one.status == StepStatus.OK and 1 <= ten.steps <= 10
    np.testing.assert_allclose(one.state, SCOUT.section_map([[0.366, 0.0, 1.097, -3.65]]).states[0])


#: Scout II's two-flight bound at 55° (hind stance, flight, front stance, flight): stable
SCOUT_55 = SCOUT.replace(angle=math.radians(55))
STABLE_BOUND = dict(apex_height=0.2698, speed=2.877, pitch=0.0, pitch_rate=-2.937)


def test_scout_has_a_passively_stable_two_flight_bound_by_the_reference_too():
    """Poulakakis, Smith & Buehler (2005): the energy-conserving bounding model has locally
    open-loop stable bounds.  leglab's at 55° is a fixed point of the independent SciPy map
    (two apexes), and the multipliers of that map by central differences (at the held
    energy's three directions and the energy's) lie inside the unit circle as leglab's do."""
    g = leglab.find_gait(SCOUT_55, **STABLE_BOUND, period=2)
    assert g.converged and g.period == 2 and g.stable
    assert g.contact_sequence == "flight, F, flight, H, flight"
    x = g.coordinates
    ref = reference_sections(SCOUT_55, x, 2)
    assert ref["fell"] is None and ref["phases"] == ["flight", "H", "flight"]  # (the last section's)
    np.testing.assert_allclose(ref["apex"], x, atol=1e-8)
    h = 1e-6
    J = np.empty((4, 4))
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        J[:, k] = (np.array(reference_sections(SCOUT_55, x + e, 2)["apex"])
                   - np.array(reference_sections(SCOUT_55, x - e, 2)["apex"])) / (2 * h)
    ref_mu = np.sort(np.abs(np.linalg.eigvals(J)))
    np.testing.assert_allclose(ref_mu, np.sort(np.abs(g.multipliers)), atol=1e-5)
    assert ref_mu[-1] == pytest.approx(1.0, abs=1e-5) and ref_mu[-2] < 0.7


def _spring_energy(leg, length):
    """A telescopic leg's stored energy, k (L0 - L)² / 2: its closed form."""
    return 0.5 * leg.stiffness * (leg.rest_length - length) ** 2


@pytest.mark.parametrize("start, steps", [((0.366013, 0.0, 1.097134, -3.648794), 2),
                                          ((0.2698, 0.0, 2.877, -2.937), 3)], ids=["73deg", "55deg"])
def test_a_trajectory_keeps_the_energy_and_ends_where_the_section_map_does(start, steps):
    q = SCOUT if start[0] > 0.3 else SCOUT_55
    tr = leglab.simulate(q, start[0], start[2], steps=steps, pitch=start[1], pitch_rate=start[3])
    assert tr.status == StepStatus.OK and tr.sections == steps and np.all(np.diff(tr.time) > 0)
    end = q.section_map([start], steps=steps).states[0]
    np.testing.assert_allclose([tr.z[-1], tr.pitch[-1], tr.vx[-1], tr.pitch_rate[-1]], end, atol=1e-10)
    assert tr.vz[-1] == 0.0 and tr.apex[-1] == steps and tr.apex[0] == 0
    energy = (q.mass * (q.gravity * tr.z + 0.5 * (tr.vx ** 2 + tr.vz ** 2)) + 0.5 * q.pitch_inertia * tr.pitch_rate ** 2
              + _spring_energy(q.front_leg, tr.front_length) + _spring_energy(q.hind_leg, tr.hind_length))
    assert np.ptp(energy) / energy[0] < 1e-9
    # each standing leg's force is the spring's, k (L0 - L), and zero in the air
    for end_ in ("front", "hind"):
        standing = np.isfinite(getattr(tr, f"{end_}_foot"))
        leg = getattr(q, f"{end_}_leg")
        np.testing.assert_allclose(getattr(tr, f"{end_}_force")[standing],
                                   leg.stiffness * (leg.rest_length - getattr(tr, f"{end_}_length")[standing]),
                                   rtol=1e-12, atol=1e-9)
        assert np.all(getattr(tr, f"{end_}_force")[~standing] == 0.0)
    # the phases traced are the section map's
    seen = [leglab.quadruped.trajectory.PHASES[int(c)] for c in tr.phase[np.r_[True, np.diff(tr.phase) != 0]]]
    assert ", ".join(seen).startswith(q.contact_sequence(start))


def test_a_trajectory_that_falls_stops_at_the_fall():
    tr = leglab.simulate(SCOUT, 0.366, 1.097, steps=40, pitch=0.0, pitch_rate=-3.65)  # (unstable)
    ten = SCOUT.section_map([[0.366, 0.0, 1.097, -3.65]], steps=40)
    assert tr.status == StepStatus(int(ten.status[0])) and tr.sections == ten.steps[0] < 40


def test_the_stride_figure_and_the_animation(tmp_path):
    import matplotlib.pyplot as plt

    tr = leglab.simulate(SCOUT_55, **{k: v for k, v in STABLE_BOUND.items()}, steps=2)
    fig = tr.plot(poses=5)
    top, mid, bottom = fig.axes[:3]
    assert mid.get_ylabel() == "pitch θ [deg]" and len(bottom.collections) == 2
    np.testing.assert_allclose(mid.lines[0].get_ydata(), np.degrees(tr.pitch))
    plt.close(fig)
    anim = leglab.animate(tr, tmp_path / "bound.gif", fps=10, speed=1.0, dpi=40)
    assert (tmp_path / "bound.gif").stat().st_size > 0
    assert anim.leglab_frames["time"].size == int(tr.time[-1] * 10 + 1e-9) + 1
    with pytest.raises(ValueError, match="simulate takes no pitch"):
        leglab.simulate(RUNNER, 1.0, 5.0, pitch=0.0)


def test_the_quadruped_commands(tmp_path):
    from typer.testing import CliRunner

    from leglab.cli import app

    run = CliRunner().invoke
    r = run(app, ["quadruped", "--angle-deg", "55", "continue", "energy", "150", "--apex-height", "0.2698",
                  "--speed", "2.877", "--pitch-rate-deg", "-168.3", "--period", "2", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    branch = leglab.load(tmp_path / "quadruped_branch.nc")
    assert branch.energy.values[-1] == pytest.approx(150.0) and branch.stable.values.all()
    r = run(app, ["quadruped", "continue", "angle", "1.2", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "give it in degrees as angle_deg" in r.output
    r = run(app, ["quadruped", "--preset", "cheetah", "--inertia", "1.2", "map", "--method", "gait",
                  "--angles-deg", "64:66:3", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    ds = leglab.load(tmp_path / "quadruped_map.nc")
    assert ds.attrs["method"] == "gait" and int(ds.stable.sel(front_angle=math.radians(65), hind_angle=math.radians(65))) == 1
    r = run(app, ["quadruped", "map", "--method", "foo", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "--method must be steps_to_fall or gait" in r.output
    r = run(app, ["quadruped", "--preset", "cheetah", "animate", str(tmp_path / "c.gif"), "--steps", "1"])
    assert r.exit_code == 0 and (tmp_path / "c.gif").exists(), r.output


def test_a_gait_map_of_the_quadruped_records_the_pitch_amplitude():
    """The gait map through the model interface: at Scout's touchdown angles the bound Newton
    finds from its apex, each point's pitch amplitude that of its simulated stride."""
    angles = np.radians([72.5, 73.0])
    ds = leglab.stability_map(SCOUT, {"front_angle": angles}, method="gait", apex_height=0.366, speed=1.097,
                              start={"pitch": 0.0, "pitch_rate": -3.65}, progress=False)
    assert (ds.converged.values == 1).all() and (ds.stable.values == 0).all()
    g = leglab.find_gait(SCOUT, apex_height=0.366, speed=1.097, pitch=0.0, pitch_rate=-3.65)
    np.testing.assert_allclose(ds.spectral_radius.values[1], np.max(np.abs(g.multipliers[~g.trivial])), rtol=1e-6)
    x = g.coordinates
    tr = leglab.simulate(SCOUT, x[0], x[2], pitch=x[1], pitch_rate=x[3])
    assert ds.pitch_amplitude.values[1] == pytest.approx(0.5 * np.ptp(tr.pitch), rel=1e-6)
    assert ds.period_time.values[1] == pytest.approx(tr.time[-1], rel=1e-9)


def test_many_quadrupeds_in_one_batch_are_each_its_own():
    """Quadruped.section_maps (a map whose every point is another quadruped) gives each model
    its own section map, bit for bit; a tabulated leg's table stays its model's."""
    models = [SCOUT.replace(front_angle=math.radians(a), hind_angle=math.radians(b))
              for a, b in ((71.0, 73.0), (73.0, 73.0), (74.0, 72.0))]
    lengths = np.linspace(0.2, 0.323, 12)
    table = leglab.Tabulated(lengths, 3520.0 * (0.323 - lengths))
    models.append(SCOUT.replace(front_leg=table, hind_leg=table))
    starts = np.tile([0.366, 0.0, 1.097, -3.65], (len(models), 1))
    many = leglab.Quadruped.section_maps(models, starts, steps=3)
    for k, m in enumerate(models):
        one = m.section_map(starts[k:k + 1], steps=3)
        np.testing.assert_array_equal(many.states[k], one.states[0])
        assert many.steps[k] == one.steps[0] and many.status[k] == one.status[0]
    with pytest.raises(ValueError, match="one state per model"):
        leglab.Quadruped.section_maps(models, starts[:2])


def test_gaits_at_an_energy_find_the_bound_and_the_pronk():
    """leglab.gaits on the energy level of Scout II's bound: the bound itself (found by Newton
    from a guess elsewhere), a pronk (level, no pitch rate, both legs together), each once,
    every one at the energy."""
    from leglab.stability.gaits import _same_gait

    bound = leglab.find_gait(SCOUT, apex_height=0.366, speed=1.097, pitch=0.0, pitch_rate=-3.65)
    energy = SCOUT.energy(*bound.coordinates)
    found = leglab.gaits(SCOUT, apex_height=(0.33, 0.42), pitch=0.0, pitch_rate=(-4.0, 4.0), energy=energy,
                         points=7)
    assert any(_same_gait(g, bound, 1e-6) for g in found)
    pronks = [g for g in found if g.contact_sequence == "flight, HF, flight"]
    assert len(pronks) == 1 and abs(pronks[0].state["pitch_rate"]) < 1e-9
    assert all(SCOUT.energy(*g.coordinates) == pytest.approx(energy, rel=1e-9) for g in found)
    assert not any(_same_gait(a, b) for i, a in enumerate(found) for b in found[i + 1:])


def test_a_leg_retracting_past_the_vertical_falls_as_the_reference_says():
    fast = SCOUT.replace(front_retraction_speed=20.0)  # (17° to the vertical in under 0.02 s)
    start = [0.40, 0.0, 1.0, 0.0]
    ref = reference_sections(fast, start, 1)
    got = fast.section_map([start])
    assert ref["fell"] == "past_vertical" and got.status[0] == StepStatus.LEG_PAST_VERTICAL
    with pytest.raises(ValueError, match=r"front_retraction_speed must be in \[-1000, 1000\] rad/s"):
        SCOUT.replace(front_retraction_speed=2e3)
    both = SCOUT.replace(retraction_speed=0.5)
    assert both.front_retraction_speed == both.hind_retraction_speed == 0.5 == both.value("retraction_speed")
