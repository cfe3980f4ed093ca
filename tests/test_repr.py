"""Result objects print as a summary that fits a screen: key numbers and statuses, arrays as
their size and range (as xarray's and SciPy's OptimizeResult's do), never every sample."""

import math

import numpy as np
import pytest

import leglab
from leglab.control import closest_seed_hopper, run

CHEETAH = leglab.SpringMass(leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1),
                            0.5, math.radians(65))


def fits_a_screen(text, lines=20, width=110):
    rows = text.splitlines()
    assert len(rows) <= lines, text
    assert max(len(r) for r in rows) <= width, text


@pytest.fixture(scope="module")
def gait():
    return leglab.find_gait(CHEETAH, 0.1473, 1.581)


def test_fixed_points_print_their_points_not_their_samples():
    fp = leglab.fixed_points(CHEETAH, float(CHEETAH.energy(0.16, 1.5)), samples=200)
    text = repr(fp)
    fits_a_screen(text)
    assert "2 fixed points" in text and f"{fp[0].apex_height:.6g}" in text
    assert "stable" in text and "unstable" in text and "200 samples" in text
    m = repr(fp.samples)
    fits_a_screen(m)
    reversed_ = int(np.count_nonzero(fp.samples.status == leglab.StepStatus.REVERSED))
    assert reversed_ > 0 and f"REVERSED {reversed_}" in m


def test_batches_print_their_statuses_and_ranges():
    y = np.linspace(0.15, 0.3, 500)
    fall = leglab.steps_to_fall(CHEETAH, y, 1.5)
    text = repr(fall)
    fits_a_screen(text)
    ok = int(np.count_nonzero(fall.status == leglab.StepStatus.OK))
    assert "a batch of 500" in text and f"OK {ok}" in text
    assert f"[{fall.steps.min():.6g}, {fall.steps.max():.6g}]" in text
    step = leglab.step(CHEETAH, y, 1.5)
    fits_a_screen(repr(step))
    finite = step.apex_height[np.isfinite(step.apex_height)]
    assert f"{finite.max():.6g}" in repr(step)
    single = leglab.step(CHEETAH, 0.16, 1.5)  # a scalar result keeps its fields
    assert repr(single).startswith("StepResult(status=<StepStatus.OK: 0>, apex_height=")


def test_trajectories_branches_and_runs_are_summarised(gait):
    tr = leglab.simulate(CHEETAH, gait.apex_height, gait.speed, steps=5)
    fits_a_screen(repr(tr))
    assert f"{tr.time.size} samples" in repr(tr) and "5 steps" in repr(tr)
    branch = leglab.continue_gait(gait, CHEETAH, "angle_of_attack", math.radians(67))
    text = repr(branch)
    fits_a_screen(text)
    assert f"{len(branch)} gaits" in text
    for b in branch.bifurcations:
        assert f"{b.kind} at angle_of_attack = {b.value:.6g}" in text
    result = run(closest_seed_hopper(), 0.155, 1.0, steps=3)
    fits_a_screen(repr(result))
    assert "3 steps, OK" in repr(result)
