"""An independent reference for the controlled hopper: its equations written directly
with SciPy ``solve_ivp`` (DOP853, rtol 1e-10, terminal events), flat ground, PID
energy control with the seed's gains, every reading of the damper and of the stance
motor (docs/hopper.md).  Used by the tests and by ``benchmarks/hopper_speed.py``.

Replayed stances come from SciPy's own dense output (leglab tabulates samples), continued
past their end along their last rate, as leglab does.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from reference import reference_for


def _angle_of(sol_at):
    """Leg angle and rate of a stance solution (state relative to the foot) at t."""
    def angle(t):
        px, pz, ux, uz = sol_at(t)[:4]
        return math.atan2(pz, -px), (pz * ux - px * uz) / (px * px + pz * pz)
    return angle


def _replayed(angle, t_end):
    """A recorded stance's leg angle as a motor command: itself up to ``t_end``, then
    continued along its last rate."""
    th_end, rate_end = angle(t_end)

    def command(t):
        return angle(t) if t < t_end else (th_end + rate_end * (t - t_end), rate_end)
    return command


def _passive_command(h, apex_height, speed, l_lo):
    r = reference_for(h.passive().replace(liftoff_length=l_lo), apex_height, speed, dense=True)
    return _replayed(_angle_of(r["stance"]), r["stance_time"])


def scipy_hopper(h, y0, v0, steps):
    """The controlled hopper on flat ground, from the model equations, with solve_ivp:
    the apex heights of ``steps`` steps."""
    leg, g, m, L0 = h.leg, h.gravity, h.mass, h.leg.rest_length
    a0, l_td, l_ret, k, d = h.angle_of_attack, h.touchdown_length, h.retraction, h.rotational_stiffness, h.rotational_damping
    relative = h.damper == "relative"
    force = lambda L: float(leg._force(np.asarray(L)))  # noqa: E731
    pid_i, pid_prev, target = 0.0, None, m * (0.5 * v0**2 + g * y0)
    x, z, vx, vz, th, thd = 0.0, y0, v0, 0.0, a0, 0.0
    t_st, t_fl, first = None, None, True
    replay = _passive_command(h, y0, v0, l_td) if h.stance_motor == "replay" else None
    apexes = []

    def moment(command, t, theta, rate):
        c, c_rate = command(t)
        return k * (c - theta) + d * (c_rate - rate) if relative else k * (c - theta) - d * rate

    for _ in range(steps):
        ta = vz / g
        ya = z + vz * ta - 0.5 * g * ta * ta
        energy = m * (0.5 * vx * vx + g * ya)
        apexes.append(ya)
        e = target - energy
        pid_i += e
        de = 0.0 if pid_prev is None else e - pid_prev
        pid_prev = e
        l_lo = min(max(l_td + 0.05 * e + 0.01 * pid_i + 0.05 * de, 0.9 * L0), L0)
        if t_st is None:  # first predictions as in leglab: the passive runner (SciPy's too)
            r = reference_for(h.passive(), y0, v0)
            t_st, t_fl = r["stance_time"], r["flight_time"]
        if h.stance_motor == "model":
            replay = _passive_command(h, ya, vx, l_lo)
        ts = 0.0 if first else h.swing_fraction * t_fl

        def length(t):
            return l_td - l_ret * math.sin(math.pi * t / ts) if t < ts else l_td

        def cmd(t):
            return (a0 + (math.pi - 2 * a0) * (1 - t / ts), -(math.pi - 2 * a0) / ts) if t < ts else (a0, 0.0)

        def fl(t, s):
            L = length(t)
            return [s[1], moment(cmd, t, s[0], s[1]) / (h.leg_mass * L * L / 3)]

        x0, z0, vx0, vz0 = x, z, vx, vz

        def touch(t, s):
            return z0 + vz0 * t - 0.5 * g * t * t - length(t) * math.sin(s[0])
        touch.terminal, touch.direction = True, -1
        sol = solve_ivp(fl, (0, 2.0), [th, thd], method="DOP853", rtol=1e-10, atol=1e-12, events=touch)
        t1 = sol.t_events[0][0]
        th1 = sol.y_events[0][0][0]
        xc, zc = x0 + vx0 * t1, z0 + vz0 * t1 - 0.5 * g * t1 * t1
        foot = xc + length(t1) * math.cos(th1)
        flight = t1

        if h.stance_motor == "sweep":
            def cmd_st(t, th1=th1, t_st=t_st):
                return ((th1 + (math.pi - 2 * th1) * t / t_st, (math.pi - 2 * th1) / t_st) if t < t_st
                        else (math.pi - th1, 0.0))
        else:
            cmd_st = replay

        def st(t, s):
            px, pz, ux, uz = s[:4]
            L2 = px * px + pz * pz
            L = math.sqrt(L2)
            F = force(L)
            thr = (pz * ux - px * uz) / L2
            M = 0.0 if h.stance_motor == "off" else moment(cmd_st, t, math.atan2(pz, -px), thr)
            return [ux, uz, (F * px / L + M * pz / L2) / m, (F * pz / L - M * px / L2) / m - g]

        def lo(t, s):
            return math.hypot(s[0], s[1]) - l_lo
        lo.terminal, lo.direction = True, 1
        sol = solve_ivp(st, (0, 2.0), [xc - foot, zc, vx0, vz0 - g * t1], method="DOP853", rtol=1e-10,
                        atol=1e-12, events=lo, dense_output=True)
        px, pz, ux, uz = sol.y_events[0][0]
        t_st_now = sol.t_events[0][0]
        if h.stance_motor == "replay":
            replay = _replayed(_angle_of(sol.sol), t_st_now)
        x, z, vx, vz = foot + px, pz, ux, uz
        th = math.atan2(pz, -px)
        thd = (pz * ux - px * uz) / (px * px + pz * pz)
        t_st = t_st_now
        if not first:
            t_fl = flight
        first = False
    return np.array(apexes)
