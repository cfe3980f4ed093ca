"""The model interface (leglab.Model): the runner and the hopper implement it, and the
analyses work on any model through it, a model written here included."""

import math

import numpy as np
import pytest

import leglab
from leglab.control import closest_seed_hopper, run
from leglab.model import Model, Quantity, SectionMap, check_model, implementation, register
from reference import reference_for

CHEETAH = leglab.SpringMass(leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1),
                            0.5, math.radians(65))


class LinearMap:
    """A model written from scratch: u' = u* + A (u - u*) on a 3-coordinate section, falling
    where the first coordinate leaves (0, 10).  Its gait is u*, its multipliers A's
    eigenvalues: a closed form for the generic Newton."""

    section = (Quantity("apex_height", "m", "height", 0.0, 10.0), Quantity("speed", "m/s", "speed"),
               Quantity("pitch", "rad", "pitch", -1.0, 1.0))
    parameters = {"gain": Quantity("gain", "1", "scales A", 0.0, 2.0)}
    conservative = False
    section_is_state = True

    def __init__(self, gain=1.0):
        self.gain = gain
        self.A = gain * np.array([[0.5, 0.2, 0.0], [-0.1, 0.3, 0.1], [0.0, 0.4, -0.6]])
        self.fixed = np.array([1.5, 4.0, 0.05])

    def replace(self, **changes):
        return LinearMap(changes.get("gain", self.gain))

    def section_map(self, states, *, steps=1):
        u = np.array(states, dtype=float)
        status = np.zeros(len(u), np.int8)
        done = np.zeros(len(u), np.int64)
        for _ in range(steps):
            u = self.fixed + (u - self.fixed) @ self.A.T
            fell = ~((u[:, 0] > 0) & (u[:, 0] < 10)) & (status == 0)
            status[fell] = int(leglab.StepStatus.FELL_SLOWED)
            done += status == 0
        u[status != 0] = np.nan
        return SectionMap(u, status, done)


class Proxy:
    """A runner seen through the interface alone (no class the registry knows): the generic
    algorithms run on it."""

    def __init__(self, runner):
        self.runner = runner

    section = leglab.SpringMass.section
    section_is_state = True
    conservative = property(lambda self: self.runner.conservative)
    parameters = property(lambda self: self.runner.parameters)

    def replace(self, **changes):
        return Proxy(self.runner.replace(**changes))

    def section_map(self, states, *, steps=1):
        return self.runner.section_map(states, steps=steps, rtol=1e-12, atol=1e-14)

    def energy(self, apex_height, speed):
        return self.runner.energy(apex_height, speed)


def test_the_runner_and_the_hopper_are_models():
    for model in (CHEETAH, closest_seed_hopper(), LinearMap(), Proxy(CHEETAH)):
        assert isinstance(model, Model) and check_model(model) is model
    assert [q.name for q in CHEETAH.section] == ["apex_height", "speed"]
    assert CHEETAH.parameters["angle_of_attack"].unit == "rad"
    assert {"k10", "nu2", "d14", "preload"} <= set(CHEETAH.parameters)
    hopper = closest_seed_hopper()
    assert hopper.section_is_state is False and hopper.conservative is False
    assert {"kp", "rotational_damping"} <= set(hopper.parameters)
    with pytest.raises(TypeError, match=r"must be a leglab.Model .* which has no section, .*section_map"):
        check_model(object())


def test_quantities_name_their_value_and_range():
    q = CHEETAH.parameters["angle_of_attack"]
    assert q.check(1.0) == 1.0
    with pytest.raises(ValueError, match=r"angle_of_attack must be in \(0, 1\.5708\) rad; got 2"):
        q.check(2.0)
    with pytest.raises(TypeError, match="angle_of_attack must be a number"):
        q.check(True)
    assert Quantity("d", "N·s/m", "damping", 0.0, math.inf, "low").range == "[0, inf) N·s/m"


def test_replace_takes_the_legs_parameters_by_name():
    stiffer = CHEETAH.replace(k10=700.0, angle_of_attack=1.2)
    assert stiffer.leg.k10 == pytest.approx(700.0) and stiffer.angle_of_attack == 1.2
    assert stiffer.leg.nu2 == CHEETAH.leg.nu2
    with pytest.raises(ValueError, match="'exponent' does not apply to a Pantograph leg"):
        CHEETAH.replace(exponent=1.5)
    hopper = closest_seed_hopper().replace(kp=0.07)
    assert hopper.controller.kp == 0.07


def test_the_runners_section_map_is_the_reference_step():
    """One step of the section map against the SciPy reference (tests/reference.py), and
    three steps against three chained reference steps; a start below the touchdown height
    falls with its status."""
    starts = np.array([[0.16, 1.5], [0.15, 1.7], [0.10, 1.5]])
    one = CHEETAH.section_map(starts, steps=1)
    for k in (0, 1):
        ref = reference_for(CHEETAH, *starts[k], rtol=1e-12, atol=1e-14)
        assert one.states[k] == pytest.approx([ref["apex_height"], ref["speed"]], abs=1e-8)
    assert one.status[2] == leglab.StepStatus.APEX_BELOW_TOUCHDOWN and np.isnan(one.states[2]).all()
    three = CHEETAH.section_map(starts[:1], steps=3)
    y, v = starts[0]
    for _ in range(3):
        ref = reference_for(CHEETAH, y, v, rtol=1e-12, atol=1e-14)
        y, v = ref["apex_height"], ref["speed"]
    assert three.states[0] == pytest.approx([y, v], abs=1e-8) and three.steps[0] == 3


def test_the_hoppers_section_map_is_its_run():
    hopper = closest_seed_hopper()
    m = hopper.section_map(np.array([[0.155, 1.0], [0.157, 1.02]]), steps=3)
    for k, (y, v) in enumerate([(0.155, 1.0), (0.157, 1.02)]):
        steps = run(hopper, y, v, steps=4).steps  # (its first row: the start)
        assert m.states[k] == pytest.approx([float(steps.apex_height[-1]), float(steps.speed[-1])],
                                            abs=1e-12)
    assert (m.steps == 3).all() and (m.status == 0).all()


def test_a_model_written_here_gets_its_gait_and_multipliers():
    """The generic Newton on a model the registry does not know: the closed-form fixed point
    and A's eigenvalues, from a guess away from it."""
    model = LinearMap()
    gait = leglab.find_gait(model, 2.0, 3.5, pitch=0.2)
    assert gait.status == "converged"
    np.testing.assert_allclose(gait.coordinates, model.fixed, atol=1e-10)
    assert gait.state["pitch"] == pytest.approx(0.05, abs=1e-10)
    exact = np.linalg.eigvals(model.A)
    assert np.sort_complex(gait.multipliers) == pytest.approx(np.sort_complex(exact), abs=1e-7)
    assert gait.stable == bool(np.all(np.abs(exact) < 1)) and not gait.trivial.any()
    unstable = leglab.find_gait(model.replace(gain=1.9), 2.0, 3.5, pitch=0.2)
    assert unstable.status == "converged" and not unstable.stable
    with pytest.raises(ValueError, match="missing: pitch"):
        leglab.find_gait(model, 2.0, 3.5)
    with pytest.raises(ValueError, match=r"pitch must be in \(-1, 1\) rad; got 3"):
        leglab.find_gait(model, 2.0, 3.5, pitch=3.0)
    with pytest.raises(ValueError, match="first period .* falls"):
        leglab.find_gait(model.replace(gain=1.9), 9.99, 40.0, pitch=0.0)


def test_the_generic_newton_finds_the_compiled_runners_gait():
    """The runner seen through the interface alone (differences of its section map, the energy
    level as an equation) against the compiled Newton (variational equations): the same gait,
    the same multipliers, one of them the trivial 1."""
    compiled = leglab.find_gait(CHEETAH, 0.1473, 1.581)
    generic = leglab.find_gait(Proxy(CHEETAH), 0.1473, 1.581)
    assert generic.status == "converged" and generic.residual < 1e-10
    assert generic.apex_height == pytest.approx(compiled.apex_height, abs=1e-10)
    assert generic.speed == pytest.approx(compiled.speed, abs=1e-10)
    assert float(CHEETAH.energy(generic.apex_height, generic.speed)) == pytest.approx(
        float(CHEETAH.energy(0.1473, 1.581)), abs=1e-9)
    assert generic.trivial.sum() == 1 and generic.multipliers[generic.trivial][0] == pytest.approx(1, abs=1e-5)
    lam = generic.multipliers[~generic.trivial][0]
    assert lam == pytest.approx(compiled.multipliers[~compiled.trivial][0], abs=1e-6)
    assert generic.stable and generic.multiplier_error < 1e-5


def test_a_registered_implementation_is_taken_for_subclasses_too():
    class Special(LinearMap):
        pass

    calls = []

    @register("find_gait", Special)
    def special(model, apex_height, speed, **kw):
        calls.append((apex_height, speed))
        return "special"

    assert implementation("find_gait", Special()) is special
    assert implementation("find_gait", LinearMap()) is None
    assert leglab.find_gait(Special(), 2.0, 3.5, pitch=0.1) == "special" and calls == [(2.0, 3.5)]
    assert implementation("find_gait", closest_seed_hopper()) is not None


def test_a_map_of_any_model_counts_its_steps():
    """stability_map of a model written here: its steps and final states against the map
    iterated in NumPy, the swept parameter and start coordinate on the axes, with units."""
    model = LinearMap()
    gains, pitches = np.linspace(0.5, 1.9, 8), np.array([-0.5, 0.0, 0.5])
    ds = leglab.stability_map(model, {"gain": gains, "pitch": pitches}, apex_height=2.0, speed=3.5,
                              max_steps=30)
    assert ds["gain"].attrs["units"] == "1" and ds["final_pitch"].attrs["units"] == "rad"
    assert ds.attrs["complete"] == 1 and ds.attrs["fixed_speed"] == 3.5
    for i, g in enumerate(gains):
        m = model.replace(gain=g)
        for j, p in enumerate(pitches):
            u, steps = np.array([2.0, 3.5, p]), 0
            while steps < 30:
                u = m.fixed + m.A @ (u - m.fixed)
                if not 0 < u[0] < 10:
                    break
                steps += 1
            assert ds["steps"].values[i, j] == steps
            if steps == 30:
                assert ds["final_pitch"].values[i, j] == pytest.approx(u[2], abs=1e-12)
            else:
                assert ds["status"].values[i, j] == leglab.StepStatus.FELL_SLOWED
    assert (ds["steps"].values < 30).any() and (ds["steps"].values == 30).any()


def test_a_map_through_the_interface_equals_the_runners_compiled_map():
    sweep = {"angle_of_attack": np.radians([60.0, 63.0, 65.0, 68.0]), "k10": np.array([400.0, 500.0, 700.0])}
    compiled = leglab.stability_map(CHEETAH, sweep, speed=1.5)
    generic = leglab.stability_map(Proxy(CHEETAH), sweep, apex_height=0.16, speed=1.5)
    np.testing.assert_array_equal(generic["steps"].values, compiled["steps"].values)
    np.testing.assert_array_equal(generic["status"].values, compiled["status"].values)


@pytest.mark.parametrize("kwargs, match", [
    (dict(sweep={"gian": [0.5, 1.0]}, apex_height=2.0, speed=3.5, start={"pitch": 0.0}),
     r"'gian' is neither a parameter of this model nor a coordinate of its section; valid names: gain"),
    (dict(sweep={"gain": [0.5, 1.0]}, apex_height=2.0, speed=3.5),
     r"the map's start needs every coordinate of the section; give pitch"),
    (dict(sweep={"pitch": [0.0, 0.1]}, apex_height=2.0, speed=3.5, start={"pitch": 0.0}),
     r"pitch is given both as a fixed value"),
    (dict(sweep={"gain": [0.5, 3.0]}, apex_height=2.0, speed=3.5, start={"pitch": 0.0}),
     r"gain must be in \(0, 2\) 1; got 3"),
    (dict(sweep={"gain": [0.5, 1.0]}, apex_height=2.0, speed=3.5, start={"pitch": 0.0}, method="apex_map"),
     r"method must be one of \('steps_to_fall', 'gait'\) for a LinearMap"),
    (dict(sweep={"gain": [0.5, 1.0]}, apex_height=2.0, speed=3.5, start={"pitch": 0.0}, samples=10),
     r"samples=10 applies to a SpringMass's map, not to a LinearMap's"),
    (dict(sweep={"gain": [0.5, 1.0]}, apex_height=2.0, speed=3.5, start={"pitch": 0.0}, rtol=1e-8),
     r"rtol and atol apply to the steps_to_fall map of a model whose section_map takes them"),
])
def test_a_map_of_any_model_refuses_bad_input_before_any_work(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        leglab.stability_map(LinearMap(), **kwargs)
    with pytest.raises(ValueError, match="start= applies to a model whose section has more"):
        leglab.stability_map(CHEETAH, {"k10": [400.0, 500.0]}, speed=1.5, start={"pitch": 0.0})


def test_steps_to_fall_of_any_model_counts_its_section_maps_steps():
    model = LinearMap()
    one = leglab.steps_to_fall(model, 2.0, 3.5, max_steps=30, pitch=0.2)
    assert one.steps == 30 and one.status == leglab.StepStatus.OK
    np.testing.assert_allclose(one.state, model.section_map(np.array([[2.0, 3.5, 0.2]]), steps=30).states[0])
    batch = leglab.steps_to_fall(model.replace(gain=1.9), 2.0, 3.5, max_steps=30, pitch=np.array([-0.5, 0.0, 0.5]))
    ds = leglab.stability_map(model, {"gain": [1.9], "pitch": [-0.5, 0.0, 0.5]}, apex_height=2.0, speed=3.5,
                              max_steps=30)
    np.testing.assert_array_equal(batch.steps, ds["steps"].values[0])
    with pytest.raises(ValueError, match="missing: pitch"):
        leglab.steps_to_fall(model, 2.0, 3.5)
    with pytest.raises(ValueError, match="pitch is not a coordinate of a runner's section"):
        leglab.steps_to_fall(CHEETAH, 0.16, 1.5, pitch=0.0)
    # the runner through the interface alone: the runner's own counts
    y = np.linspace(0.15, 0.2, 7)
    assert (leglab.steps_to_fall(Proxy(CHEETAH), y, 1.5).steps == leglab.steps_to_fall(CHEETAH, y, 1.5).steps).all()
