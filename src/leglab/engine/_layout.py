"""Packed model layout shared by the runner and the compiled kernels.

A model row is ``MODEL_WIDTH`` float64s: a fixed header followed by the packed
leg (see :mod:`leglab.legs._laws`).
"""

from ..legs._laws import LEG_WIDTH

GRAVITY = 0
MASS = 1
ANGLE = 2  # angle of attack, or the angle at apex when the leg retracts
L_TD = 3
L_LO = 4
RETRACTION_SPEED = 5  # leg angular speed from apex to touchdown (rad/s), 0: fixed angle
MIN_LENGTH = 6  # shortest geometric leg length: reaching it ends the stance (a fall)
SPARE = 7
LEG = 8
MODEL_WIDTH = LEG + LEG_WIDTH

# step kernel output slots
OUT_APEX = 0
OUT_SPEED = 1
OUT_STANCE_TIME = 2
OUT_FLIGHT_TIME = 3
OUT_STEP_LENGTH = 4
OUT_TD_ANGLE = 5
OUT_LIFTOFF = 6  # why the foot left the ground: LIFTOFF_LENGTH or LIFTOFF_FORCE
OUT_WIDTH = 7

# lift-off reasons, in OUT_LIFTOFF
LIFTOFF_LENGTH = 0  # the leg re-extended to its lift-off length
LIFTOFF_FORCE = 1  # the axial leg force fell to zero first (unilateral contact)
