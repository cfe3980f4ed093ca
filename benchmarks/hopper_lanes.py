"""The controlled hopper's DOP853 step in SIMD lanes against the scalar step, per step.

Takes the flights and stances of a 12-step run of the closest configuration (their rows,
tables and start states, as the phase kernel was called with them), deals them to the
``LANES`` lanes with times and step sizes of their phase, and times, in compiled loops:
the scalar step (``leglab.control._dop853_hopper.rk_step``, with its right-hand side's
motor commands inside) lane after lane, and the lanes' step
(``leglab.control._hopper_lanes``): the commands of each lane's step (``set_commands``,
lane by lane) and one call of the lanes' kernel.  Both give the same numbers
(``tests/test_hopper_lanes.py``); the ratio is what a batch of hoppers could gain per
integrator step in lanes.  ``run_batch`` does not use the lanes yet: the rest of a step (the
error norm and step-size control, events, the stance's samples for the table) runs per
hopper.

Run: ``.venv/bin/python benchmarks/hopper_lanes.py``
"""

from __future__ import annotations

import math

import numpy as np
from _common import best_time
from hopper_speed import _Recorder  # (keeps each call's arguments)
from numba import njit

from leglab.control import closest_seed_hopper, run
from leglab.control import _dop853_hopper as rk
from leglab.control import _hopper_lanes as lanes
from leglab.control import _kernels as k
from leglab.control import _layout as H
from leglab.control._dynamics import hopper_rhs_call

LANES = H.LANES
REPS = 2000


@njit(cache=False)
def scalar_steps(P, AUX, Y, T, HS, K0, reps):
    K = np.zeros((16, H.STATE_SIZE))
    y_new = np.zeros(H.STATE_SIZE)
    acc = 0.0
    for _ in range(reps):
        for lane in range(LANES):
            for q in range(H.STATE_SIZE):
                K[0, q] = K0[lane, q]
            rk.rk_step(P[lane], AUX[lane], T[lane], Y[lane], HS[lane], K, y_new)
            acc += y_new[0]
    return acc


@njit(cache=False)
def commands(P, AUX, T, HS, lin, reps):
    for _ in range(reps):
        for lane in range(LANES):
            lanes.set_commands(P[lane], AUX[lane], T[lane], HS[lane], lin, lane)


@njit(cache=False)
def flight_lanes(lin, lout, reps):
    none = np.zeros(1)
    for _ in range(reps):
        lanes.rk_lanes_flight(lin, lout, none)


@njit(cache=False)
def stance_lanes(lin, lout, reps):
    none = np.zeros(1)
    for _ in range(reps):
        lanes.rk_lanes_stance_pantograph(lin, lout, none)


def setup(calls, phase, hopper, rng):
    chosen = [c for c in calls if c[0][H.PHASE] == phase]
    T = math.sqrt(hopper.touchdown_length / hopper.gravity)
    P = np.array([chosen[i % len(chosen)][0] for i in range(LANES)])
    AUX = np.array([chosen[i % len(chosen)][1] for i in range(LANES)])
    Y = np.array([chosen[i % len(chosen)][2] for i in range(LANES)])
    t = rng.uniform(0.0, 0.5, LANES) * T
    hs = rng.uniform(0.01, 0.05, LANES) * T
    K0 = np.array([hopper_rhs_call(P[i], AUX[i], t[i], *Y[i]) for i in range(LANES)])
    lin = np.zeros(H.LANE_IN.width * LANES)
    for lane in range(LANES):
        lanes.set_lane(P[lane], Y[lane], hs[lane], K0[lane], lin, lane)
    return P, AUX, Y, t, hs, K0, lin


def main():
    hopper = closest_seed_hopper()
    recorder = _Recorder(k.integrate_phase)
    k.integrate_phase = recorder
    try:
        run(hopper, 0.155, 1.0, steps=12)
    finally:
        k.integrate_phase = recorder.kernel
    rng = np.random.default_rng(1)
    lout = np.zeros(H.LANE_OUT.width * LANES)
    print(f"the hopper's DOP853 step: scalar against {LANES} SIMD lanes "
          f"(per step, best of 5 x {REPS} rounds of {LANES} steps)")
    for name, phase, kernel in (("flight", H.FLIGHT, flight_lanes), ("stance", H.STANCE, stance_lanes)):
        P, AUX, Y, t, hs, K0, lin = setup(recorder.calls, phase, hopper, rng)
        scalar_steps(P, AUX, Y, t, hs, K0, 1)
        commands(P, AUX, t, hs, lin, 1)
        kernel(lin, lout, 1)
        n = REPS * LANES
        scalar = best_time(lambda: scalar_steps(P, AUX, Y, t, hs, K0, REPS)) / n
        cmd = best_time(lambda: commands(P, AUX, t, hs, lin, REPS)) / n
        lane = best_time(lambda: kernel(lin, lout, REPS)) / n
        print(f"  {name}: scalar {scalar * 1e9:6.0f} ns;  lanes {(cmd + lane) * 1e9:6.0f} ns "
              f"(commands {cmd * 1e9:4.0f}, the lanes' step {lane * 1e9:4.0f});  {scalar / (cmd + lane):4.1f}x")


if __name__ == "__main__":
    main()
