"""Stability maps of the controlled hopper: each point equals its own run or study."""

import math

import numpy as np
import pytest

import leglab
from leglab.control import PID, FixedLiftoff, closest_seed_hopper, run, studies
from leglab.control.terrain import Terrain

HOPPER = closest_seed_hopper()
ALPHAS = np.radians([73.5, 74.0, 74.5])


def test_steps_map_equals_single_runs_of_the_python_loop():
    sweep = {"angle_of_attack": ALPHAS, "rotational_stiffness": [0.5, 1.0]}
    ds = leglab.stability_map(HOPPER, sweep, max_steps=30)
    assert ds.steps.dims == ("angle_of_attack", "rotational_stiffness") and ds.attrs["complete"] == 1
    for i, a in enumerate(ALPHAS):
        for j, k in enumerate([0.5, 1.0]):
            r = run(HOPPER.replace(angle_of_attack=float(a), rotational_stiffness=k), 0.155, 1.0, steps=30)
            s = r.steps
            ok = int((s.status.values == 0).sum())
            assert int(ds.steps[i, j]) == ok and int(ds.status[i, j]) == int(r.status)
            if ok:
                assert float(ds.final_apex_height[i, j]) == s.apex_height.values[ok - 1]
    assert ds.attrs["fixed_apex_height"] == 0.155 and ds.attrs["fixed_kp"] == 0.05


def test_energy_drift_is_the_runs_energy_change():
    ds = leglab.stability_map(HOPPER, {"rotational_damping": [0.01, 0.012]}, method="energy_drift",
                              max_steps=40)
    for i, d in enumerate([0.01, 0.012]):
        e = run(HOPPER.replace(rotational_damping=d), 0.155, 1.0, steps=40).steps.energy.values
        assert float(ds.energy_drift[i]) == pytest.approx(e[-1] - e[0], abs=1e-15)


def test_step_study_map_equals_the_study():
    ds = leglab.stability_map(HOPPER, {"kp": [0.02, 0.05]}, method="step_study",
                              study={"down": -0.01, "up": 0.0})
    for i, kp in enumerate([0.02, 0.05]):
        r = studies.step_study(HOPPER.replace(controller=PID(kp=kp)), down=-0.01, up=0.0)
        assert int(ds.passed[i]) == int(r.survived)
        assert int(ds.steps[i]) == int((r.steps.status.values == 0).sum())
    assert ds.passed.values.tolist() == [1, 1]  # (this study is passed: a test that can fail)


def test_largest_step_and_minimal_speed_maps_equal_the_studies():
    steps = leglab.stability_map(HOPPER, {"angle_of_attack": ALPHAS}, method="largest_step")
    speeds = leglab.stability_map(HOPPER, {"angle_of_attack": ALPHAS}, method="minimal_speed")
    for i, a in enumerate(ALPHAS):
        h = HOPPER.replace(angle_of_attack=float(a))
        flat = run(h, 0.155, 1.0, steps=10_000, until_x=10.0, trajectory=False).survived
        if flat:
            assert float(steps.step_down[i]) == pytest.approx(studies.largest_step(h, "down")["height"], abs=1e-12)
            assert float(steps.step_up[i]) == pytest.approx(studies.largest_step(h, "up")["height"], abs=1e-12)
        else:
            assert math.isnan(float(steps.step_down[i]))
        want = studies.minimal_speed(h)
        got = float(speeds.minimal_speed[i])
        assert (math.isnan(want) and math.isnan(got)) or got == pytest.approx(want, abs=1e-12)
    assert float(steps.step_down[1]) == pytest.approx(-0.015, abs=1e-3)  # docs/hopper.md's −1.5 cm


def test_checkpoint_resume_and_dask(tmp_path):
    sweep = {"swing_fraction": [0.55, 0.6, 0.65, 0.7]}
    ckpt = tmp_path / "h.nc"
    full = leglab.stability_map(HOPPER, sweep, max_steps=20, block_size=2, checkpoint=ckpt)
    resumed = leglab.stability_map(HOPPER, sweep, max_steps=20, block_size=2, checkpoint=ckpt)
    np.testing.assert_array_equal(resumed.steps.values, full.steps.values)
    assert leglab.load(ckpt).attrs["method"] == "steps_to_fall"
    with pytest.raises(ValueError, match="holds a different sweep"):
        leglab.stability_map(HOPPER, sweep, max_steps=21, checkpoint=ckpt)
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1,
                            dashboard_address=None) as client:
        remote = leglab.stability_map(HOPPER, sweep, max_steps=20, client=client, block_size=1)
    np.testing.assert_array_equal(remote.steps.values, full.steps.values)


@pytest.mark.parametrize("kwargs, match", [
    (dict(sweep={"stiffness": [1.0]}), r"'stiffness' is not a sweepable hopper parameter; valid names: angle_of_attack"),
    (dict(sweep={"angle_of_attack": [70.0, 74.0]}), r"angle_of_attack must be in \(0, 1\.5708\) rad.*degrees\?"),
    (dict(sweep={"swing_fraction": [0.5, 1.5]}), r"swing_fraction must be in \(0, 1\]"),
    (dict(sweep={"angle_of_attack": ALPHAS}, method="basin"), r"method must be one of \('steps_to_fall'"),
    (dict(sweep={"angle_of_attack": ALPHAS}, method="minimal_speed", speed=1.0), "finds the start speed"),
    (dict(sweep={"angle_of_attack": ALPHAS}, apex_height=0.1), "apex_height must be >= the touchdown height"),
    (dict(sweep={"angle_of_attack": ALPHAS}, study={"down": -0.01}), r"study option 'down' does not apply to method='steps_to_fall'"),
    (dict(sweep={"kp": [0.1]}, model=closest_seed_hopper(controller=FixedLiftoff())), "sweeping kp needs the PID controller"),
    # the passive runner's options are refused, not ignored
    (dict(sweep={"angle_of_attack": ALPHAS}, energy=1.0), r"energy=1\.0 applies to a SpringMass's map, not to a ControlledHopper's"),
    (dict(sweep={"angle_of_attack": ALPHAS}, sigma=0.01), r"sigma=0\.01 applies to a SpringMass's map"),
    (dict(sweep={"angle_of_attack": ALPHAS}, samples=50), r"samples=50 applies to a SpringMass's map"),
    (dict(sweep={"angle_of_attack": ALPHAS}, tolerances={"stiffness": 0.1}), r"tolerances=.* applies to a SpringMass's map"),
])
def test_bad_input(kwargs, match):
    model = kwargs.pop("model", HOPPER)
    sweep = kwargs.pop("sweep")
    with pytest.raises(ValueError, match=match):
        leglab.stability_map(model, sweep, **kwargs)


def test_terrain_of_the_base_hopper_is_kept_for_steps_to_fall():
    hilly = HOPPER.replace(terrain=Terrain.steps([1.0], [-0.01]))
    ds = leglab.stability_map(hilly, {"angle_of_attack": ALPHAS[1:2]}, max_steps=15)
    r = run(hilly, 0.155, 1.0, steps=15, trajectory=False)
    assert int(ds.steps[0]) == int((r.steps.status.values == 0).sum())


def test_design_search_measures_each_design_as_the_studies_do():
    from leglab.design import DESIGN_CLAIMS, design_search

    ds = design_search(designs=4, rounds=1, seed=3)
    assert ds.sizes["design"] == 4 and set(f"meets_{c}" for c, _ in DESIGN_CLAIMS) <= set(ds.data_vars)
    names = ["angle_of_attack", "touchdown_length", "rotational_stiffness", "rotational_damping",
             "swing_fraction", "kp", "ki", "kd"]
    for i in (0, 3):
        d = ds.isel(design=i)
        pid = PID(kp=float(d.kp), ki=float(d.ki), kd=float(d.kd))
        h = HOPPER.replace(controller=pid, **{n: float(d[n]) for n in names[:5]})
        steady = run(h, 0.155, 1.0, steps=200, trajectory=False)
        ok = int((steady.steps.status.values == 0).sum())
        assert int(d.steps) == ok
        if ok == 200:
            assert float(d.energy_spread) == pytest.approx(np.ptp(steady.steps.energy.values[-50:]), abs=1e-15)
        assert int(d.step_sequence) == int(studies.step_study(h).survived)
        want = studies.minimal_speed(h)
        assert (math.isnan(want) and math.isnan(float(d.minimal_speed))) or float(d.minimal_speed) == pytest.approx(want)
        sensed = run(h, 0.155, 1.0, steps=60, sensing_error=0.01, seed=3, trajectory=False).survived
        assert int(d.sensing_error) == int(sensed)
    # claims_met counts the claims; the best has the most
    meets = np.stack([ds[f"meets_{c}"].values for c, _ in DESIGN_CLAIMS]).sum(axis=0)
    assert ds.claims_met.values.tolist() == meets.tolist()
    assert int(ds.claims_met[ds.attrs["best"]]) == int(ds.claims_met.max())


def test_pareto_front_is_the_undominated_set():
    from leglab.design import _pareto

    step = np.array([1.0, 2.0, 2.0, 3.0, np.nan, 0.5])
    speed = np.array([0.8, 0.9, 1.0, 1.2, 0.5, 0.7])
    assert _pareto(step, speed).tolist() == [True, True, False, True, False, True]


@pytest.mark.parametrize("kwargs, match", [
    (dict(bounds={"stiffness": (1.0, 2.0)}), "'stiffness' is not a hopper design parameter"),
    (dict(bounds={"kp": (0.1, 0.05)}), r"bounds\['kp'\] must be \(low, high\) with low < high"),
    (dict(bounds={"swing_fraction": (0.5, 1.2)}), r"swing_fraction must be in \(0, 1\]"),
    (dict(designs=1), "designs must be an integer >= 2"),
])
def test_design_search_bad_input(kwargs, match):
    from leglab.design import design_search

    with pytest.raises(ValueError, match=match):
        design_search(**kwargs)
