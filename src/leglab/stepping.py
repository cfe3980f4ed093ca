"""Public stepping API: one step, or steps until the runner falls."""

from __future__ import annotations

import math
import threading
import dataclasses
from dataclasses import dataclass

import numpy as np

from ._jit import compile_notice
from ._validate import check_positive, check_tolerances
from .engine import step as _k
from .engine.batch import run_batch
from .engine._layout import (OUT_APEX, OUT_FLIGHT_TIME, OUT_LIFTOFF, OUT_SPEED, OUT_STANCE_TIME,
                             OUT_STEP_LENGTH, OUT_WIDTH)
from .engine.stance import workspace
from .engine.status import LiftoffReason, StepStatus
from .runner import check_retraction, is_runner, pack_models, runners_of

__all__ = ["StepResult", "FallResult", "step", "steps_to_fall", "DEFAULT_RTOL", "DEFAULT_ATOL"]

DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12

_FIELDS = (OUT_APEX, OUT_SPEED, OUT_STANCE_TIME, OUT_FLIGHT_TIME, OUT_STEP_LENGTH)


@dataclass(frozen=True)
class StepResult:
    """One apex-to-apex step (scalars, or arrays for a batch).

    ``status`` is a :class:`StepStatus` (an int8 array of its values for a batch);
    the next apex fields are NaN where the step failed.  ``liftoff`` says why the
    foot left the ground (:class:`LiftoffReason`: at the lift-off length, or where
    the leg force fell to zero first; ``NONE`` where the step failed).
    """

    status: StepStatus | np.ndarray
    apex_height: float | np.ndarray
    speed: float | np.ndarray
    stance_time: float | np.ndarray
    flight_time: float | np.ndarray
    step_length: float | np.ndarray
    liftoff: LiftoffReason | np.ndarray = LiftoffReason.NONE

    def __repr__(self):
        return _batch_repr(self, ("apex_height", "m"), ("speed", "m/s"), ("stance_time", "s"),
                           ("flight_time", "s"), ("step_length", "m"))


def _liftoff(values):
    """Lift-off reasons from the engine's OUT_LIFTOFF column (NaN: none)."""
    return np.where(np.isnan(values), LiftoffReason.NONE, values).astype(np.int8)


@dataclass(frozen=True)
class FallResult:
    """Outcome of :func:`steps_to_fall`: successful steps, the status that ended
    the run (``OK`` when the cap was reached) and the last apex reached."""

    steps: int | np.ndarray
    status: StepStatus | np.ndarray
    apex_height: float | np.ndarray
    speed: float | np.ndarray
    #: a model's whole section state after the steps (along ``model.section``; NaN where it
    #: fell), for a model other than the runner; None for the runner
    state: np.ndarray | None = dataclasses.field(default=None, repr=False, compare=False)

    def __repr__(self):
        return _batch_repr(self, ("steps", ""), ("apex_height", "m"), ("speed", "m/s"))


def _batch_repr(result, *fields):
    """A scalar result as its fields; a batch as its size, statuses and each field's range."""
    from . import _repr as R

    name = type(result).__name__
    if np.ndim(result.status) == 0:
        inner = ", ".join(f"{f.name}={getattr(result, f.name)!r}" for f in dataclasses.fields(result))
        return f"{name}({inner})"
    lines = [f"status      {R.statuses(result.status)}"]
    lines += [f"{field:<11} {R.values(getattr(result, field), unit)}" for field, unit in fields]
    return R.block(f"{name}: a batch of {np.size(result.status)}", lines)


#: points per compiled call of a large batch: Python acts on Ctrl-C between two calls only (a
#: kernel releases the GIL but cannot be interrupted), so a long batch runs in chunks
CHUNK = 1 << 16


def _run_chunked(rows, aux, y, v, steps, rtol, atol, out, count, status, keep_apex):
    """:func:`run_batch` over the points in chunks of :data:`CHUNK` (each point's result is its
    own: the same numbers as one call), so that Ctrl-C stops a long batch between chunks."""
    n = y.size
    if n <= CHUNK:
        run_batch(rows, aux, y, v, steps, rtol, atol, out, count, status, keep_apex)
        return
    for a in range(0, n, CHUNK):
        b = min(n, a + CHUNK)
        run_batch(rows[a:b], aux, y[a:b], v[a:b], steps, rtol, atol, out[a:b], count[a:b],
                  status[a:b], keep_apex)


def _check_tolerances(rtol, atol):
    if rtol is DEFAULT_RTOL and atol is DEFAULT_ATOL:  # (the defaults: a single step's fast path)
        return
    check_tolerances(rtol, atol)


def _prepare(model, apex_height, speed):
    """Validate and broadcast; returns (rows, aux, y0, v0, shape, scalar)."""
    models = runners_of(model)
    if not models:
        raise ValueError(f"model must be a leglab.SpringMass or a sequence of them; got {model!r}")
    y = np.asarray(check_positive("apex_height", apex_height, "m"), dtype=float)
    v = np.asarray(check_positive("speed", speed, "m/s"), dtype=float)
    m_index = np.arange(len(models)) if len(models) > 1 else np.zeros((), dtype=int)
    try:
        m_index, y, v = np.broadcast_arrays(m_index, y, v)
    except ValueError:
        raise ValueError(
            f"model ({len(models)} models), apex_height {np.shape(apex_height)} and speed "
            f"{np.shape(speed)} do not broadcast together"
        ) from None
    y_td = np.array([m.touchdown_height for m in models])[m_index]
    low = y < y_td
    if np.any(low):
        k = np.flatnonzero(low.ravel())[0]
        raise ValueError(
            f"apex_height must be >= the touchdown height L_td·sin(angle_of_attack) = "
            f"{y_td.ravel()[k]:.6g} m; got {y.ravel()[k]:.6g} m"
        )
    packed, aux = pack_models(models)
    rows = np.ascontiguousarray(packed[m_index.ravel()])
    scalar = y.ndim == 0 and is_runner(model)
    for k in np.unique(m_index):  # a retracting leg must touch down before passing the vertical
        check_retraction(models[k], y.ravel()[m_index.ravel() == k])
    return rows, aux, np.ascontiguousarray(y.ravel()), np.ascontiguousarray(v.ravel()), y.shape, scalar


def _scalar_start(model, apex_height, speed):
    """Fast validation for one model and a scalar start; None if not that case."""
    if not (is_runner(model) and isinstance(apex_height, (float, int))
            and isinstance(speed, (float, int)) and not isinstance(apex_height, bool)
            and not isinstance(speed, bool)):
        return None
    y, v = float(apex_height), float(speed)
    if not (math.isfinite(y) and math.isfinite(v) and v > 0 and y >= model.touchdown_height):
        return None  # let the full path raise the right error
    if model.retraction_speed != 0.0:
        check_retraction(model, np.array([y]))
    return y, v


_BUF_T = np.empty(0)  # (read-only: empty sample buffers)
_BUF_Y = np.empty((0, 4))
_LOCAL = threading.local()  # each thread's own stance workspace for single steps
_STATUS = {int(s): s for s in StepStatus}  # (the enum's own lookup costs microseconds)
_LIFTOFF = {int(r): r for r in LiftoffReason}
_WARM = False  # the single-step kernel has run in this process (asking numba is slow)


def _warm():
    global _WARM
    _WARM = True


def _workspace():
    ws = getattr(_LOCAL, "ws", None)
    if ws is None:
        ws = _LOCAL.ws = workspace()
    return ws


def step(model, apex_height, speed, *, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, **coordinates) -> StepResult:
    """Simulate one step, apex to apex.

    ``model`` may be any :class:`leglab.Model`: one section of its ``section_map``, its start's
    other coordinates by name (``pitch=0.0``), returned as :func:`steps_to_fall`'s result
    with ``max_steps=1`` (the runner's own has the stance's numbers besides).

    Flight is ballistic (closed form); stance is integrated by a compiled
    adaptive DOP853 with touchdown, lift-off, ground contact and reversal
    located on its 7th-order interpolant.

    Parameters
    ----------
    model : SpringMass or sequence of SpringMass
        The runner; a sequence runs one model per start state (broadcast).
    apex_height : float or array_like
        COM height at the start apex (m), at least the touchdown height.
    speed : float or array_like
        Horizontal speed at the start apex (m/s).
    rtol, atol : float
        Integration tolerances (relative, absolute in m and m/s).

    Returns
    -------
    StepResult

    Examples
    --------
    >>> import numpy as np, leglab
    >>> runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> r = leglab.step(runner, apex_height=1.0, speed=5.0)
    >>> r.status
    <StepStatus.OK: 0>
    """
    if runners_of(model) is None and hasattr(model, "section_map"):
        return _model_steps_to_fall(model, apex_height, speed, 1, coordinates)
    if coordinates:
        raise ValueError(f"{sorted(coordinates)[0]} is not a coordinate of a runner's section "
                         "(apex_height, speed)")
    _check_tolerances(rtol, atol)
    start = _scalar_start(model, apex_height, speed)
    if start is not None:
        out = np.empty(OUT_WIDTH)
        args = (model._engine_row(), model.aux, start[0], start[1], rtol, atol, out, 0.0, _BUF_T, _BUF_Y,
                _workspace())
        if _WARM:
            code, _ = _k.step_kernel(*args)
        else:
            with compile_notice(_k.step_kernel, "single steps"):
                code, _ = _k.step_kernel(*args)
            _warm()
        reason = out[OUT_LIFTOFF]
        return StepResult(_STATUS[code], *(float(out[k]) for k in _FIELDS),
                          LiftoffReason.NONE if reason != reason else _LIFTOFF[int(reason)])
    rows, aux, y, v, shape, scalar = _prepare(model, apex_height, speed)
    out = np.empty((y.size, OUT_WIDTH))
    count = np.empty(y.size, dtype=np.int32)
    status = np.empty(y.size, dtype=np.int8)
    _run_chunked(rows, aux, y, v, 1, rtol, atol, out, count, status, False)
    fields = [out[:, k].reshape(shape) for k in _FIELDS]
    status = status.reshape(shape)
    liftoff = _liftoff(out[:, OUT_LIFTOFF]).reshape(shape)
    if scalar:
        return StepResult(StepStatus(int(status)), *(float(f) for f in fields),
                          LiftoffReason(int(liftoff)))
    return StepResult(status, *fields, liftoff)


def steps_to_fall(model, apex_height, speed, max_steps=25, *, rtol=DEFAULT_RTOL,
                  atol=DEFAULT_ATOL, **coordinates) -> FallResult:
    """Count successful steps from a start apex, up to ``max_steps``.

    Reaching the cap means "potentially stable" only (seed §2.3.1): the
    apex return map (:func:`leglab.fixed_points`) decides stability.

    ``model`` may be any :class:`leglab.Model`: its start's other section coordinates come
    by name (``pitch=0.0``), each broadcast with the others, and its steps are its
    ``section_map``'s (the result's ``state`` holds the whole section state after them; NaN,
    and no last apex, where it fell).

    Examples
    --------
    >>> import numpy as np, leglab
    >>> runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, np.radians(68))
    >>> leglab.steps_to_fall(runner, 1.0, 5.0).steps
    25
    """
    _check_tolerances(rtol, atol)
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1; got {max_steps!r}")
    if runners_of(model) is None and hasattr(model, "section_map"):
        return _model_steps_to_fall(model, apex_height, speed, int(max_steps), coordinates)
    if coordinates:
        raise ValueError(f"{sorted(coordinates)[0]} is not a coordinate of a runner's section "
                         "(apex_height, speed)")
    rows, aux, y, v, shape, scalar = _prepare(model, apex_height, speed)
    out = np.empty((y.size, OUT_WIDTH))
    count = np.empty(y.size, dtype=np.int32)
    status = np.empty(y.size, dtype=np.int8)
    _run_chunked(rows, aux, y, v, int(max_steps), rtol, atol, out, count, status, True)
    ya, va = out[:, OUT_APEX].reshape(shape), out[:, OUT_SPEED].reshape(shape)
    if scalar:
        return FallResult(int(count[0]), StepStatus(int(status[0])), float(ya), float(va))
    return FallResult(count.reshape(shape), status.reshape(shape), ya, va)


def _model_steps_to_fall(model, apex_height, speed, max_steps, coordinates):
    """:func:`steps_to_fall` of any model, through its section map: the start's coordinates
    by name (:func:`leglab.model.section_states`), one batch."""
    from .model import check_model, section_states

    check_model(model)
    start = section_states(model, apex_height, speed, coordinates, what="start")
    shape, names = start.shape[:-1], [q.name for q in model.section]
    result = model.section_map(start.reshape(-1, len(names)), steps=max_steps)
    by = {n: result.states[:, j].reshape(shape) for j, n in enumerate(names)}
    nan = np.full(shape, np.nan)
    if shape == ():
        return FallResult(int(result.steps[0]), StepStatus(int(result.status[0])),
                          float(by.get("apex_height", nan)), float(by.get("speed", nan)), result.states[0])
    return FallResult(result.steps.reshape(shape), result.status.reshape(shape), by.get("apex_height", nan),
                      by.get("speed", nan), result.states.reshape(shape + (len(names),)))
