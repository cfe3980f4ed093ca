"""Argument checks shared by every public constructor and function.

Each check raises :class:`ValueError` naming the parameter, the value received
and the valid range, before any work starts.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["check_finite", "check_positive", "check_interval", "check_angle", "check_tolerances",
           "check_integer"]


def _fmt(value) -> str:
    arr = np.asarray(value)
    if arr.ndim == 0:
        return repr(float(arr)) if np.issubdtype(arr.dtype, np.number) else repr(value)
    bad = arr.ravel()
    return f"array of shape {arr.shape} (min {np.nanmin(bad):g}, max {np.nanmax(bad):g})"


def _plain_number(value) -> bool:
    return type(value) is float or type(value) is int


def _not_a_number(value) -> bool:
    """Booleans and text, which NumPy would take as numbers (True as 1.0, "20000" as 20000.0),
    alone or inside a sequence or an array."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "bUSV" or (value.dtype.kind == "O" and any(map(_not_a_number, value.ravel())))
    if isinstance(value, (list, tuple)):
        return any(map(_not_a_number, value))
    return False


def check_finite(name: str, value, *, scalar: bool = False) -> np.ndarray | float:
    """Return ``value`` as float (or float array) if every entry is finite.  A boolean or a
    string is refused, not read as a number; with ``scalar``, so is an array or a list (a
    model's field, a guess: one number)."""
    if _plain_number(value) and math.isfinite(value):  # fast path: sweeps validate many models
        return float(value)
    if scalar and np.ndim(value) != 0:
        raise ValueError(f"{name} must be a single number; got {value!r} (shape {np.shape(value)})")
    if _not_a_number(value):
        raise ValueError(f"{name} must be a real number; got {value!r} ({type(value).__name__})")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number; got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; got {value!r}")
    return float(arr) if arr.ndim == 0 else arr


def check_positive(name: str, value, unit: str = "", *, scalar: bool = False) -> np.ndarray | float:
    """Finite and strictly positive (``scalar``: one number, as :func:`check_finite`)."""
    value = check_finite(name, value, scalar=scalar)
    if type(value) is float and value > 0.0:
        return value
    if np.any(np.asarray(value) <= 0):
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be > 0{u}; got {_fmt(value)}")
    return value


def check_interval(
    name: str,
    value,
    low: float,
    high: float,
    *,
    closed: str = "neither",
    unit: str = "",
    hint: str = "",
    scalar: bool = False,
) -> np.ndarray | float:
    """Finite and inside the interval; ``closed`` is 'neither', 'left', 'right' or 'both'
    (``scalar``: one number, as :func:`check_finite`)."""
    value = check_finite(name, value, scalar=scalar)
    if type(value) is float:
        lo_ok = value >= low if closed in ("left", "both") else value > low
        hi_ok = value <= high if closed in ("right", "both") else value < high
        if lo_ok and hi_ok:
            return value
    arr = np.asarray(value)
    lo_ok = arr >= low if closed in ("left", "both") else arr > low
    hi_ok = arr <= high if closed in ("right", "both") else arr < high
    if not np.all(lo_ok & hi_ok):
        lb = "[" if closed in ("left", "both") else "("
        rb = "]" if closed in ("right", "both") else ")"
        u = f" {unit}" if unit else ""
        if arr.ndim == 0:
            got = _fmt(value)
        elif not np.all(hi_ok):
            got = f"values up to {np.max(arr):.6g}"
        else:
            got = f"values down to {np.min(arr):.6g}"
        msg = f"{name} must be in {lb}{low:.6g}, {high:.6g}{rb}{u}; got {got}"
        if hint:
            msg += f" ({hint})"
        raise ValueError(msg)
    return value


def check_angle(name: str, value, *, scalar: bool = False) -> np.ndarray | float:
    """An angle from the ground in (0, π/2) rad, with a hint when degrees were passed."""
    value = check_finite(name, value, scalar=scalar)
    if type(value) is float and 0.0 < value < math.pi / 2:
        return value
    arr = np.asarray(value)
    hint = ""
    if np.any(arr > math.pi / 2) and np.all((arr > 1.0) & (arr < 90.0)):
        hint = "degrees? use numpy.radians"
    return check_interval(name, value, 0.0, math.pi / 2, unit="rad", hint=hint, scalar=scalar)


def check_tolerances(rtol, atol) -> tuple[float, float]:
    """An integration's relative and absolute tolerances, each one number in its range
    (rtol in [1e-14, 1e-3], atol in [1e-16, 1e-3]): a NaN or a string would leave the
    integrator without a working step-size control."""
    return (float(check_interval("rtol", rtol, 1e-14, 1e-3, closed="both", scalar=True)),
            float(check_interval("atol", atol, 1e-16, 1e-3, closed="both", scalar=True)))


def check_integer(name: str, value, low: int, high: int | None = None) -> int:
    """``value`` as an int if it is an integer (not a bool) in ``[low, high]`` (no upper end
    for ``high`` None), else a ValueError naming it, the range and the value."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low or \
            (high is not None and value > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ValueError(f"{name} must be an integer {bound}; got {value!r}")
    return int(value)
