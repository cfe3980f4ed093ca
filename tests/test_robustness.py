"""Basins, basin extent, rough ground and the gait sensitivity norm, against the fixed-energy
apex map, step-by-step recomputations with leglab.step and closed forms of the estimators."""

import math

import numpy as np
import pytest

import leglab
from leglab.sweep import robust_blocks

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
ENERGY = float(SLIP.energy(1.0, 5.0))


@pytest.fixture(scope="module")
def gait():
    return leglab.find_gait(SLIP, 0.94, float(SLIP.speed_at(0.94, ENERGY)))


@pytest.fixture(scope="module")
def column():
    """Starts at 5 m/s from 0.93 to 1.4 m: a basin along the apex height."""
    return leglab.basin(SLIP, np.linspace(0.93, 1.4, 48), [5.0], max_steps=60, progress=False)


def test_settled_starts_sit_on_the_stable_fixed_point_of_their_energy(column):
    """A conservative runner keeps its start's energy: where it settles is fixed_points'
    stable gait at that energy."""
    settled = np.flatnonzero(column.outcome.values[:, 0] == 1)
    assert settled.size > 5
    for i in settled[::4]:
        y0 = float(column.apex_height[i])
        fp = leglab.fixed_points(SLIP, float(SLIP.energy(y0, 5.0)))
        assert len(fp.stable) == 1
        assert float(column.final_apex_height[i, 0]) == pytest.approx(fp.stable[0].apex_height,
                                                                      abs=1e-3)


def test_falls_and_settling_agree_with_single_steps(column):
    """Steps before a fall equal steps_to_fall's; settle_steps recomputed with leglab.step."""
    for i in range(0, 48, 6):
        y0 = float(column.apex_height[i])
        ref = leglab.steps_to_fall(SLIP, y0, 5.0, max_steps=60)
        assert int(column.steps[i, 0]) == ref.steps
        if column.outcome.values[i, 0] == 0:
            assert int(column.status[i, 0]) == ref.status.value
        if column.outcome.values[i, 0] != 1:
            continue
        ys, vs = [y0], [5.0]
        for _ in range(60):
            r = leglab.step(SLIP, ys[-1], vs[-1])
            ys.append(r.apex_height)
            vs.append(r.speed)
        ys, vs = np.array(ys), np.array(vs)
        off = np.maximum(np.abs(ys - ys[-1]) / 1e-3, np.abs(vs - vs[-1]) / (1e-3 * vs[-1])) > 1
        expected = int(np.flatnonzero(off)[-1] + 1) if off.any() else 0
        assert int(column.settle_steps[i, 0]) == expected


def test_basin_extent_reaches_up_to_the_unstable_gait(gait):
    """At fixed energy the stable gait's basin ends above at the unstable fixed point of the
    1-D apex map (fixed_points), and reaches down to the touchdown height."""
    extent = leglab.basin_extent(SLIP, gait)
    unstable = [p for p in leglab.fixed_points(SLIP, ENERGY) if not p.stable]
    assert len(unstable) == 1
    assert abs(extent.highest - unstable[0].apex_height) <= extent.resolution
    assert extent.lowest == SLIP.touchdown_height
    assert extent.up == pytest.approx(extent.highest - gait.apex_height, abs=1e-12)


def test_rough_ground_runs_match_a_step_by_step_recomputation():
    """The same terrain heights, walked with leglab.step: a step over ground at h is the
    level-ground step from the apex height above h."""
    sigma, trials, cap, seed = 0.02, 12, 30, 3
    runs = leglab.rough_ground(SLIP, (1.0, 5.0), sigma=sigma, trials=trials, max_steps=cap,
                               seed=seed)
    rows, _ = leglab.runner.pack_models([SLIP])
    rng = np.random.default_rng(robust_blocks._seed(rows[0], 1.0, 5.0, seed))
    heights = rng.normal(0.0, sigma, (cap, trials)).T  # step by step, every run's next height
    for t in range(trials):
        Y, V, steps = 1.0, 5.0, cap
        for k in range(cap):
            if Y - heights[t, k] < SLIP.touchdown_height:  # the foot is in the ground
                steps = k
                break
            r = leglab.step(SLIP, Y - heights[t, k], V)
            if r.status != leglab.StepStatus.OK:
                steps = k
                break
            Y, V = r.apex_height + heights[t, k], r.speed
        assert int(runs.steps[t]) == steps
    assert 0 < runs.attrs["fall_fraction"] <= 1


def test_first_passage_estimate_and_interval():
    """Runs whose fall probability per step is exactly p (geometric, capped): the estimate
    is the exact MLE and its 95 % interval covers the true MFPT (1 - p) / p."""
    rng = np.random.default_rng(1)
    p, cap = 0.05, 60
    steps = np.minimum(rng.geometric(p, 4000) - 1, cap)
    fell = steps < cap
    mfpt, low, high = robust_blocks.first_passage(steps, fell)
    attempts = steps.sum() + fell.sum()
    assert mfpt == pytest.approx(attempts / fell.sum() - 1, rel=1e-12)
    assert low < (1 - p) / p < high and high - low < 2.0
    mfpt0, low0, high0 = robust_blocks.first_passage(np.full(10, cap), np.zeros(10, bool))
    assert mfpt0 == math.inf and high0 == math.inf and low0 == pytest.approx(
        (10 * cap) / (-math.log(0.025)) - 1, rel=1e-9)


def test_level_ground_never_falls_from_the_gait(gait):
    runs = leglab.rough_ground(SLIP, gait, sigma=1e-9, trials=50, max_steps=40)
    assert runs.attrs["fall_fraction"] == 0 and runs.attrs["mfpt"] == math.inf


def test_gait_sensitivity_norm_against_disturbed_runs(gait):
    """sqrt(Σ |z_k - z_∞|²) / ε of simulated runs after a small push or ground step, with
    z_∞ the gait the runner settles on (a conservative runner keeps the new energy), from
    runs disturbed by ±ε (the central difference cancels the map's curvature, large this
    close to the touchdown height).  ε is large enough that the integrator's energy drift
    over a run (rtol 1e-10) stays far below the disturbance's own energy."""
    norms = leglab.gait_sensitivity(gait)
    eps = 1e-4

    def deviations(y0, v0):
        ys, vs = [y0], [v0]
        for _ in range(60):
            r = leglab.step(SLIP, ys[-1], vs[-1])
            ys.append(r.apex_height)
            vs.append(r.speed)
        return np.column_stack([np.array(ys[1:]) - ys[-1], np.array(vs[1:]) - vs[-1]])

    for name, (dy, dv) in {"push": (0.0, 1.0), "ground_height": (-1.0, 0.0)}.items():
        plus = deviations(gait.apex_height + eps * dy, gait.speed + eps * dv)
        minus = deviations(gait.apex_height - eps * dy, gait.speed - eps * dv)
        simulated = float(np.sqrt(np.sum(((plus - minus) / (2 * eps)) ** 2)))
        assert simulated == pytest.approx(norms[name], rel=2e-3)


def test_basin_and_rough_ground_maps_resume_from_a_checkpoint(tmp_path):
    sweep = {"angle_of_attack": np.radians([66.0, 67.0, 68.0, 69.0])}
    kw = dict(method="rough_ground", sigma=0.01, trials=20, max_steps=30, speed=5.0,
              progress=False)
    first = leglab.stability_map(SLIP, sweep, checkpoint=tmp_path / "r.nc", **kw)
    again = leglab.stability_map(SLIP, sweep, checkpoint=tmp_path / "r.nc", **kw)
    np.testing.assert_array_equal(first.mfpt, again.mfpt)
    assert np.all(first.mfpt_low <= first.mfpt) and np.all(first.mfpt <= first.mfpt_high)


@pytest.mark.parametrize("call, match", [
    (lambda g: leglab.rough_ground(SLIP, g, sigma=-0.01), r"sigma must be in \(0, 1\] m"),
    (lambda g: leglab.rough_ground(SLIP, g, sigma=0.01, trials=0), r"trials must be an integer in \[1"),
    (lambda g: leglab.rough_ground(SLIP, "gait", sigma=0.01), "start must be a Gait"),
    (lambda g: leglab.basin_extent(SLIP.replace(mass=70.0), g), "gait belongs to another model"),
    (lambda g: leglab.basin(SLIP, [1.0, 1.1], [5.0], max_steps=3), "max_steps must be >= 4"),
    (lambda g: leglab.stability_map(SLIP, {"speed": [4.0, 5.0]}, method="rough_ground"),
     "needs sigma"),
])
def test_bad_input(gait, call, match):
    with pytest.raises(ValueError, match=match):
        call(gait)


def test_tolerance_samples_match_designs_built_by_hand():
    """The fraction of designs within k10% ± 10 % and α0 ± 2° that run 25 steps, against the
    same samples built as Pantograph legs (spring stiffness scaled: the force is linear in
    it) and run one by one with steps_to_fall."""
    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    cheetah = leglab.SpringMass(leg, 0.5, math.radians(65))
    tol = {"k10": 0.1, "angle_of_attack": math.radians(2)}
    ds = leglab.stability_map(cheetah, {"angle_of_attack": np.radians([64.0, 66.0])},
                              method="tolerance", tolerances=tol, trials=40, speed=1.5,
                              progress=False, seed=5)
    for i, a in enumerate(np.radians([64.0, 66.0])):
        row = cheetah.replace(angle_of_attack=a).pack()
        u = np.random.default_rng(robust_blocks._seed(row, 0.16, 1.5, 5)).uniform(-1, 1, (40, 2))
        ran = 0
        for du_alpha, du_k in u:  # sorted names: angle_of_attack, k10
            sample = cheetah.replace(
                angle_of_attack=a + tol["angle_of_attack"] * du_alpha,
                leg=leglab.Pantograph(0.16, 0.5, 0.1, leg.spring_stiffness * (1 + 0.1 * du_k)))
            ran += leglab.steps_to_fall(sample, 0.16, 1.5).steps == 25
        assert float(ds.robust_fraction[i]) == ran / 40
    assert 0 < float(ds.robust_fraction.max()) < 1
    with pytest.raises(ValueError, match="tolerance 'nu2' is not supported"):
        leglab.stability_map(cheetah, {"speed": [1.5]}, method="tolerance", tolerances={"nu2": 0.1})
    with pytest.raises(ValueError, match=r"tolerances\['k10'\] must be in \[0, 0.9\)"):
        leglab.stability_map(cheetah, {"speed": [1.5]}, method="tolerance", tolerances={"k10": 2.0})


def test_design_search_and_comparison_with_robustness():
    """The surviving area is part of the stable area; a design's own gait gets its basin
    extent and MFPT where it has a stable gait."""
    from leglab.design import compare_designs, search_pantograph

    kw = dict(alpha_deg=np.linspace(55, 80, 8), k10=np.linspace(300, 1500, 8))
    plain = search_pantograph([0.5], [0.1], [0.0, 0.02], speed=1.5, **kw)
    robust = search_pantograph([0.5], [0.1], [0.0, 0.02], speed=1.5, **kw,
                               tolerances={"k10": 0.1, "angle_of_attack": math.radians(2)})
    assert np.all(robust.stable_fraction <= plain.stable_fraction)
    assert robust.attrs["objective"].startswith("stable area surviving")
    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    ds = compare_designs({"cheetah": leglab.SpringMass(leg, 0.5, math.radians(65))}, [1.5],
                         robustness=True, trials=100, **kw)
    cheetah = leglab.SpringMass(leg, 0.5, math.radians(65))
    energy = float(cheetah.energy(0.16, 1.5))  # the start apex y0 = L0 at 1.5 m/s
    gait = leglab.find_gait(cheetah, 0.1473, float(cheetah.speed_at(0.1473, energy)))
    extent = leglab.basin_extent(cheetah, gait)
    assert float(ds.basin_extent[0, 0]) == pytest.approx(extent.up + extent.down, abs=1e-6)
    assert float(ds.mfpt[0, 0]) > 1


def test_controlled_hopper_on_rough_ground():
    """Each run walks its own patch terrain: the first run, rebuilt with the same generator
    and run directly, falls after the same steps; near-level ground never falls."""
    from leglab.control import studies
    from leglab.control.hopper import run

    hopper = studies.closest_seed_hopper()
    runs = leglab.rough_ground(hopper, studies.START, sigma=0.01, trials=3, max_steps=15, seed=2)
    rng = np.random.default_rng(2)
    x = np.arange(0.5 * 0.16, 15 * 4.0 * 0.16 + 2.0, 0.16)
    z = np.clip(rng.normal(0.0, 0.01, x.size), -0.5 * hopper.touchdown_length,
                0.5 * hopper.touchdown_length)
    direct = run(hopper.replace(terrain=leglab.Terrain.steps(x, np.diff(np.r_[0.0, z]))),
                 *studies.START, steps=15)
    expected = 15 if direct.survived else int((direct.steps["status"].values == 0).sum())
    assert int(runs.steps[0]) == min(expected, 15 if direct.survived else 14)
    calm = leglab.rough_ground(hopper, studies.START, sigma=1e-7, trials=2, max_steps=10)
    assert calm.attrs["fall_fraction"] == 0


def test_recovery_steps_follow_the_nontrivial_multiplier(gait):
    """A small push: the deviation from the gait the runner settles on shrinks by |λ| per
    step (λ the non-trivial multiplier, from the eigen-decomposition of the linearised map),
    so the settling step is the first k with |c_k| λ^k within the tolerance, to one step."""
    from leglab.stability.gaits import _difference_jacobian

    J, _ = _difference_jacobian(SLIP, gait.apex_height, gait.speed, 1)
    w, V = np.linalg.eig(J)
    k1 = int(np.argmin(np.abs(w - 1.0)))
    lam = float(np.real(w[1 - k1]))
    push, tol = 1e-3, 1e-8
    coeff = np.real(np.linalg.solve(V, [0.0, push]))[1 - k1] * np.real(V[:, 1 - k1])
    scale = np.array([tol * SLIP.touchdown_length, tol * gait.speed])
    predicted = next(k for k in range(1, 200) if np.all(np.abs(coeff * lam ** k) <= scale))
    steps = leglab.recovery_steps(gait, push=push, tol=tol)
    assert abs(steps - predicted) <= 1
    assert leglab.recovery_steps(gait, ground=0.5) == -1  # a 50 cm step: it falls


def test_ctrl_c_keeps_the_rough_ground_runs_censored_where_they_got_to(gait, monkeypatch):
    calls = {"n": 0}
    original = robust_blocks.one_step

    def stopping(*args):
        calls["n"] += 1
        if calls["n"] > 12:
            raise KeyboardInterrupt
        return original(*args)

    monkeypatch.setattr(robust_blocks, "one_step", stopping)
    with pytest.warns(leglab.InterruptedSweepWarning, match="censored at 12 steps"):
        runs = leglab.rough_ground(SLIP, gait, sigma=0.01, trials=300, max_steps=100)
    assert runs.attrs["interrupted"] == 1 and runs.attrs["max_steps"] == 12
    assert runs.sizes["trial"] == 300 and int(runs.steps.max()) == 12
    assert 0 < runs.attrs["fall_fraction"] < 1 and np.isfinite(runs.attrs["mfpt"])
