"""DOP853's step-size control (Hairer, Nørsett & Wanner §II.4, as in SciPy), inlinable.

Both the scalar stance (:mod:`.stance`) and the batch lanes (:mod:`.lanes`)
use these, so that they choose the same step sizes bit for bit.
"""

from __future__ import annotations

import math

from numba import njit

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0


@njit(cache=True, error_model="numpy", inline="always")
def error_power(err):
    """``err ** ERROR_EXPONENT`` (= err^(-1/8)) by three square roots: a fifth of
    the cost of ``pow``, equal to it within a few ulp."""
    return 1.0 / math.sqrt(math.sqrt(math.sqrt(err)))


@njit(cache=True, error_model="numpy", inline="always")
def growth(err):
    """Step-size factor after a step accepted with error norm ``err`` (``MAX_FACTOR``
    at ``err = 0``, where ``error_power`` is infinite)."""
    return min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * error_power(err)))


@njit(cache=True, error_model="numpy", inline="always")
def shrink(err):
    """Step-size factor after a step rejected with error norm ``err``."""
    return max(MIN_FACTOR, SAFETY * error_power(err))
