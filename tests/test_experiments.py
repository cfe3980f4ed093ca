"""Built-in experiments load, expand and run; config errors are clear; figures render."""

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

import leglab
import leglab.plot as lp
from leglab.experiments import build_model, list_experiments, load_experiment, run_experiment


@pytest.mark.parametrize("name", list_experiments())
def test_builtin_experiments_load_and_name_their_figure(name):
    """Each experiment names its figure and has work to do; its maps have a demo version
    (the demo may run fewer combinations, never none), and every map is sized."""
    exp = load_experiment(name)
    assert isinstance(exp.figure, str) and exp.figure.strip()
    full, demo = exp.expand(), exp.expand(demo=True)
    assert bool(full) == bool(demo) and len(demo) <= len(full)
    assert (full or exp.branches or exp.boundaries or exp.hopper_figures or exp.quadruped_figures
            or exp.poincare_figures), name
    for spec in full + demo:
        assert all(np.size(axis) >= 1 for axis in spec.sweep.values()), spec


def test_appendix_a_covers_the_seed_grid():
    specs = load_experiment("appendix_a").expand()
    # 17 (nu2, d14) pairs x 4 speeds x 2 methods x 2 preloads (seed Appendix A.1-A.4)
    assert len(specs) == 17 * 4 * 2 * 2


@pytest.mark.slow
def test_run_experiment_writes_outputs(tmp_path):
    exp = load_experiment("precompressed")
    summaries = run_experiment(exp, tmp_path, scale=0.1, demo=True, echo=lambda s: None)
    assert len(summaries) == 2
    for s in summaries:
        assert (tmp_path / "precompressed" / f"{s['map']}.nc").exists()
        assert (tmp_path / "precompressed" / f"{s['map']}.png").exists()


@pytest.mark.parametrize("config, match", [
    (dict(leg="spring"), r"leg must be one of \['pantograph', 'power_law', 'telescopic', 'two_segment'\]"),
    (dict(leg="telescopic", rest_length=1.0, stiffnes=1.0, mass=80.0, angle_of_attack_deg=68.0),
     r"unknown parameter 'stiffnes'; did you mean 'stiffness'\?"),
    (dict(leg="telescopic", rest_length=1.0, stiffness=1.0, mass=80.0, angle_of_attack=1.2),
     r"angles in config files and at the CLI are in degrees; write angle_of_attack_deg"),
    (dict(leg="telescopic", rest_length=1.0, stiffness=1.0, mass=80.0, angle_of_attack_deg=1.2),
     r"angle_of_attack_deg = 1\.2 looks like radians"),
])
def test_bad_config(config, match):
    with pytest.raises(ValueError, match=match):
        build_model(config)


def test_bad_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("title = 1\n[model\n")
    with pytest.raises(ValueError, match="invalid TOML"):
        load_experiment(bad)
    bad.write_text('[model]\nleg = "telescopic"\nrest_length = 1.0\nstiffness = 1e4\nmass = 80.0\n'
                   'angle_of_attack_deg = 68.0\n[[maps]]\nsweep = { angle_of_attack_deg = [60, 70] }\n')
    with pytest.raises(ValueError, match=r"must be \[start, stop, num\]"):
        load_experiment(bad)


def _mesh(ax, index=-1):
    """The values a pcolormesh drew, as a (y, x) array with NaN where nothing was drawn."""
    values = ax.collections[index].get_array()
    return np.ma.filled(np.ma.asarray(values, dtype=float), np.nan)


def test_every_figure_draws_its_data():
    """Each figure draws the numbers it is given, in the seed's orientation (angle of attack
    in degrees on x, the other parameter on y), not only its labels."""
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
    alphas = np.radians([64.0, 68.0, 72.0])
    ds = leglab.stability_map(runner, {"angle_of_attack": alphas, "stiffness": np.array([15e3, 20e3])},
                              speed=5.0, max_steps=5)
    ax = lp.steps_map(ds)
    assert ax.get_xlabel() == "alpha [deg]"
    np.testing.assert_array_equal(_mesh(ax), ds["steps"].values.T)
    assert ax.get_xlim() == pytest.approx((64.0, 72.0), abs=2.1)  # (cells centred on 64..72 deg)

    cheetah = leglab.SpringMass(leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1),
                                0.5, math.radians(65))
    am = leglab.stability_map(cheetah, {"angle_of_attack": np.radians([60.0, 65.0, 70.0]),
                                        "k10": np.array([400.0, 500.0])}, method="apex_map",
                              speed=1.5, samples=60)
    assert am["stable"].values.any() and not am["stable"].values.all()
    ax = lp.stable_region(am, reference=am)
    assert ax.get_ylabel() == "k10% [N/m]"
    for index in (0, 1):  # the reference in grey, the map in black: both its stable cells
        np.testing.assert_array_equal(np.isfinite(_mesh(ax, index)), am["stable"].values.T == 1)

    fp = leglab.fixed_points(runner, float(runner.energy(1.0, 5.0)), samples=20)
    ax = lp.poincare(fp)
    assert ax.get_xlabel() == "y_apex,i [m]"
    curve = next(line for line in ax.lines if line.get_label() == "P(y)")
    np.testing.assert_array_equal(curve.get_xdata(), fp.samples.apex_height)
    np.testing.assert_array_equal(curve.get_ydata(), fp.samples.next_apex_height)
    markers = [line for line in ax.lines if line.get_marker() == "o"]
    assert len(fp) >= 1 and len(markers) == len(fp)
    for line, point in zip(markers, fp):
        assert line.get_xdata()[0] == point.apex_height
        assert line.get_markerfacecolor() == ("k" if point.stable else "w")

    legs = [leglab.Pantograph(0.16, nu, 0.1, 3000.0) for nu in (0.1, 0.3, 0.5)]
    ax = lp.force_length(legs, labels=["0.1", "0.3", "0.5"])
    assert ax.get_ylabel() == "F_leg [N]" and len(ax.lines) == 3
    for line, leg in zip(ax.lines, legs):  # lengths in mm on x, the leg's own force on y
        np.testing.assert_allclose(line.get_ydata(), leg.force(np.asarray(line.get_xdata()) / 1e3),
                                   rtol=1e-12)
        assert line.get_xdata()[-1] == pytest.approx(160.0)

    ax = lp.steps_map(ds.isel(stiffness=0))
    assert ax.get_ylabel() == "steps"
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), ds["steps"].isel(stiffness=0).values)
    plt.close("all")


@pytest.mark.slow
def test_gait_experiments_report_their_bifurcations(tmp_path):
    """The Cheetah leg's branches: each preload's gait folds at the low-angle end of its
    stable band, and preload moves the band to steeper angles (seed §2.4: preload
    stabilises steeper landings)."""
    summaries = run_experiment(load_experiment("cheetah_gaits"), tmp_path, echo=lambda s: None)
    folds = [min(v for k, v in s["bifurcations"] if k == "fold") for s in summaries]
    assert len(folds) == 4 and np.all(np.diff(folds) > 0)
    assert (tmp_path / "cheetah_gaits" / "alpha_preload0.1_angle_of_attack80.png").exists()
    ds = leglab.load(tmp_path / "cheetah_gaits" / "alpha_preload0_angle_of_attack65_high.nc")
    pd = float(ds.angle_of_attack.values[ds.label.values == "period_doubling"][0])
    model = build_model(load_experiment("cheetah_gaits").model)
    energy = float(model.energy(0.16, 1.5))
    lam = []  # fixed_points' own multiplier passes -1 there
    for a in (pd - 1e-4, pd + 1e-4):
        fp = leglab.fixed_points(model.replace(angle_of_attack=a), energy)
        lam.append(min((p.multiplier for p in fp), key=lambda m: abs(m + 1)))
    assert lam[0] > -1.0 > lam[1]


@pytest.mark.slow
def test_retraction_widens_the_basin_and_speeds_recovery(tmp_path):
    """Seyfarth, Geyer & Herr (2003): with the leg set to 60° and retracted, more apex
    heights at 5 m/s recover than without retraction, and recovery takes fewer steps at
    50 °/s than at 25 °/s."""
    summaries = {s["map"]: s for s in run_experiment(load_experiment("seyfarth2003"), tmp_path,
                                                     scale=0.3, demo=True, echo=lambda s: None)}
    rec = {w: summaries[f"recovery_5ms_retraction_speed_deg{w}"] for w in ("0.0", "25.0", "50.0")}
    assert rec["0.0"]["stable_points"] < rec["25.0"]["stable_points"]
    assert rec["0.0"]["stable_points"] < rec["50.0"]["stable_points"]
    assert rec["50.0"]["mean_settle_steps"] < rec["25.0"]["mean_settle_steps"]
    assert (tmp_path / "seyfarth2003" / "basin_retraction_speed_deg50.0.png").exists()


@pytest.mark.slow
def test_seed_chapter3_regenerates_the_hopper_figures(tmp_path):
    """The built-in chapter-3 experiment, coarse: each figure and reading leaves its PNG and
    NetCDF, and its numbers are those of the studies it runs."""
    import leglab
    from leglab.control import studies

    exp = load_experiment("seed_chapter3")
    summaries = run_experiment(exp, tmp_path, demo=True, echo=lambda *a: None)
    by_name = {s["map"]: s for s in summaries}
    folder = tmp_path / "seed_chapter3"
    for name in ("step_study_replay_relative", "step_study_sweep_relative", "stance_forces_replay_relative"):
        assert (folder / f"{name}.png").exists() and (folder / f"{name}_steps.nc").exists()
    study = studies.step_study(studies.closest_seed_hopper())
    assert by_name["step_study_replay_relative"]["steps"] == int((study.steps.status.values == 0).sum())
    saved = leglab.load(folder / "step_study_replay_relative_steps.nc")
    np.testing.assert_array_equal(saved.apex_height.values, study.steps.apex_height.values)
    assert by_name["stance_forces_replay_relative"]["hip_force_ratio"] < 0.03  # seed Fig. 3.7
    # seed Fig. 3.6: 1.0686 N at β = 122° for +3 % on β (our leg: 1.06 N, 10.8 %)
    sensing = by_name["sensing_replay_relative"]
    assert sensing["beta_at_max"] == pytest.approx(122, abs=1) and sensing["max_force_error"] == pytest.approx(1.06, abs=0.01)
    with pytest.raises(ValueError, match="kind must be one of"):
        bad = tmp_path / "bad.toml"
        bad.write_text('title = "x"\nfigure = "y"\n[hopper]\n[[hopper_figures]]\nname = "a"\nkind = "fig"\n')
        load_experiment(bad)


@pytest.mark.slow
def test_the_quadruped_experiments_regenerate_their_figures(tmp_path):
    """poulakakis2006 and cheetah_bound, coarse: each figure leaves its PNG and NetCDF, and
    their numbers are those of the analyses they run (a bound's multipliers, the pronk's J
    window, a saved map read back)."""
    import leglab

    summaries = {}
    for name in ("poulakakis2006", "cheetah_bound"):
        for s in run_experiment(load_experiment(name), tmp_path, demo=True, echo=lambda *a: None):
            summaries[f"{name}/{s['map']}"] = s
    for key in summaries:
        folder, figure = key.split("/")
        stem = figure.split("_pantograph")[0].split("_telescopic")[0]
        assert (tmp_path / folder / f"{stem}.png").exists(), key
    scout55 = leglab.scout_quadruped(angle=math.radians(55))
    g = leglab.find_gait(scout55, apex_height=0.2698, speed=2.877, pitch=0.0, pitch_rate=math.radians(-168.3),
                         period=2)
    radius = summaries["poulakakis2006/two_flight_bound"]["spectral_radius"]
    assert radius == pytest.approx(np.max(np.abs(g.multipliers[~g.trivial])), rel=1e-9) and radius < 1
    low, high, unit = summaries["poulakakis2006/bound_branches"]["stable_speed_range"]
    assert unit == "m/s" and low < 2.877 < high
    window = summaries["cheetah_bound/pronk_reduction_pantograph"]["stable_inertia_range"]
    assert 1.0 < window[0] < 1.05 and 1.35 < window[1] < 1.5
    saved = leglab.load(tmp_path / "cheetah_bound" / "touchdown_angles.nc")
    assert saved.attrs["method"] == "gait" and (saved.converged.values >= 0).all()
    assert summaries["cheetah_bound/robustness"]["mfpt"] >= 1
    with pytest.raises(ValueError, match="kind must be one of"):
        bad = tmp_path / "bad.toml"
        bad.write_text('title = "x"\nfigure = "y"\n[quadruped]\n[[quadruped_figures]]\nname = "a"\nkind = "fig"\n')
        load_experiment(bad)


_TOML = """title = "t"
figure = "none"
[model]
leg = "telescopic"
rest_length = 1.0
stiffness = 20000.0
mass = 80.0
angle_of_attack_deg = 68.0
[[maps]]
name = "a"
sweep = { angle_of_attack_deg = [60.0, 70.0, 10] }
fixed = { speed = 5.0 }
"""


@pytest.mark.parametrize("old, new, match", [
    ("mass = 80.0", "mass = true", r"t\.model\.mass must be a number; got True \(bool\)"),
    ("stiffness = 20000.0", 'stiffness = "20000"', r"t\.model\.stiffness must be a number; got '20000' \(str\)"),
    ("[60.0, 70.0, 10]", "[60.0, 70.0, 10.5]", r"t\.maps\[0\] \(a\)\.sweep\.angle_of_attack_deg\[2\] \(num\) must be an integer; got 10\.5"),
    ("[60.0, 70.0, 10]", '[60.0, "70", 10]', r"sweep\.angle_of_attack_deg\[1\] \(stop\) must be a number"),
    ("fixed = { speed = 5.0 }", "fixed = { speed = false }", r"t\.maps\[0\] \(a\)\.fixed\.speed must be a number"),
    ('name = "a"', 'name = "a"\nnmae = "b"', r"t\.maps\[0\] \(a\): unknown key 'nmae'; did you mean 'name'\?"),
    ('name = "a"', 'name = "a"\noptions = { max_steps = 25.5 }', r"options\.max_steps must be an integer; got 25\.5"),
])
def test_toml_values_are_checked_not_coerced(tmp_path, old, new, match):
    """A config file's true (1 kg), "20000" (a string), 10.5 points (10) or a misspelt key
    (ignored) each ran before; now each is refused, naming where it stands."""
    path = tmp_path / "t.toml"
    assert old in _TOML
    path.write_text(_TOML.replace(old, new))
    with pytest.raises(ValueError, match=match):
        load_experiment(path)
    path.write_text(_TOML)
    assert load_experiment(path).expand()[0].sweep["angle_of_attack"].size == 10
