"""Energy controllers: from the apex energy to the lift-off leg length.

A controller is any object with ``reset(setpoint)`` and
``liftoff_length(apex_energy, hopper) -> float``; leglab calls ``reset`` once
before a run (with the desired energy, J) and ``liftoff_length`` at every apex.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .._validate import check_finite, check_positive

__all__ = ["PID", "FixedLiftoff"]


@dataclass
class PID:
    """PID on the apex energy error ``e = E_desired - E_apex``; output the lift-off
    leg length ``L_lo = L_td + Kp e + Ki Σe + Kd Δe`` (m), clamped.

    The default gains are the seed's (Table 3.2).  ``lower`` and ``upper`` are
    fractions of the rest length (seed: about 0.9 L0 below).  ``setpoint`` (J)
    defaults to the energy of the start apex.
    """

    kp: float = 0.05
    ki: float = 0.01
    kd: float = 0.05
    lower: float = 0.9
    upper: float = 1.0
    setpoint: float | None = None
    _integral: float = field(default=0.0, repr=False)
    _previous: float | None = field(default=None, repr=False)
    _target: float = field(default=0.0, repr=False)

    def __post_init__(self):
        for name in ("kp", "ki", "kd"):
            setattr(self, name, check_finite(name, getattr(self, name), scalar=True))
        if self.setpoint is not None:
            self.setpoint = check_positive("setpoint", self.setpoint, "J", scalar=True)
        if not 0.0 < self.lower < self.upper <= 1.0:
            raise ValueError(f"lower and upper must satisfy 0 < lower < upper <= 1 (fractions of the "
                             f"rest length); got lower={self.lower!r}, upper={self.upper!r}")

    def reset(self, setpoint: float) -> None:
        self._integral = 0.0
        self._previous = None
        self._target = setpoint if self.setpoint is None else self.setpoint

    def liftoff_length(self, apex_energy: float, hopper) -> float:
        e = self._target - apex_energy
        self._integral += e
        de = 0.0 if self._previous is None else e - self._previous
        self._previous = e
        u = hopper.touchdown_length + self.kp * e + self.ki * self._integral + self.kd * de
        L0 = hopper.leg.rest_length
        return min(max(u, self.lower * L0), self.upper * L0)


@dataclass
class FixedLiftoff:
    """No control: always lift off at ``length`` (m; default the touchdown length)."""

    length: float | None = None

    def reset(self, setpoint: float) -> None:
        pass

    def liftoff_length(self, apex_energy: float, hopper) -> float:
        return hopper.touchdown_length if self.length is None else self.length
