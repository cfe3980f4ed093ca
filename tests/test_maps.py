"""Stability maps: equal to single calls, labelled, saved and reloaded identically, resumable."""

import math

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import leglab
from leglab.sweep import maps as maps_module
from reference import reference_map

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
CHEETAH = leglab.SpringMass(leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1),
                            0.5, math.radians(65))


def test_steps_map_equals_single_calls():
    alphas = np.radians([62.0, 66.0, 68.0, 71.0])
    ks = np.array([12e3, 20e3, 30e3])
    ds = leglab.stability_map(SLIP, {"angle_of_attack": alphas, "stiffness": ks}, speed=5.0)
    assert ds["steps"].dims == ("angle_of_attack", "stiffness")
    for i, a in enumerate(alphas):
        for j, k in enumerate(ks):
            single = leglab.steps_to_fall(SLIP.replace(angle_of_attack=a, leg=leglab.Telescopic(1.0, k)),
                                          1.0, 5.0, max_steps=25)
            assert ds["steps"].values[i, j] == single.steps
            assert ds["status"].values[i, j] == single.status


def test_apex_map_method_equals_fixed_points():
    alphas = np.radians([60.0, 65.0, 70.0])
    k10 = np.array([400.0, 500.0, 900.0])
    ds = leglab.stability_map(CHEETAH, {"angle_of_attack": alphas, "k10": k10}, method="apex_map",
                              speed=1.5, samples=60)
    checked = 0
    for i, a in enumerate(alphas):
        for j, k in enumerate(k10):
            leg = leglab.Pantograph.from_k10(k, rest_length=0.16, nu2=0.5, d14=0.1)
            runner = CHEETAH.replace(angle_of_attack=a, leg=leg)
            fp = leglab.fixed_points(runner, float(runner.energy(0.16, 1.5)), samples=60)
            assert ds["n_fixed_points"].values[i, j] == len(fp)
            assert ds["stable"].values[i, j] == int(len(fp.stable) > 0)
            if fp.stable:
                best = min(fp, key=lambda p: abs(p.multiplier))
                assert ds["apex_height_star"].values[i, j] == best.apex_height
                assert ds["multiplier"].values[i, j] == best.multiplier
                checked += 1
                # and independently of the engine: a fixed point of the SciPy reference's map,
                # with the reference's slope as its multiplier
                P = reference_map(runner, float(runner.energy(0.16, 1.5)))
                y, h = float(ds["apex_height_star"].values[i, j]), 1e-6
                assert P(y) == pytest.approx(y, abs=1e-10)
                assert ds["multiplier"].values[i, j] == pytest.approx((P(y + h) - P(y - h)) / (2 * h),
                                                                     abs=1e-5)
    assert checked >= 1  # (the seed's stable gait, 65° and 500 N/m, at least)


def test_map_labels_and_attrs():
    ds = leglab.stability_map(CHEETAH, {"angle_of_attack": np.radians([60.0, 65.0]),
                                        "preload": np.array([0.0, 0.02])}, speed=1.5, max_steps=5)
    assert ds["angle_of_attack"].attrs["units"] == "rad"
    assert ds["preload"].attrs["units"] == "1"
    assert ds.attrs["method"] == "steps_to_fall"
    assert ds.attrs["leglab_version"] == leglab.__version__
    assert ds.attrs["fixed_mass"] == 0.5 and ds.attrs["fixed_speed"] == 1.5
    assert ds.attrs["fixed_apex_height"] == 0.16  # y0 = L0 by default, as in the seed
    assert ds.attrs["complete"] == 1 and ds.attrs["option_max_steps"] == 5
    assert "fixed_preload" not in ds.attrs


def test_energy_axis_and_three_dims():
    ds = leglab.stability_map(SLIP, {"angle_of_attack": np.radians([66.0, 68.0]),
                                     "stiffness": np.array([18e3, 20e3]),
                                     "energy": np.array([1700.0, 1785.0])},
                              method="apex_map", samples=30)
    assert ds["stable"].shape == (2, 2, 2)
    for i, a in enumerate(ds["angle_of_attack"].values):  # each point as a single search gives it
        for j, k in enumerate(ds["stiffness"].values):
            runner = SLIP.replace(angle_of_attack=float(a), leg=leglab.Telescopic(1.0, float(k)))
            for m, e in enumerate(ds["energy"].values):
                fp = leglab.fixed_points(runner, float(e), samples=30)
                assert ds["stable"].values[i, j, m] == int(bool(fp.stable))
                assert ds["n_fixed_points"].values[i, j, m] == len(fp)
    assert set(np.unique(ds["stable"].values)) == {0, 1}  # the grid holds both kinds


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(alphas=st.lists(st.floats(60.0, 75.0), min_size=1, max_size=3, unique=True),
       speed=st.floats(3.0, 7.0), method=st.sampled_from(["steps_to_fall", "apex_map"]))
def test_netcdf_round_trip_is_identical(tmp_path_factory, alphas, speed, method):
    alphas = np.radians(sorted(alphas))
    assume(np.all(np.diff(alphas) > 0))  # distinct after rounding to radians
    ds = leglab.stability_map(SLIP, {"angle_of_attack": alphas}, method=method, speed=speed,
                              max_steps=4, samples=10)
    path = tmp_path_factory.mktemp("nc") / "map.nc"
    leglab.save(ds, path)
    back = leglab.load(path)
    xr.testing.assert_identical(back, ds)
    for name in ds.data_vars:
        assert back[name].dtype == ds[name].dtype


def _stop_after_blocks(monkeypatch, blocks):
    """A Ctrl-C once a sweep has computed ``blocks`` blocks (the block function patched);
    returns the real block function, to put back."""
    real, calls = maps_module._run_block, {"n": 0}

    def stop(*args):
        calls["n"] += 1
        if calls["n"] == blocks + 1:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(maps_module, "_run_block", stop)
    return real


def test_interrupted_sweep_returns_partial_map_and_resumes(tmp_path, monkeypatch):
    sweep = {"angle_of_attack": np.radians(np.linspace(60, 72, 12)), "stiffness": np.linspace(1e4, 3e4, 5)}
    full = leglab.stability_map(SLIP, sweep, speed=5.0, block_size=10)
    real = _stop_after_blocks(monkeypatch, 2)
    ckpt = tmp_path / "ckpt.nc"
    with pytest.warns(leglab.InterruptedSweepWarning, match=r"after 20 of 60 points"):
        partial = leglab.stability_map(SLIP, sweep, speed=5.0, block_size=10, checkpoint=ckpt)
    assert partial.attrs["complete"] == 0 and partial.attrs["points_done"] == 20
    assert (partial["status"].values == leglab.StepStatus.NOT_RUN).sum() == 40
    assert ckpt.exists()
    monkeypatch.setattr(maps_module, "_run_block", real)
    resumed = leglab.stability_map(SLIP, sweep, speed=5.0, block_size=10, checkpoint=ckpt)
    assert resumed.attrs["complete"] == 1
    np.testing.assert_array_equal(resumed["steps"].values, full["steps"].values)
    with pytest.raises(ValueError, match="holds a different sweep"):
        leglab.stability_map(SLIP, sweep, speed=6.0, checkpoint=ckpt)


def test_dask_backend_equals_local():
    distributed = pytest.importorskip("distributed")
    sweep = {"angle_of_attack": np.radians([64.0, 66.0, 68.0, 70.0])}
    local = leglab.stability_map(SLIP, sweep, speed=5.0)
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1,
                            dashboard_address=None) as client:
        remote = leglab.stability_map(SLIP, sweep, speed=5.0, client=client, block_size=2)
    np.testing.assert_array_equal(local["steps"].values, remote["steps"].values)


@pytest.mark.parametrize("kwargs, match", [
    (dict(sweep={"angle_of_atack": [1.0]}), r"unknown sweep parameter 'angle_of_atack'; did you mean 'angle_of_attack'\?; valid names: angle_of_attack, mass"),
    (dict(sweep={"nu2": [0.2]}), r"'nu2' does not apply to a Telescopic leg"),
    (dict(sweep={"angle_of_attack_deg": [60.0]}), r"the Python API takes radians"),
    (dict(sweep={"angle_of_attack": [60.0, 70.0]}), r"angle_of_attack must be in \(0, 1\.5708\) rad.*degrees\? use numpy\.radians"),
    (dict(sweep={"angle_of_attack": []}), r"must be a non-empty 1-D sequence"),
    (dict(sweep={"angle_of_attack": [1.2, np.nan]}), r"must be finite"),
    (dict(sweep={"angle_of_attack": [1.2, 1.1]}), r"must be strictly increasing"),
    (dict(sweep={"speed": [4.0, 5.0]}, speed=5.0), r"speed is given both as a fixed value \(5\.0\) and as a sweep axis"),
    (dict(sweep={"angle_of_attack": [1.2]}, method="poincare"), r"method must be one of \('steps_to_fall', 'apex_map', 'basin', 'rough_ground', 'tolerance'\); got 'poincare'"),
    (dict(sweep={"angle_of_attack": [1.2]}, speed=None), r"speed \(m/s\) must be given"),
    (dict(sweep={"stiffness": [-1.0, 1.0]}), r"stiffness must be > 0 N/m"),
    (dict(sweep={"touchdown_length": [0.9, 1.2]}), r"touchdown_length must be in \(0, 1\] m; got 1\.2"),
    (dict(sweep={"angle_of_attack": np.linspace(0.5, 1.4, 2000), "stiffness": np.linspace(1e3, 1e5, 2000),
                 "mass": np.linspace(10, 100, 2000)}, memory_limit=2**30),
     r"the grid 2000 × 2000 × 2000 = 8,000,000,000 points would need [\d,]+ MiB for its results, over the limit of 1,024 MiB"),
    (dict(sweep={"a": [1.0], "b": [1.0], "c": [1.0], "d": [1.0]}), r"one to three parameter axes"),
])
def test_bad_sweeps(kwargs, match):
    args = dict(speed=5.0) | kwargs
    sweep = args.pop("sweep")
    with pytest.raises(ValueError, match=match):
        leglab.stability_map(SLIP, sweep, **args)


def test_swept_touchdown_length_lifts_off_at_the_same_length():
    """Pre-compressed landing stays energy-conservative: lift-off follows the touchdown length."""
    lengths = np.array([0.14, 0.15, 0.16])
    ds = leglab.stability_map(CHEETAH, {"touchdown_length": lengths}, speed=1.5, max_steps=6)
    for k, L in enumerate(lengths):
        single = leglab.steps_to_fall(CHEETAH.replace(touchdown_length=L), 0.16, 1.5, max_steps=6)
        assert CHEETAH.replace(touchdown_length=L).liftoff_length == L
        assert ds["steps"].values[k] == single.steps
        assert ds["final_apex_height"].values[k] == single.apex_height


def test_batches_end_like_single_runs_when_the_law_leaves_its_range():
    """A leg pressed past its geometry (pantograph ν2 0.1: shortest length 0.8 L0) gives the
    same INTEGRATION_FAILED or LEG_LIMIT in a batch (in lanes) as in a single run."""
    leg = leglab.Pantograph.from_k10(50.0, rest_length=0.16, nu2=0.1, d14=0.1)
    runner = leglab.SpringMass(leg, 0.5, math.radians(40))
    single = leglab.steps_to_fall(runner, 0.16, 1.25)
    assert single.status.failed
    batch = leglab.steps_to_fall([runner] * 5, np.full(5, 0.16), np.full(5, 1.25))
    assert (batch.status == single.status).all() and (batch.steps == single.steps).all()


class FirstStance(leglab.sweep.MapMethod):
    """A user's own map method: the first stance's duration at each point (a toy, registered
    by the test)."""

    name = "first_stance_test"
    summary = "the first stance's duration"
    done_variable = "stance_time"
    first_block, max_block = 8, 64

    def variables(self):
        return {"stance_time": {"long_name": "first stance duration", "units": "s"}}

    def empty(self, shape, options):
        return {"stance_time": np.full(shape, np.nan)}

    def run_block(self, rows, y0, v0, energy, aux, options):
        from leglab.engine._layout import OUT_STANCE_TIME, OUT_WIDTH
        from leglab.engine.batch import run_batch

        n = rows.shape[0]
        out, count, status = np.empty((n, OUT_WIDTH)), np.empty(n, np.int32), np.empty(n, np.int8)
        run_batch(rows, aux, y0, v0, 1, options["rtol"], options["atol"], out, count, status, False)
        return {"stance_time": out[:, OUT_STANCE_TIME]}


def test_a_users_map_method_is_registered_and_mapped():
    method = leglab.sweep.register_method(FirstStance())
    try:
        assert leglab.sweep.METHODS["first_stance_test"] is method
        alphas, ks = np.radians([64.0, 68.0, 70.0]), np.array([15e3, 20e3])
        ds = leglab.stability_map(SLIP, {"angle_of_attack": alphas, "stiffness": ks},
                                  method="first_stance_test", speed=5.0, block_size=4)
        assert ds["stance_time"].attrs["units"] == "s" and ds.attrs["method"] == "first_stance_test"
        for i, a in enumerate(alphas):
            for j, k in enumerate(ks):
                single = leglab.step(SLIP.replace(angle_of_attack=a, stiffness=k), 1.0, 5.0)
                assert ds["stance_time"].values[i, j] == single.stance_time
        with pytest.raises(ValueError, match="registered already"):
            leglab.sweep.register_method(FirstStance())
    finally:
        del leglab.sweep.METHODS["first_stance_test"]
    with pytest.raises(ValueError, match=r"method must be one of \('steps_to_fall', 'apex_map'"):
        leglab.stability_map(SLIP, {"angle_of_attack": alphas}, method="first_stance_test", speed=5.0)


@pytest.mark.parametrize("method", ["steps_to_fall", "basin"])
def test_step_caps_beyond_16_bits_do_not_wrap(method):
    """A cap of 40,000 steps (over int16's 32,767): the stable runner's count is 40,000."""
    ds = leglab.stability_map(SLIP, {"angle_of_attack": np.radians([68.0, 80.0])}, method=method,
                              speed=5.0, max_steps=40_000)
    assert ds["steps"].dtype == np.int32
    assert ds["steps"].values[0] == 40_000 and 0 <= ds["steps"].values[1] < 40_000


@pytest.mark.parametrize("size", [0, -1, 2.5, True])
def test_bad_block_sizes_are_refused_before_any_work(size):
    with pytest.raises(ValueError, match=r"block_size must be an integer >= 1 \(points per block\) or None"):
        leglab.stability_map(SLIP, {"angle_of_attack": np.radians([64.0, 68.0])}, speed=5.0,
                             block_size=size)


def _partial_checkpoint(tmp_path, monkeypatch):
    """A checkpoint of a sweep stopped after 20 of its 60 points."""
    sweep = {"angle_of_attack": np.radians(np.linspace(60, 72, 12)), "stiffness": np.linspace(1e4, 3e4, 5)}
    real = _stop_after_blocks(monkeypatch, 2)
    ckpt = tmp_path / "ckpt.nc"
    with pytest.warns(leglab.InterruptedSweepWarning):
        leglab.stability_map(SLIP, sweep, speed=5.0, block_size=10, checkpoint=ckpt)
    monkeypatch.setattr(maps_module, "_run_block", real)
    return sweep, ckpt


@pytest.mark.parametrize("damage, match", [
    ("values", "does not match its checksum: its data were changed or damaged"),
    ("version", "was written by leglab 0.0.1, not by this version"),
    ("garbage", "cannot be read as a leglab result"),
])
def test_a_damaged_or_foreign_checkpoint_is_refused_naming_the_file(tmp_path, monkeypatch, damage, match):
    """A checkpoint whose stored blocks were overwritten would resume into nonsense (apex
    heights of 2e-43 marked complete); one of another version, or not a result at all, is
    refused too: each names the file and the reason."""
    import h5py

    sweep, ckpt = _partial_checkpoint(tmp_path, monkeypatch)
    if damage == "values":
        with h5py.File(ckpt, "r+") as f:
            f["final_apex_height"][0, 0] = 2e-43
    elif damage == "version":
        with h5py.File(ckpt, "r+") as f:
            f.attrs["checkpoint_version"] = "0.0.1"
    else:
        ckpt.write_bytes(b"not a NetCDF file" * 10)
    with pytest.raises(ValueError, match=rf"checkpoint '{ckpt}' .*{match}"):
        leglab.stability_map(SLIP, sweep, speed=5.0, block_size=10, checkpoint=ckpt)


def test_a_checkpoint_that_cannot_be_written_is_refused_before_any_work(tmp_path, monkeypatch):
    def no_work(*args):
        raise AssertionError("a block ran")

    monkeypatch.setattr(maps_module, "_run_block", no_work)
    sweep = {"angle_of_attack": np.radians([64.0, 68.0])}
    with pytest.raises(ValueError, match=r"checkpoint '/proc/leglab/c.nc' cannot be written: its folder '/proc/leglab' cannot be made"):
        leglab.stability_map(SLIP, sweep, speed=5.0, checkpoint="/proc/leglab/c.nc")
    with pytest.raises(ValueError, match=r"checkpoint '.*' is a folder, not a file"):
        leglab.stability_map(SLIP, sweep, speed=5.0, checkpoint=tmp_path)


def test_every_fixed_value_and_multiplier_in_a_result_has_its_units():
    """The fixed values of a map (attrs) carry their units beside them (fixed_<name>_units),
    and the multipliers of a branch theirs (dimensionless: '1')."""
    ds = leglab.stability_map(CHEETAH, {"angle_of_attack": np.radians([60.0, 65.0])}, speed=1.5, max_steps=5)
    fixed = [k for k in ds.attrs if k.startswith("fixed_") and not k.endswith("_units")]
    assert fixed and all(f"{k}_units" in ds.attrs for k in fixed)
    assert ds.attrs["fixed_speed_units"] == "m/s" and ds.attrs["fixed_k10_units"] == "N/m"
    gait = leglab.find_gait(CHEETAH, 0.1473, 1.581)
    branch = leglab.continue_gait(gait, CHEETAH, "angle_of_attack", math.radians(66.0), max_points=5)
    for name in ("multiplier_real", "multiplier_imag", "multiplier_error"):
        assert branch.points[name].attrs["units"] == "1"
