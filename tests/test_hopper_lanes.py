"""The hopper's DOP853 step in SIMD lanes (leglab.control._hopper_lanes) against the scalar
step (leglab.control._dop853_hopper.rk_step): the same numbers, bit for bit."""

import math

import numpy as np
import pytest

import leglab
from leglab.control import closest_seed_hopper, run
from leglab.control import _dop853_hopper as rk
from leglab.control import _hopper_lanes as lanes
from leglab.control import _kernels as k
from leglab.control import _layout as H
from leglab.control._dynamics import hopper_rhs_call

LANES = H.LANES


def _phases(hopper, steps=12):
    """The rows, tables and start states of a run's flights and stances, as the phase kernel
    was called with them."""
    kernel = k.integrate_phase

    class Record:
        calls = []

        def __getattr__(self, name):  # (the kernel's own attributes: its compile notice asks them)
            return getattr(kernel, name)

        def __call__(self, p, aux, y0, *rest):
            self.calls.append((p.copy(), aux.copy(), y0.copy()))
            return kernel(p, aux, y0, *rest)

    k.integrate_phase = Record()
    try:
        run(hopper, 0.155, 1.0, steps=steps)
    finally:
        k.integrate_phase = kernel
    return Record.calls


HOPPERS = {
    "closest": closest_seed_hopper(),
    "leg damper, sweep": closest_seed_hopper(damper="leg", stance_motor="sweep"),
    "motor off in stance": closest_seed_hopper(stance_motor="off"),
    "telescopic": closest_seed_hopper(leg=leglab.Telescopic(0.16, 5000.0)),
    "power law": closest_seed_hopper(leg=leglab.PowerLaw(0.16, 5000.0, 1.3)),
}
KERNELS = {leglab.Pantograph: lanes.rk_lanes_stance_pantograph, leglab.Telescopic: lanes.rk_lanes_stance_telescopic,
           leglab.PowerLaw: lanes.rk_lanes_stance_power_law}


@pytest.mark.parametrize("phase", [H.FLIGHT, H.STANCE])
@pytest.mark.parametrize("name", list(HOPPERS))
def test_lanes_step_as_the_scalar_step(name, phase):
    """LANES phases of a run (flights across the swing's end, stances replaying their table,
    each lane its own row, state, time and step size) stepped in the lanes equal the scalar
    step, every stage and the new state."""
    hopper = HOPPERS[name]
    calls = [c for c in _phases(hopper) if c[0][H.PHASE] == phase]
    assert len(calls) >= 2  # (a hopper that falls after a few steps still has rows of both phases)
    rng = np.random.default_rng(phase)
    lin, lout = np.zeros(H.LANE_IN.width * LANES), np.zeros(H.LANE_OUT.width * LANES)
    expected = []
    T = math.sqrt(hopper.touchdown_length / hopper.gravity)
    for lane in range(LANES):
        p, aux, y0 = calls[lane % len(calls)]
        y = y0 * (1.0 + 1e-3 * rng.standard_normal(y0.size))
        t, h = rng.uniform(0.0, 0.8) * T, rng.uniform(1e-4, 3e-2) * T
        K, y_new = np.zeros((16, H.STATE_SIZE)), np.zeros(H.STATE_SIZE)
        K[0] = hopper_rhs_call(p, aux, t, *y)
        rk.rk_step(p, aux, t, y, h, K, y_new)
        expected.append((K[1:H.N_EVALS + 1].copy(), y_new.copy()))
        lanes.set_lane(p, y, h, K[0], lin, lane)
        lanes.set_commands(p, aux, t, h, lin, lane)
    kernel = lanes.rk_lanes_flight if phase == H.FLIGHT else KERNELS[type(hopper.leg)]
    kernel(lin, lout, np.zeros(1))
    for lane, (K, y_new) in enumerate(expected):
        got = lout[(H.LOUT_K + np.arange(H.STATE_SIZE * H.N_EVALS)) * LANES + lane].reshape(H.N_EVALS, -1)
        np.testing.assert_array_equal(got, K)
        np.testing.assert_array_equal(lout[(H.LOUT_Y_NEW + np.arange(H.STATE_SIZE)) * LANES + lane], y_new)
    if phase == H.FLIGHT:  # (the lanes' steps cross the swing's end: both sides of the kink)
        swing = [calls[lane % len(calls)][0][H.T_SWING] for lane in range(LANES)]
        assert any(s > 0 for s in swing)
