"""Short reprs for result objects: key numbers and statuses, arrays summarised.

A result printed at the prompt should fit a screen, as xarray's and SciPy's
``OptimizeResult``'s do: what it holds and the numbers one reads first, not every sample.
"""

from __future__ import annotations

import numpy as np

from .engine.status import StepStatus


def number(value, unit: str = "") -> str:
    """``value`` to 6 significant digits, with its unit."""
    return f"{float(value):.6g}{' ' + unit if unit else ''}"


def values(a, unit: str = "") -> str:
    """An array as its shape and the range of its finite values (NaNs counted)."""
    a = np.asarray(a)
    if a.ndim == 0:
        return number(a, unit)
    shape = "×".join(map(str, a.shape))
    if a.size == 0:
        return f"{shape} (empty)"
    finite = a[np.isfinite(a)] if a.dtype.kind in "fc" else a.ravel()
    if finite.size == 0:
        return f"{shape}, all NaN"
    lo, hi = finite.min(), finite.max()
    text = f"{shape} in [{lo:.6g}, {hi:.6g}]{' ' + unit if unit else ''}"
    missing = a.size - finite.size
    return text + (f", {missing} NaN" if missing else "")


def statuses(status) -> str:
    """How many of each :class:`StepStatus` (``OK 48, FELL 2``), most frequent first."""
    codes, counts = np.unique(np.asarray(status).astype(int), return_counts=True)
    order = np.argsort(-counts, kind="stable")
    return ", ".join(f"{StepStatus(int(codes[i])).name} {int(counts[i])}" for i in order)


def block(title: str, lines) -> str:
    """``title`` and indented ``lines`` (xarray's layout)."""
    return "\n".join([title] + [f"    {line}" for line in lines])
