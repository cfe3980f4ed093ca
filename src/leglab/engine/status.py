"""How a step ended: a fall is a result, not an exception."""

from __future__ import annotations

import enum

__all__ = ["StepStatus", "LiftoffReason"]


class StepStatus(enum.IntEnum):
    """Outcome of one apex-to-apex step.

    The integer values are what the compiled engine and saved maps store
    (``NOT_RUN`` marks points of an interrupted sweep that were never computed).
    ``FELL_SLOWED`` / ``REVERSED`` are the seed's "slowed down and fell",
    ``FELL_OVERRAN`` / ``LIFTOFF_DOWNWARD`` its "overran a step and fell".
    """

    NOT_RUN = -1
    OK = 0
    APEX_BELOW_TOUCHDOWN = 1
    FELL_SLOWED = 2
    FELL_OVERRAN = 3
    REVERSED = 4
    NO_LIFTOFF = 5
    LIFTOFF_DOWNWARD = 6
    INTEGRATION_FAILED = 7
    LEG_LIMIT = 8
    LEG_PAST_VERTICAL = 9
    OVERCOMPRESSED = 10
    NO_FLIGHT = 11
    PITCH_LIMIT = 12
    BODY_GROUND = 13

    def __str__(self) -> str:
        return self.name

    @property
    def message(self) -> str:
        return _MESSAGES[self]

    @property
    def failed(self) -> bool:
        return self not in (StepStatus.OK, StepStatus.NOT_RUN)


_MESSAGES = {
    StepStatus.NOT_RUN: "not computed (the sweep was interrupted before this point)",
    StepStatus.OK: "ok: the step reached its next apex",
    StepStatus.APEX_BELOW_TOUCHDOWN: "apex below touchdown height: the leg cannot be placed",
    StepStatus.FELL_SLOWED: "slowed down and fell: the COM hit the ground before passing over the foot",
    StepStatus.FELL_OVERRAN: "overran and fell: the COM hit the ground after passing over the foot",
    StepStatus.REVERSED: "slowed down and fell back: the horizontal speed reached zero in stance",
    StepStatus.NO_LIFTOFF: "no lift-off: the leg did not re-extend to its lift-off length in time",
    StepStatus.LIFTOFF_DOWNWARD: "overran: lift-off with downward speed, no apex follows",
    StepStatus.INTEGRATION_FAILED: "integration failed: the step size fell below its limit",
    StepStatus.LEG_LIMIT: "fell: the leg compressed to its shortest length (joint fully flexed, "
                          "or past the end of its force table)",
    StepStatus.LEG_PAST_VERTICAL: "the retracting leg swept past the vertical before touchdown",
    StepStatus.OVERCOMPRESSED: "fell: the controlled hopper's leg compressed below its compression "
                               "limit (min_length)",
    StepStatus.NO_FLIGHT: "fell: the controlled hopper's flight shrank to nothing (under 1e-3 "
                          "sqrt(L_td/g)): it bounces on its leg, ever shorter, instead of running",
    StepStatus.PITCH_LIMIT: "fell: the quadruped's body pitched beyond its limit (pitch_limit)",
    StepStatus.BODY_GROUND: "fell: the quadruped's body or a hip reached the ground",
}


class LiftoffReason(enum.IntEnum):
    """Why the foot left the ground at the end of a stance.

    Contact is unilateral: the stance ends when the leg re-extends to its
    lift-off length (``LENGTH``) or, if that comes first, when the axial leg
    force falls to zero (``FORCE``: a damped leg that stops pushing while it
    extends, a force table that reaches zero short of the rest length).
    ``NONE`` marks a step that ended before lift-off (a fall).
    """

    NONE = -1
    LENGTH = 0
    FORCE = 1

    def __str__(self) -> str:
        return self.name
