"""Packed parameter row of the controlled hopper (one per phase integration)."""

from ..legs._laws import LEG_WIDTH

LEG = 0  # the packed leg occupies the first LEG_WIDTH slots
G = LEG_WIDTH
MASS = G + 1
LEG_MASS = G + 2
K_ROT = G + 3
D_ROT = G + 4
ALPHA = G + 5  # desired angle of attack (virtual leg)
L_TD = G + 6
L_LO = G + 7
L_RET = G + 8
T_SWING = G + 9  # swing time T_sb
T_STANCE = G + 10  # predicted stance time (motor sweep in stance)
STANCE_MOTOR = G + 11  # what the motor does in stance: MOTOR_OFF, SWEEP, REPLAY (also 'model')
IDEAL_SWING = G + 12
PHASE = G + 13  # 0 flight, 1 stance
X_FOOT = G + 14
Z_FOOT = G + 15
X0 = G + 16  # COM state at the start of the flight
Z0 = G + 17
VX0 = G + 18
VZ0 = G + 19
N_TERRAIN = G + 20
TERRAIN_AT = G + 21  # offset of the terrain knots in aux: x..., then heights...
MIN_LENGTH = G + 22
THETA_TD = G + 23  # leg angle at this stance's touchdown
DAMPER = G + 24  # DAMPER_LEG (eq. 3.1.8 as printed) or DAMPER_RELATIVE
REPLAY_AT = G + 25  # offset in aux of the stance motor's table: times..., angles..., rates...
REPLAY_N = G + 26  # its number of samples
REPLAY_DT = G + 27  # their spacing (s): sample k at k·dt, the last at the stance's end
WIDTH = G + 28

# stance motor codes (STANCE_MOTOR)
MOTOR_OFF = 0
SWEEP = 1
REPLAY = 2  # a tabulated leg-angle trajectory: the previous stance's, or the passive runner's
# damper codes (DAMPER)
DAMPER_LEG = 0
DAMPER_RELATIVE = 1

FLIGHT = 0
STANCE = 1
STATE_SIZE = 5  # flight: (θ, dθ/dt, 0, 0, 0); stance: (x, z, vx, vz, hip work), COM relative to foot
