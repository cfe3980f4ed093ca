"""The one integrator driver: adaptive DOP853 steps with events located on the interpolant.

Every model the engine integrates runs on the functions here: the passive stance
(:class:`leglab.engine.stance.PassiveStance`), the controlled hopper's flight and stance
(:class:`leglab.control._kernels.HopperPhase`), the gait analysis's stance with its tangent,
the batch engine's two-lane path and, for their events, its SIMD lanes.  The driver holds
what is the same for all of them, in one place each:

- Hairer's initial step (:func:`begin`), the step-size control (:func:`check`,
  :func:`advance`: rejection, growth held after a rejection, the time limit), steps landed
  on a kink of the model's inputs (:func:`breakpoint_of`);
- the event rules: each event crosses zero in its own direction (:func:`rises`), the first
  only once armed (:func:`arm`); the crossed events are located on the step's interpolant
  (:func:`locate`: Newton's method where the model gives slopes, else, and as its
  fallback, the Illinois method), and the earliest wins (:func:`first_event`);
- sampling the trajectory on the interpolant and the loop itself (:func:`integrate`).

A model is a named tuple of its own class.  What differs between models — its
right-hand side, Runge–Kutta step and interpolant (generated for its state size), its
events — it says through the *model functions* below (:func:`derivative`,
:func:`rk_step`, ...), each implemented once per model with :func:`implements`.  The
choice is numba's ``overload``, made when a caller compiles: a model's driver is
compiled code without indirection, cached like every kernel, and only the models a
call uses are compiled.  (Passing the model's functions as first-class arguments would
defeat numba's cache.)

The driver's codes: an event's index (``0 ≤ code < N_EVENTS_MAX``), :data:`TIMEOUT`,
:data:`STEP_FAILED`, and from :func:`check` also :data:`ACCEPTED` and :data:`REJECTED`.
"""

from __future__ import annotations

import inspect
import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from .._jit import ALLOCATING, KERNEL
from ._roots import illinois_guess, illinois_update
from .dop853 import N_DENSE, N_EXT, N_STAGES, dense_component, dense_samples, initial_final, initial_trial
from .dop853 import reject_factor, step_factor

#: at most this many events per model; the codes after them end an integration otherwise
N_EVENTS_MAX = 5
TIMEOUT = 5  # the time limit was reached
STEP_FAILED = 6  # the step size underflowed, or the integration ran out of its step budget
#: the most steps (accepted or rejected) one integration may take: far beyond what any
#: well-posed stance or flight needs (tens); absurd inputs that pass validation (a stiffness
#: of 1e150, a mass of 1e-200) end in STEP_FAILED instead of running without end
STEP_BUDGET = 100_000
ACCEPTED = -1  # check: the step is accepted and crosses no event: advance
REJECTED = -2  # check: the error is too large; the step size is reduced, repeat the step

# the driver's scalars, in the workspace's ``scalars``
S_T = 0  # time since the start at the start of the current step
S_H = 1  # size of the current step
S_ARMED = 2  # 1 once the first event may count
S_REJECTED = 3  # 1 once the current step has been rejected
S_T_MAX = 4  # time limit
S_FACTOR = 5  # step-size factor after the accepted step
S_EVENT = 6  # fraction of the step at the event
S_DENSE = 7  # 1 when F holds the current step's interpolant
S_T_BREAK = 8  # the model's kink (time from the start; -1 for none)
S_H_WANTED = 9  # the step size the control chose before the step was cut at the kink
S_CUT = 10  # 1 when the current step was cut to end on the kink
S_N_STEPS = 11  # steps :func:`integrate` took (its diagnostics, like SciPy's nfev)
S_N_REJECTED = 12  # and of them, rejected
S_N_CHECKS = 13  # steps judged so far (the budget: STEP_BUDGET)
N_SCALARS = 14


class Workspace(NamedTuple):
    """One integration's state (per thread; numba passes it as a struct)."""

    K: np.ndarray  # stages (N_EXT × n): K[0] = f at the state, K[1..12] the step's
    F: np.ndarray  # the last step's interpolant coefficients (N_DENSE × n)
    y: np.ndarray  # state at the start of the current step
    y_new: np.ndarray  # state at its end
    y_end: np.ndarray  # state where the integration ended (an event, a failure, the time limit)
    g_old: np.ndarray  # event values at y
    g_new: np.ndarray  # and at y_new
    y0: np.ndarray  # the caller's start state (the passive step's touchdown state)
    scratch: np.ndarray  # the model's scratch (the hopper's event search and swing series)
    scalars: np.ndarray  # the driver's scalars, slots S_*


class Interpolant(NamedTuple):
    """An accepted step's dense output, where its events are located: the interpolant's
    coefficients ``F`` (of :func:`dense_coefficients`), the state ``y`` at the step's start,
    the step's start time ``t`` and size ``h``.  Points in the step are its fractions
    ``s`` (0 at its start, 1 at its end)."""

    F: np.ndarray
    y: np.ndarray
    t: float
    h: float


class Samples(NamedTuple):
    """Where an integration writes its trajectory: the state every ``dt`` (0: no samples)
    into the rows of ``y``, their times into ``t``, up to their capacity.  The state's first
    ``y.shape[1]`` components are sampled (at most the state's size: a caller that needs
    fewer saves their arithmetic)."""

    dt: float
    t: np.ndarray
    y: np.ndarray


@njit(**ALLOCATING)
def workspace(n_state, n_events):
    """A fresh :class:`Workspace` for a model of ``n_state`` states and ``n_events`` events."""
    return workspace_with_scratch(n_state, n_events, n_events)


@njit(**ALLOCATING)
def workspace_with_scratch(n_state, n_events, n_scratch):
    """:func:`workspace` with a model's scratch of ``n_scratch`` values (at least ``n_events``)."""
    return Workspace(np.empty((N_EXT, n_state)), np.empty((N_DENSE, n_state)), np.empty(n_state),
                     np.empty(n_state), np.empty(n_state), np.empty(n_events), np.empty(n_events),
                     np.empty(n_state), np.empty(max(n_scratch, n_events)), np.zeros(N_SCALARS))


# ---------------------------------------------------------------------------------------
# The model functions: stubs, implemented per model with `implements`.

def derivative(model, t, y, K, stage):
    """Write f(t, y) into ``K[stage]``."""
    raise NotImplementedError


def rk_step(model, t, y, h, K, y_new):
    """One DOP853 step of size ``h`` from ``y`` at ``t`` (``K[0]`` = f(t, y)): the stages
    ``K[1:13]`` and ``y_new``."""
    raise NotImplementedError


def error_norm(model, K, h, y, y_new, rtol, atol):
    """The step's scaled error norm (accepted below 1)."""
    raise NotImplementedError


def dense_coefficients(model, t, h, y, y_new, K, F):
    """The step's interpolant coefficients into ``F``."""
    raise NotImplementedError


def n_events(model):
    """How many events the model has (at most ``N_EVENTS_MAX``)."""
    raise NotImplementedError


def event_order(model, k):
    """The ``k``-th event to locate in a step that crosses several (ties go to the earlier)."""
    raise NotImplementedError


def event_values(model, t, y, K, stage, g):
    """The events' values at the state ``y`` at ``t``, whose derivative is ``K[stage]``."""
    raise NotImplementedError


def event_at(model, step, s, which):
    """Event ``which`` on the step's :class:`Interpolant` at ``s``."""
    raise NotImplementedError


def event_slope_at(model, step, s, which):
    """Event ``which`` on the step's :class:`Interpolant` at ``s`` and its derivative in ``s``."""
    raise NotImplementedError


def has_slope(model, which):
    """Whether :func:`event_slope_at` gives event ``which``'s slope (Newton's method)."""
    raise NotImplementedError


def zero_is_root(model, which):
    """Whether a zero value of event ``which`` is its crossing (a force may stay zero over
    an interval: the search then goes on to the interval's start)."""
    raise NotImplementedError


def rises(model, which):
    """Whether event ``which`` counts rising through zero (else falling)."""
    raise NotImplementedError


def arm(model, armed, g0):
    """Whether the first event may count, from its value ``g0`` at an accepted state."""
    raise NotImplementedError


def breakpoint_of(model):
    """Time from the start where the model's inputs have a kink (-1 for none): a step
    lands on it instead of resolving it by rejected steps.  The model's functions are
    continuous from the left there (the value *at* the kink is the one before it): the
    step that ends on it is evaluated on the left piece alone, and the driver evaluates the
    next step's first stage just after the kink (:func:`advance`)."""
    raise NotImplementedError


def locate_event(model, step, which, g0, g1, first, s_first):
    """Where event ``which`` (crossed in the step, an :class:`Interpolant`: ``g0`` at its
    start, ``g1`` at its end) lies in s, given the earliest event so far (``first`` at ``s_first``; -1 for none);
    and whether it wins a tie with it.  Default: :func:`locate` on (0, 1]."""
    raise NotImplementedError


MODEL_FUNCTIONS = (derivative, rk_step, error_norm, dense_coefficients, n_events, event_order,
                   event_values, event_at, event_slope_at, has_slope, zero_is_root, rises, arm,
                   breakpoint_of, locate_event)


def implements(model_function, model_class, *, inline="never"):
    """Register the decorated Python function as ``model_function`` for models of
    ``model_class``; its arguments are the stub's, by name.  It compiles as a function of
    its own (LLVM inlines the small ones); numba's ``inline="always"`` would re-type it at
    every call site, and trips numba's own checks on nested inlined helpers."""
    if model_function not in MODEL_FUNCTIONS:
        raise ValueError(f"{getattr(model_function, '__name__', model_function)} is not one of "
                         "the driver's model functions")
    names = list(inspect.signature(model_function).parameters)

    def register(impl):
        if list(inspect.signature(impl).parameters) != names:
            raise TypeError(f"{impl.__name__} must take the arguments of "
                            f"{model_function.__name__}: {', '.join(names)}")
        # numba's overload wants the typing function's arguments to be the stub's, by name
        args = ", ".join(names)
        namespace = {"model_class": model_class, "impl": impl}
        exec(f"def choose({args}):\n"
             f"    if getattr({names[0]}, 'instance_class', None) is model_class:\n"
             f"        return impl\n"
             f"    return None\n", namespace)
        overload(model_function, jit_options=KERNEL, inline=inline)(namespace["choose"])
        return impl

    return register


# ---------------------------------------------------------------------------------------
# Crossings and their location

@njit(cache=True, error_model="numpy", inline="always")
def falls_through(old, new):
    """An event value crossed zero downward in the step (from above to at or below)."""
    return old > 0.0 and new <= 0.0


@njit(cache=True, error_model="numpy", inline="always")
def rises_through(old, new):
    """An event value crossed zero upward in the step (from below to at or above)."""
    return old < 0.0 and new >= 0.0


@njit(cache=True, error_model="numpy", inline="always")
def crosses(rising, first, armed, old, new):
    """Whether an event crossed zero in the step in its direction (``rising``); the first
    event (``first``) counts only once ``armed``."""
    if first and not armed:
        return False
    return rises_through(old, new) if rising else falls_through(old, new)


@njit(cache=True, error_model="numpy", inline="always")
def crossed(model, which, armed, old, new):
    """Whether event ``which`` of ``model`` crossed zero in the step (see :func:`crosses`)."""
    return crosses(rises(model, which), which == 0, armed, old, new)


@njit(**KERNEL)
def any_crossed(model, armed, g_old, g_new):
    """Whether the step crossed any of the model's events."""
    for which in range(n_events(model)):
        if crossed(model, which, armed, g_old[which], g_new[which]):
            return True
    return False


@njit(**KERNEL)
def illinois(model, step, which, a, b, ga, gb):
    """Root of event ``which`` on the step's :class:`Interpolant` in the bracket [a, b]
    (values ga, gb) by the Illinois method."""
    side = 0
    stop_at_zero = zero_is_root(model, which)
    for _ in range(200):
        c = illinois_guess(a, b, ga, gb)
        gc = event_at(model, step, c, which)
        if gc == 0.0 and stop_at_zero:
            return c
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, gc)
        if b - a < 4e-16:
            break
    return b


@njit(**KERNEL)
def locate(model, step, which, g0, g1):
    """Root of event ``which`` in s ∈ (0, 1] of the step's :class:`Interpolant` (g0, g1
    bracket it).

    Where the model gives the event's slope: Newton's method on the interpolant from the
    secant's guess, kept inside the bracket (three or four evaluations, each with the
    slope, where the Illinois method needs five to eight); the Illinois method takes over
    whenever a Newton step would leave the bracket or does not settle, and is the method
    for events without a slope.
    """
    if g1 == 0.0 and zero_is_root(model, which):
        return 1.0
    a = 0.0
    b = 1.0
    ga = g0
    gb = g1
    if has_slope(model, which):
        c = g0 / (g0 - g1)
        for _ in range(6):
            gc, slope = event_slope_at(model, step, c, which)
            if gc == 0.0:
                return c
            if (gc > 0.0) == (gb > 0.0):
                b = c
                gb = gc
            else:
                a = c
                ga = gc
            c_new = c - gc / slope
            if not (a < c_new < b):
                break
            if abs(c_new - c) <= 4e-16:
                return c_new
            c = c_new
    return illinois(model, step, which, a, b, ga, gb)


@njit(inline="always", **KERNEL)
def first_event(model, ws):
    """The first event in the workspace's accepted step (``S_T``, ``S_H``, from ``y`` to
    ``y_new``, its stages and event values), located on the interpolant.

    Returns ``(which, s, have_dense)``: the event (-1 for none), its fraction of the step,
    and whether ``ws.F`` now holds the step's interpolant.  Each crossed event is located
    in the model's order (:func:`event_order`); the earliest wins, a tie the earlier one
    unless the model says the later wins it (:func:`locate_event`).  (Inlined into
    :func:`events_in_step`, its one caller: a call level less to compile.)
    """
    K, F, y, y_new, g_old, g_new = ws.K, ws.F, ws.y, ws.y_new, ws.g_old, ws.g_new
    t, h, armed = ws.scalars[S_T], ws.scalars[S_H], ws.scalars[S_ARMED] != 0.0
    first = -1
    s_first = 2.0
    have_dense = False
    step = Interpolant(F, y, t, h)  # (F is filled below, where a crossing needs it)
    for k in range(n_events(model)):
        which = event_order(model, k)
        if not crossed(model, which, armed, g_old[which], g_new[which]):
            continue
        if not have_dense:
            dense_coefficients(model, t, h, y, y_new, K, F)
            have_dense = True
        s, wins_tie = locate_event(model, step, which, g_old[which], g_new[which], first, s_first)
        if s < s_first or (wins_tie and s == s_first):
            s_first = s
            first = which
    return first, s_first, have_dense


# ---------------------------------------------------------------------------------------
# The step-size decisions (also the SIMD lanes', engine.batch._lane_judge)

@njit(cache=True, error_model="numpy", inline="always")
def held(factor, rejected):
    """The step-size factor after an accepted step: no growth right after a rejection."""
    return 1.0 if rejected and factor > 1.0 else factor


@njit(cache=True, error_model="numpy", inline="always")
def underflow(h, t_max):
    """Whether a rejected step's new size is too small to go on (a failed integration)."""
    return h < 1e-14 * t_max


@njit(cache=True, error_model="numpy", inline="always")
def after_rejection(h, shrink_factor, t_max):
    """A rejected step: the smaller step size to retry with, and whether it underflowed."""
    h = h * shrink_factor
    return h, underflow(h, t_max)


@njit(cache=True, error_model="numpy", inline="always")
def after_acceptance(t, h, factor, t_max):
    """An accepted step without event from time ``t``: the time at its end, the next
    step's size (grown by ``factor``, not past the time limit) and whether the
    integration goes on (False: the time limit is reached)."""
    t = t + h
    return t, min(h * factor, t_max - t), t < t_max


@njit(cache=True, error_model="numpy", inline="always")
def _plan(sc):
    """The next step's size: cut to end on the model's kink if it would pass it."""
    t = sc[S_T]
    h = sc[S_H]
    t_break = sc[S_T_BREAK]
    sc[S_H_WANTED] = h
    if t < t_break < t + h:
        sc[S_CUT] = 1.0
        h = t_break - t
        if t + h > t_break:  # (rounded past the kink, its last stage would be after it: one
            h = np.nextafter(t_break, -math.inf) - t  # ulp before it, t + h is at most t_break)
        sc[S_H] = h
    else:
        sc[S_CUT] = 0.0


# ---------------------------------------------------------------------------------------
# The driver

@njit(**KERNEL)
def begin(model, y0, t_max, rtol, atol, ws):
    """Set up an integration from ``y0`` at time 0 (Hairer's starting step)."""
    K, y, y_new, g_old, sc = ws.K, ws.y, ws.y_new, ws.g_old, ws.scalars
    n = y.shape[0]
    for k in range(n):
        y[k] = y0[k]
    derivative(model, 0.0, y, K, 0)
    h0, d1 = initial_trial(y, K[0], rtol, atol)
    for k in range(n):
        y_new[k] = y[k] + h0 * K[0, k]
    derivative(model, h0, y_new, K, 1)
    h = initial_final(y, K[0], K[1], h0, d1, rtol, atol)
    event_values(model, 0.0, y, K, 0, g_old)
    sc[S_T] = 0.0
    sc[S_H] = min(h, t_max)
    sc[S_ARMED] = 1.0 if arm(model, False, g_old[0]) else 0.0
    sc[S_REJECTED] = 0.0
    sc[S_T_MAX] = t_max
    sc[S_T_BREAK] = breakpoint_of(model)
    sc[S_N_STEPS] = 0.0
    sc[S_N_REJECTED] = 0.0
    sc[S_N_CHECKS] = 0.0
    _plan(sc)


@njit(inline="always", **KERNEL)
def check(model, rtol, atol, ws):
    """Judge the step ``rk_step`` just took (size ``S_H`` from ``y``).

    Returns REJECTED (``S_H`` reduced: take the step again), STEP_FAILED (the step size
    underflowed, or the integration has judged :data:`STEP_BUDGET` steps; ``y_end`` holds
    the last state), ACCEPTED (no event: call
    :func:`advance`) or the first event, its state in ``y_end`` and its fraction of the
    step in ``S_EVENT``.
    """
    K, y, y_new, y_end = ws.K, ws.y, ws.y_new, ws.y_end
    g_old, g_new, sc = ws.g_old, ws.g_new, ws.scalars
    sc[S_N_CHECKS] += 1.0
    if sc[S_N_CHECKS] > STEP_BUDGET:  # (out of its budget: fails as an underflowed step does)
        for k in range(y.shape[0]):
            y_end[k] = y[k]
        return STEP_FAILED
    h = sc[S_H]
    err = error_norm(model, K, h, y, y_new, rtol, atol)
    if not (err < 1.0):
        h, failed = after_rejection(h, reject_factor(err), sc[S_T_MAX])
        sc[S_H] = h
        sc[S_REJECTED] = 1.0
        if failed:
            for k in range(y.shape[0]):
                y_end[k] = y[k]
            return STEP_FAILED
        return REJECTED
    sc[S_FACTOR] = held(step_factor(err), sc[S_REJECTED] != 0.0)
    event_values(model, sc[S_T] + h, y_new, K, N_STAGES, g_new)
    if not any_crossed(model, sc[S_ARMED] != 0.0, g_old, g_new):  # most steps
        sc[S_DENSE] = 0.0
        return ACCEPTED
    return events_in_step(model, ws)


@njit(**KERNEL)
def events_in_step(model, ws):
    """The first event in the accepted step ``S_H`` from ``y`` (ACCEPTED for none); after
    one, its state in ``y_end`` and its fraction of the step in ``S_EVENT``."""
    F, y, y_end = ws.F, ws.y, ws.y_end
    sc = ws.scalars
    first, s_first, have_dense = first_event(model, ws)
    sc[S_DENSE] = 1.0 if have_dense else 0.0
    if first >= 0:
        sc[S_EVENT] = s_first
        for k in range(y.shape[0]):
            y_end[k] = dense_component(F, y, s_first, k)
        return first
    return ACCEPTED


@njit(inline="always", **KERNEL)
def advance(model, ws):
    """Move to the end of the accepted step; False (``y_end`` = the state) once the time
    limit is reached."""
    K, y, y_new, y_end = ws.K, ws.y, ws.y_new, ws.y_end
    g_old, g_new, sc = ws.g_old, ws.g_new, ws.scalars
    t, h_next, more = after_acceptance(sc[S_T], sc[S_H], sc[S_FACTOR], sc[S_T_MAX])
    on_kink = sc[S_CUT] != 0.0 and sc[S_REJECTED] == 0.0
    if on_kink:  # on from the kink at the wanted size
        t = sc[S_T_BREAK]
        h_next = min(max(h_next, sc[S_H_WANTED]), sc[S_T_MAX] - t)
    sc[S_T] = t
    for k in range(y.shape[0]):
        y[k] = y_new[k]
        K[0, k] = K[N_STAGES, k]
    if on_kink and more:  # the first stage on the right piece (K[N_STAGES] is the left's)
        derivative(model, np.nextafter(t, math.inf), y, K, 0)
    for k in range(g_old.shape[0]):
        g_old[k] = g_new[k]
    sc[S_ARMED] = 1.0 if arm(model, sc[S_ARMED] != 0.0, g_old[0]) else 0.0
    sc[S_REJECTED] = 0.0
    if not more:
        for k in range(y.shape[0]):
            y_end[k] = y[k]
        return False
    sc[S_H] = h_next
    _plan(sc)
    return True


@njit(inline="always", **KERNEL)
def end_time(ws, code):
    """Time from the start to the end of an integration that ended with ``code``."""
    sc = ws.scalars
    if code == TIMEOUT or code == STEP_FAILED:
        return sc[S_T]
    return sc[S_T] + sc[S_EVENT] * sc[S_H]


@njit(**KERNEL)
def integrate(model, y0, t_max, rtol, atol, samples, ws):
    """Integrate ``model`` from ``y0`` at time 0 to its first event or ``t_max``.

    Returns ``(code, t_end, n_samples)``: the event's index, TIMEOUT or STEP_FAILED; the
    state at the end is the workspace's ``y_end``.  With ``samples.dt > 0`` the state is
    also written every ``samples.dt`` into ``samples`` (:class:`Samples`; the start and the
    end included), up to their capacity.
    """
    K, F, y, y_new, y_end = ws.K, ws.F, ws.y, ws.y_new, ws.y_end
    sample_dt, buf_t, buf_y = samples
    sc = ws.scalars
    begin(model, y0, t_max, rtol, atol, ws)
    sample = sample_dt > 0.0
    cap = buf_t.shape[0]
    width = min(buf_y.shape[1], y.shape[0])  # the components sampled
    n_samples = 0
    if sample and cap > 0:
        buf_t[0] = 0.0
        for k in range(width):
            buf_y[0, k] = y[k]
        n_samples = 1
    while True:
        rk_step(model, sc[S_T], y, sc[S_H], K, y_new)
        code = check(model, rtol, atol, ws)
        sc[S_N_STEPS] += 1.0
        if code == REJECTED:
            sc[S_N_REJECTED] += 1.0
            continue
        if code == STEP_FAILED:
            return STEP_FAILED, sc[S_T], n_samples
        t = sc[S_T]
        h = sc[S_H]
        if sample:
            t_end = t + (sc[S_EVENT] if code >= 0 else 1.0) * h
            end = n_samples  # (the samples in the step: n_samples <= j < end)
            while end * sample_dt < t_end and end < cap - 1:
                end += 1
            if end > n_samples:
                if sc[S_DENSE] == 0.0:
                    dense_coefficients(model, t, h, y, y_new, K, F)
                    sc[S_DENSE] = 1.0
                dense_samples(F, y, t, h, sample_dt, n_samples, end, buf_t, buf_y, width)
                n_samples = end
        if code >= 0:
            t_event = end_time(ws, code)
            if sample and n_samples < cap:
                buf_t[n_samples] = t_event
                for k in range(width):
                    buf_y[n_samples, k] = y_end[k]
                n_samples += 1
            return code, t_event, n_samples
        if not advance(model, ws):
            return TIMEOUT, sc[S_T], n_samples
