"""Packed layouts shared by the runner, the compiled kernels and the code generator.

Each layout is declared once, as named fields with their sizes (:class:`Layout`); the
slot constants the kernels read (numba freezes module-level integers into the machine
code) are taken from the declaration by name, so that they cannot drift from it.
The DOP853 generator (``tools/generate_dop853.py``) reads the lanes' layouts from here.
"""

from __future__ import annotations

from ..legs._laws import LEG_WIDTH


class Layout:
    """Named fields of a packed float64 row, laid out in the order declared.

    >>> L = Layout(y=4, h=1)
    >>> L.offsets("h", "y"), L.width
    ((4, 0), 5)
    """

    def __init__(self, **sizes: int):
        self.sizes = dict(sizes)
        self._offset = {}
        at = 0
        for name, size in sizes.items():
            self._offset[name] = at
            at += size
        self.width = at

    def offsets(self, *names: str) -> tuple[int, ...]:
        """The first slot of each named field."""
        return tuple(self._offset[name] for name in names)

    def __repr__(self):
        return f"Layout({', '.join(f'{n}={s}' for n, s in self.sizes.items())})"


#: A runner's model row: a header, then the packed leg (see :mod:`leglab.legs._laws`).
MODEL = Layout(gravity=1, mass=1,
               angle=1,  # angle of attack, or the angle at apex when the leg retracts
               l_td=1, l_lo=1,
               retraction_speed=1,  # leg angular speed from apex to touchdown (rad/s), 0: fixed angle
               min_length=1,  # shortest geometric leg length: reaching it ends the stance (a fall)
               spare=1, leg=LEG_WIDTH)
GRAVITY, MASS, ANGLE, L_TD, L_LO, RETRACTION_SPEED, MIN_LENGTH, LEG = MODEL.offsets(
    "gravity", "mass", "angle", "l_td", "l_lo", "retraction_speed", "min_length", "leg")
MODEL_WIDTH = MODEL.width

#: A step's results.
OUT = Layout(apex=1, speed=1, stance_time=1, flight_time=1, step_length=1, td_angle=1,
             liftoff=1)  # why the foot left the ground: LIFTOFF_LENGTH or LIFTOFF_FORCE
(OUT_APEX, OUT_SPEED, OUT_STANCE_TIME, OUT_FLIGHT_TIME, OUT_STEP_LENGTH, OUT_TD_ANGLE,
 OUT_LIFTOFF) = OUT.offsets("apex", "speed", "stance_time", "flight_time", "step_length",
                            "td_angle", "liftoff")
OUT_WIDTH = OUT.width

# lift-off reasons, in OUT_LIFTOFF
LIFTOFF_LENGTH = 0  # the leg re-extended to its lift-off length
LIFTOFF_FORCE = 1  # the axial leg force fell to zero first (unilateral contact)

#: Stances run side by side in the batch engine's SIMD lanes.  LLVM vectorises a loop
#: that carries runtime alias checks from 16 iterations on.
LANES = 16
N_STAGES = 12  # DOP853's stages after the first
N_EVENTS = 5  # the stance events (see leglab.engine.stance)
#: The lanes' input: each field ``size`` rows of ``LANES`` values (slot q of lane l at
#: ``q * LANES + l``): state, step size, f at the state, the lane's model row.
LANE_IN = Layout(y=4, h=1, k0=4, row=MODEL_WIDTH)
LIN_Y, LIN_H, LIN_K0, LIN_ROW = LANE_IN.offsets("y", "h", "k0", "row")
#: The lanes' output after a step: stages 1..12, new state, error norm, step-size factors
#: if accepted (grow) and if rejected (shrink), event values at the new state.
LANE_OUT = Layout(k=4 * N_STAGES, y_new=4, err=1, grow=1, shrink=1, g=N_EVENTS)
LOUT_K, LOUT_Y_NEW, LOUT_ERR, LOUT_GROW, LOUT_SHRINK, LOUT_G = LANE_OUT.offsets(
    "k", "y_new", "err", "grow", "shrink", "g")
LOUT_ROWS = LANE_OUT.width
