"""The robustness methods' blocks of grid points (basins, rough ground), on the batch engine.

Both run one batch call per step over every start still running, so that a whole block
advances together in the compiled lanes; what they keep per point is small.

* ``basin``: from each start apex, up to ``max_steps`` steps; a start that falls has its
  steps and the reason; one that runs is *settled on a period-k gait* when its last apex
  is within ``settle_tol`` (× the touchdown length in height, × its speed in speed) of the
  apex k steps before (k = 1, then 2), and its ``settle_steps`` is the first step from
  which every later apex stays that close to the final orbit's apex of the same phase.
* ``rough_ground``: from each start apex, ``trials`` runs over ground whose height under
  each touchdown is drawn independently from N(0, σ²) (σ in metres): a step over ground at
  h is the level-ground step from the apex height above h.  The mean first-passage time
  (expected steps before the fall, Byl & Tedrake 2009) is estimated under a constant fall
  probability per step p: p̂ = falls / steps attempted, MFPT = 1/p̂ - 1, with Garwood's exact
  Poisson interval on the number of falls.
"""

from __future__ import annotations

import hashlib

import numpy as np

from ..engine._layout import L_TD, OUT_APEX, OUT_SPEED, OUT_WIDTH
from ..engine.batch import run_batch

# basin outcomes
NOT_COMPUTED, FELL, PERIOD_1, PERIOD_2, UNSETTLED = -1, 0, 1, 2, 3
OUTCOMES = {FELL: "fell", PERIOD_1: "settled on a period-1 gait",
            PERIOD_2: "settled on a period-2 gait", UNSETTLED: "running, not settled"}


def one_step(rows, aux, y, v, options):
    """One step of every row: (apex heights, speeds, ok, status)."""
    n = rows.shape[0]
    out = np.empty((n, OUT_WIDTH))
    count = np.empty(n, np.int32)
    status = np.empty(n, np.int8)
    run_batch(np.ascontiguousarray(rows), aux, np.ascontiguousarray(y), np.ascontiguousarray(v),
              1, options["rtol"], options["atol"], out, count, status, True)
    return out[:, OUT_APEX], out[:, OUT_SPEED], count == 1, status


def steps_dtype(max_steps: int):
    """The integer type of a step count up to ``max_steps`` (and -1 for 'not computed'):
    int16 while the cap fits in it, int32 beyond (so that no count wraps)."""
    return np.int16 if max_steps <= np.iinfo(np.int16).max else np.int32


def basin_block(rows, aux, y0, v0, options):
    n, cap = rows.shape[0], options["max_steps"]
    ys = np.empty((n, cap + 1))  # apex history (a fallen start's columns after its fall unused)
    vs = np.empty((n, cap + 1))
    ys[:, 0], vs[:, 0] = y0, v0
    steps = np.full(n, cap, steps_dtype(cap))
    status = np.zeros(n, np.int8)
    alive = np.ones(n, bool)
    live = np.arange(n)  # the starts still running, and their rows: compacted as they fall
    live_rows = np.ascontiguousarray(rows)
    y, v = ys[:, 0].copy(), vs[:, 0].copy()
    for k in range(cap):
        if not live.size:
            break
        y, v, ok, st = one_step(live_rows, aux, y, v, options)
        ys[live, k + 1], vs[live, k + 1] = y, v
        if not ok.all():
            fell = live[~ok]
            steps[fell], status[fell], alive[fell] = k, st[~ok], False
            ys[fell, k + 1] = vs[fell, k + 1] = np.nan
            live, live_rows, y, v = live[ok], np.ascontiguousarray(live_rows[ok]), y[ok], v[ok]
    outcome = np.where(alive, UNSETTLED, FELL).astype(np.int8)
    settle = np.full(n, -1, steps_dtype(cap))
    tol_y = options["settle_tol"] * rows[:, L_TD]
    last_y, last_v = ys[:, cap], vs[:, cap]
    for period in (1, 2):
        if cap < 2 * period:
            continue
        with np.errstate(all="ignore"):  # the fallen starts hold no history: masked below
            near = (outcome == UNSETTLED) & (np.maximum(
                np.abs(last_y - ys[:, cap - period]) / tol_y,
                np.abs(last_v - vs[:, cap - period]) / (options["settle_tol"] * np.abs(last_v)))
                <= 1.0)
        if not near.any():
            continue
        outcome[near] = PERIOD_1 if period == 1 else PERIOD_2
        # each apex against the final orbit's apex of the same phase, for every step at once
        j = np.arange(cap + 1)
        ref = cap - ((cap - j) % period)
        Y, V = ys[near], vs[near]
        off = np.maximum(np.abs(Y - Y[:, ref]) / tol_y[near, None],
                         np.abs(V - V[:, ref]) / (options["settle_tol"] * np.abs(V[:, ref])))
        bad = off > 1.0
        last_bad = cap - np.argmax(bad[:, ::-1], axis=1)  # the last apex still off the orbit
        settle[near] = np.where(bad.any(axis=1), last_bad + 1, 0)
    return {"outcome": outcome, "steps": steps, "status": status, "settle_steps": settle,
            "final_apex_height": np.where(alive, last_y, np.nan),
            "final_speed": np.where(alive, last_v, np.nan)}


def _seed(row, y0, v0, seed):
    """A generator seed of one grid point: the same point draws the same terrain, whatever
    block or worker computes it."""
    digest = hashlib.sha256(np.asarray(row, float).tobytes() + np.float64(y0).tobytes()
                            + np.float64(v0).tobytes() + np.int64(seed).tobytes()).digest()
    return int.from_bytes(digest[:8], "little")


def rough_runs(rows, aux, y0, v0, sigma, trials, cap, seed, options, interruptible=False):
    """``trials`` runs of each row over random ground: (steps before the fall (cap if
    none), the StepStatus of the fall (0 if none)), each (n, trials).

    Each point's generator draws, step after step, the heights under the next touchdown of
    all its runs (fallen ones too), so that a run's terrain does not depend on the others'."""
    n = rows.shape[0]
    rngs = [np.random.default_rng(_seed(rows[i], y0[i], v0[i], seed)) for i in range(n)]
    rows_t = np.repeat(rows, trials, axis=0)
    Y = np.repeat(np.asarray(y0, float), trials)  # apex height above level 0
    V = np.repeat(np.asarray(v0, float), trials)
    steps = np.full(n * trials, cap, np.int32)
    status = np.zeros(n * trials, np.int8)
    live = np.arange(n * trials)  # the runs still going, compacted as they fall
    live_rows = rows_t
    k = 0
    try:
        for k in range(cap):
            if not live.size:
                break
            h = np.concatenate([r.normal(0.0, sigma, trials) for r in rngs])[live]
            y_rel, v, ok, st = one_step(live_rows, aux, Y - h, V, options)
            Y, V = y_rel + h, v
            if not ok.all():
                steps[live[~ok]], status[live[~ok]] = k, st[~ok]
                live, Y, V = live[ok], Y[ok], V[ok]
                live_rows = np.ascontiguousarray(live_rows[ok])
    except KeyboardInterrupt:
        if not interruptible:
            raise
        steps[live] = k  # stopped: the runs still going are censored at the steps they made
        raise RunsInterrupted(steps.reshape(n, trials), status.reshape(n, trials), k) from None
    return steps.reshape(n, trials), status.reshape(n, trials)


class RunsInterrupted(Exception):
    """Ctrl-C during rough-ground runs: what they reached, censored at step ``reached``."""

    def __init__(self, steps, status, reached):
        super().__init__(f"interrupted at step {reached}")
        self.steps, self.status, self.reached = steps, status, reached


def first_passage(steps, fell, level=0.95):
    """Mean first-passage time (steps before the fall) and its confidence interval, from
    runs capped at some number of steps: (mfpt, low, high), inf where no run fell."""
    from scipy.stats import chi2

    steps = np.asarray(steps)
    fell = np.asarray(fell, bool)
    falls = fell.sum(axis=-1).astype(float)
    attempts = steps.sum(axis=-1) + falls  # each step taken, and each fall, is one trial
    alpha = 1.0 - level
    with np.errstate(divide="ignore", invalid="ignore"):
        low_f = np.where(falls > 0, chi2.ppf(alpha / 2, 2 * falls) / 2, 0.0)
        high_f = chi2.ppf(1 - alpha / 2, 2 * falls + 2) / 2
        mfpt = np.where(falls > 0, attempts / falls - 1.0, np.inf)
        low = attempts / high_f - 1.0
        high = np.where(low_f > 0, attempts / low_f - 1.0, np.inf)
    return mfpt, low, high


def rough_block(rows, aux, y0, v0, options):
    steps, status = rough_runs(rows, aux, y0, v0, options["sigma"], options["trials"],
                               options["max_steps"], options["seed"], options)
    fell = steps < options["max_steps"]
    mfpt, low, high = first_passage(steps, fell)
    return {"mfpt": mfpt, "mfpt_low": low, "mfpt_high": high,
            "fall_fraction": fell.mean(axis=1), "mean_steps": steps.mean(axis=1)}


__all__ = ["OUTCOMES", "basin_block", "first_passage", "rough_block", "rough_runs",
           "tolerance_block"]


#: parameters a tolerance study can perturb, and how: "relative" (× (1 + u·w)) or
#: "absolute" (+ u·w), u uniform in [-1, 1]
TOLERANCES = {"k10": "relative", "mass": "relative", "angle_of_attack": "absolute",
              "apex_height": "absolute", "speed": "absolute"}


def _stiffness_slot(code):
    from ..legs import _laws

    slots = {_laws.TELESCOPIC: _laws.TEL_STIFFNESS, _laws.PANTOGRAPH: _laws.PAN_SPRING,
             _laws.TWO_SEGMENT: _laws.TWO_KNEE, _laws.POWER_LAW: _laws.POW_STIFFNESS}
    if code not in slots:
        raise ValueError("a k10 tolerance needs a leg whose force scales with one stiffness "
                         "(telescopic, pantograph, two-segment, power law); a tabulated leg has none")
    return slots[code]


def tolerance_block(rows, aux, y0, v0, options):
    """Each point's design sampled ``trials`` times within its tolerances; the fraction of
    samples that run ``max_steps`` steps without a fall."""
    from ..engine._layout import ANGLE, LEG, MASS

    n, m = rows.shape[0], options["trials"]
    tol = options["tolerances"]
    samples = np.repeat(rows, m, axis=0)
    ys, vs = np.repeat(np.asarray(y0, float), m), np.repeat(np.asarray(v0, float), m)
    draws = np.concatenate([np.random.default_rng(_seed(rows[i], y0[i], v0[i], options["seed"]))
                            .uniform(-1.0, 1.0, (m, len(tol))) for i in range(n)])
    for j, (name, width) in enumerate(sorted(tol.items())):
        u = width * draws[:, j]
        if name == "k10":
            codes = samples[:, LEG].astype(int)
            for code in np.unique(codes):
                col = LEG + _stiffness_slot(int(code))
                samples[codes == code, col] *= 1.0 + u[codes == code]
        elif name == "mass":
            samples[:, MASS] *= 1.0 + u
        elif name == "angle_of_attack":
            samples[:, ANGLE] += u
        elif name == "apex_height":
            ys = ys + u
        else:
            vs = vs + u
    out = np.empty((n * m, OUT_WIDTH))
    count = np.empty(n * m, np.int32)
    status = np.empty(n * m, np.int8)
    run_batch(np.ascontiguousarray(samples), aux, ys, vs, options["max_steps"], options["rtol"],
              options["atol"], out, count, status, True)
    ran = (count == options["max_steps"]).reshape(n, m)
    return {"robust_fraction": ran.mean(axis=1)}
