"""The bounding quadruped's packed row: what its compiled stride reads (SI units, radians).

A row is the quadruped (gravity, mass, pitch inertia, the hips' distances from the centre of
mass, each leg's touchdown angle, touchdown and lift-off lengths and packed force law) and,
written by the stride as it goes, its phase: which legs stand and where their feet are.
"""

from ..legs._laws import LEG_WIDTH

G = 0
MASS = 1
INERTIA = 2
#: per leg, front then hind: the hip's distance from the COM along the body axis, the
#: touchdown angle (world frame, from the ground, forward and down), the touchdown and
#: lift-off lengths and the leg's shortest length
D_F, D_H = 3, 4
ALPHA_F, ALPHA_H = 5, 6
LTD_F, LTD_H = 7, 8
LLO_F, LLO_H = 9, 10
MIN_F, MIN_H = 11, 12
PITCH_LIMIT = 13
LEG_F = 14
LEG_H = LEG_F + LEG_WIDTH
# the phase (the stride writes these)
IN_F = LEG_H + LEG_WIDTH  # 1 while the front leg stands
IN_H = IN_F + 1
FOOT_F = IN_H + 1  # the standing feet's x
FOOT_H = FOOT_F + 1
ARMED_F = FOOT_H + 1  # 1 once a flying foot has cleared the ground (its touchdown counts)
ARMED_H = ARMED_F + 1
CLOCK = ARMED_H + 1  # the time since the last apex at the phase's start (the retraction's clock)
#: each leg's retraction speed (rad/s): in the air its angle is α + ω (t - t_apex)
OMEGA_F = CLOCK + 1
OMEGA_H = OMEGA_F + 1
WIDTH = OMEGA_H + 1

#: the state in stance and flight: x, z, pitch θ, vx, vz, pitch rate ω
STATE_SIZE = 6
#: the section: apex height, pitch, speed, pitch rate
SECTION_SIZE = 4

# the phases, as recorded per stride: flight, hind stance, front stance, double stance
FLIGHT, HIND, FRONT, BOTH = 0, 1, 2, 3
#: phases recorded per section, at most
MAX_PHASES = 16
