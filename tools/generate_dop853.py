"""Generate leglab's straight-line DOP853 steps from SciPy's DOP853 tableau.

A Runge–Kutta step written as loops over the tableau, with the right-hand side
writing into row views of the stage array, spends most of its time on the
loops and on creating the views (numba reference-counts each one).  Written
out straight, for the passive stance state (x, z, vx, vz) whose first two
derivatives are the velocities, with the tableau's zeros left out, its
coefficients as literals and the stages held in scalars, it runs several times
faster.  The additions keep the tableau's order, skipping only exact zeros.

``rk_step2`` advances two independent stances by one step each, their stages
interleaved: a stage's sqrt and divisions wait on the previous stage, so one
stance alone leaves the core idle for most of each stage, and a second one
fills those cycles (batch kernels run their points in such pairs).

``rk_lanes_<law>`` (telescopic, pantograph, power law) advance ``LANES`` stances by one
step each for the batch engine (:mod:`leglab.engine.lanes`): one loop over the
lanes, whose body is a whole step with its error norm, step-size factors and
event values, the stages in scalars.  The lanes' data lie interleaved (slot ``q``
of lane ``l`` at ``q * LANES + l``) in one array read and one written, so the
compiler turns the loop into SIMD instructions, several lanes per instruction.
The operations are those of ``rk_step``, ``error_norm`` and the step-size
control, in the same order, so both engines compute the same numbers bit for bit.

``leglab.control._hopper_lanes`` holds the controlled hopper's step in the same kind of
lanes (flights, and stances per laned law), the motor's time-only commands computed lane
by lane before the step (``set_commands``).

The lanes' layouts (``LIN_*``, ``LOUT_*``) are declared in
``leglab.engine._layout`` and ``leglab.control._layout``, which this script reads.  Run ``python
tools/generate_dop853.py`` after changing it or them; a test checks that the
committed file is what this script writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

from scipy.integrate._ivp import dop853_coefficients as c

ENGINE = Path(__file__).resolve().parent.parent / "src" / "leglab" / "engine"
TARGET = ENGINE / "_dop853_unrolled.py"
# other dynamics: (module file, state size, module of the right-hand side, its name)
GENERIC = [(Path(__file__).resolve().parent.parent / "src" / "leglab" / "control" / "_dop853_hopper.py",
            5, "._dynamics", "hopper_rhs"),
           (Path(__file__).resolve().parent.parent / "src" / "leglab" / "quadruped" / "_dop853_quadruped.py",
            6, "._dynamics", "quadruped_rhs")]
N_EXT = 16
LAWS = Path(__file__).resolve().parent.parent / "src" / "leglab" / "legs" / "_laws.py"
HOPPER_LANES = Path(__file__).resolve().parent.parent / "src" / "leglab" / "control" / "_hopper_lanes.py"



def _layouts():
    """leglab's own layout declaration, read without importing the package (whose engine
    imports the file this script writes): its packages stand in as empty modules."""
    import types

    for name in ("leglab", "leglab.engine", "leglab.legs", "leglab.control"):
        if name not in sys.modules:
            package = types.ModuleType(name)
            package.__path__ = [str(ENGINE.parent.joinpath(*name.split(".")[1:]))]
            sys.modules[name] = package
    import leglab.control._layout as hopper
    import leglab.engine._layout as layout

    return layout, hopper


_L, _HL = _layouts()
LANES, N_STAGES = _L.LANES, _L.N_STAGES
LIN_Y, LIN_H, LIN_K0, LIN_ROW = _L.LIN_Y, _L.LIN_H, _L.LIN_K0, _L.LIN_ROW
LOUT_K, LOUT_Y_NEW, LOUT_ERR, LOUT_GROW, LOUT_SHRINK, LOUT_G = (
    _L.LOUT_K, _L.LOUT_Y_NEW, _L.LOUT_ERR, _L.LOUT_GROW, _L.LOUT_SHRINK, _L.LOUT_G)


def combo(coeffs, rows, k, stage="K[{q}, {k}]"):
    """``sum(a_q * stage_q[k])`` in the tableau's order, exact zeros left out; ``stage``
    names stage ``q``'s component ``k``."""
    terms = [f"{float(a)!r} * {stage.format(q=q, k=k)}" for q, a in zip(rows, coeffs) if a != 0.0]
    return " + ".join(terms) if terms else "0.0"


def error_sums(n, indent, y, y_new, stage="K[{q}, {k}]"):
    """The error norm's two weighted sums ``e5``, ``e3`` (``y``/``y_new`` name component
    ``{k}`` of the state at either end of the step)."""
    out = [f"{indent}e5 = 0.0", f"{indent}e3 = 0.0"]
    for k in range(n):
        out += [f"{indent}w = 1.0 / (atol + max(abs({y.format(k=k)}), abs({y_new.format(k=k)})) * rtol)",
                f"{indent}e5 += (({combo(c.E5, range(N_STAGES + 1), k, stage)}) * w) ** 2",
                f"{indent}e3 += (({combo(c.E3, range(N_STAGES + 1), k, stage)}) * w) ** 2"]
    return out


def stage(lines, s, base, t_expr):
    """Stage ``s`` from state ``base``: four scalars, the acceleration, four stores."""
    for k in range(4):
        lines.append(f"    s{k} = {base}[{k}] + h * ({combo(c.A[s, :s], range(s), k)})")
    lines += ["    ax, az = stance_accel_call(row, 0, aux, inv_mass, s0, s1, s2, s3)",
              f"    K[{s}, 0] = s2", f"    K[{s}, 1] = s3", f"    K[{s}, 2] = ax", f"    K[{s}, 3] = az"]


def looped_stage(lines, s, base, into):
    """:func:`stage` with the stage's state in ``into`` (``{k}`` its component; storage free
    until the end), computed in a loop over the components: numba types the loop's body
    once (unrolled, it types each component's sums again), for a few nanoseconds more per
    stage (the state goes through memory), so only where a stage runs once per event."""
    x = [into.format(k=k) for k in range(4)]
    lines += ["    for k in range(4):",
              f"        {into.format(k='k')} = {base}[k] + h * ({combo(c.A[s, :s], range(s), 'k')})",
              f"    ax, az = stance_accel_call(row, 0, aux, inv_mass, {', '.join(x)})",
              f"    K[{s}, 0] = {x[2]}", f"    K[{s}, 1] = {x[3]}", f"    K[{s}, 2] = ax",
              f"    K[{s}, 3] = az"]


def error_norm_lines(n: int) -> list[str]:
    """``error_norm`` for a state of size ``n`` (both emitters)."""
    out = ['@njit(cache=True, error_model="numpy", inline="always")',
           "def error_norm(K, h, y, y_new, rtol, atol):",
           '    """SciPy\'s DOP853 error norm (5th- and 3rd-order estimators combined)."""']
    # a loop over the components, not unrolled: numba types the loop's body once (unrolled
    # sums are typed term by term, which lengthens a first step's compile), and LLVM unrolls it again
    out += ["    e5 = 0.0", "    e3 = 0.0", f"    for k in range({n}):",
            "        w = 1.0 / (atol + max(abs(y[k]), abs(y_new[k])) * rtol)",
            f"        e5 += (({combo(c.E5, range(N_STAGES + 1), 'k')}) * w) ** 2",
            f"        e3 += (({combo(c.E3, range(N_STAGES + 1), 'k')}) * w) ** 2"]
    return out + ["    if e5 == 0.0 and e3 == 0.0:", "        return 0.0",
                  f"    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * {n})", "", ""]


def interpolant_lines(n: int) -> list[str]:
    """The end of ``dense_coefficients``: the interpolant from the stages (both emitters)."""
    out = [f"    for k in range({n}):",
           "        dy = y_new[k] - y_old[k]",
           "        F[0, k] = dy",
           "        F[1, k] = h * K[0, k] - dy",
           f"        F[2, k] = 2.0 * dy - h * (K[{N_STAGES}, k] + K[0, k])"]
    for r in range(4):
        terms = " + ".join(f"{float(a)!r} * K[{q}, k]" for q, a in enumerate(c.D[r]) if a != 0.0)
        out += [f"        F[{3 + r}, k] = h * ({terms})"]
    return out


def pair_step() -> list[str]:
    """``rk_step2``: :func:`rk_step` for two stances (lanes a and b), stage by stage."""
    lanes = ("a", "b")

    out = ['@njit(**KERNEL)',
           "def rk_step2(row_a, row_b, aux, y_a, y_b, h_a, h_b, K_a, K_b, y_new_a, y_new_b):",
           '    """:func:`rk_step` for two independent stances at once, their stages interleaved."""',
           "    inv_mass_a = 1.0 / row_a[MASS]", "    inv_mass_b = 1.0 / row_b[MASS]"]
    for s in range(1, N_STAGES + 1):
        for lane in lanes:
            for k in range(4):
                coeffs, rows = (c.A[s, :s], range(s)) if s < N_STAGES else (c.B, range(N_STAGES))
                terms = combo(coeffs, rows, k, "K_" + lane + "[{q}, {k}]")
                out.append(f"    s{k}_{lane} = y_{lane}[{k}] + h_{lane} * ({terms})")
        for lane in lanes:
            if s == N_STAGES:
                out += [f"    y_new_{lane}[{k}] = s{k}_{lane}" for k in range(4)]
            out.append(f"    ax_{lane}, az_{lane} = stance_accel_pair(row_{lane}, 0, aux, inv_mass_{lane}, "
                       f"s0_{lane}, s1_{lane}, s2_{lane}, s3_{lane})")
            out += [f"    K_{lane}[{s}, 0] = s2_{lane}", f"    K_{lane}[{s}, 1] = s3_{lane}",
                    f"    K_{lane}[{s}, 2] = ax_{lane}", f"    K_{lane}[{s}, 3] = az_{lane}"]
    return out + ["", ""]


def lanes_step(kind: str) -> list[str]:
    """``rk_lanes_<kind>``: ``rk_step`` + ``error_norm`` + factors + event values, per lane."""
    def at(row):
        return f"{row * LANES} + l" if row else "l"

    law = kind.upper()
    out = ["@njit(**KERNEL)",
           f"def rk_lanes_{kind}(lin, lout, aux, rtol, atol):",
           f'    """One DOP853 step in each of the ``LANES`` lanes (the {kind} law): stages, new',
           '    state, error norm, step-size factors and event values into ``lout``."""',
           "    for l in range(LANES):",
           f"        h = lin[{at(LIN_H)}]",
           f"        o = {LIN_ROW * LANES} + l",
           "        inv_mass = 1.0 / lin[o + MASS * LANES]"]
    out += [f"        y{k} = lin[{at(LIN_Y + k)}]" for k in range(4)]
    out += [f"        k0_{k} = lin[{at(LIN_K0 + k)}]" for k in range(4)]
    for s in range(1, N_STAGES + 1):
        coeffs, rows = (c.A[s, :s], range(s)) if s < N_STAGES else (c.B, range(N_STAGES))
        name = "n" if s == N_STAGES else "s"
        out += [f"        {name}{k} = y{k} + h * ({combo(coeffs, rows, k, 'k{q}_{k}')})" for k in range(4)]
        out += [(f"        ax, az = stance_accel_of(lin, o, LANES, aux, inv_mass, {law}, {name}0, {name}1, "
                 f"{name}2, {name}3)"),
                f"        k{s}_0 = {name}2", f"        k{s}_1 = {name}3", f"        k{s}_2 = ax", f"        k{s}_3 = az"]
        out += [f"        lout[{at(LOUT_K + 4 * (s - 1) + k)}] = k{s}_{k}" for k in range(4)]
    out += [f"        lout[{at(LOUT_Y_NEW + k)}] = n{k}" for k in range(4)]
    out += error_sums(4, "        ", "y{k}", "n{k}", "k{q}_{k}")
    out += ["        if e5 == 0.0 and e3 == 0.0:", "            err = 0.0", "        else:",
            "            err = abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * 4)",
            f"        lout[{at(LOUT_ERR)}] = err",
            f"        lout[{at(LOUT_GROW)}] = growth(err)",
            f"        lout[{at(LOUT_SHRINK)}] = shrink(err)",
            "        length = math.sqrt(n0 * n0 + n1 * n1)",
            f"        lout[{at(LOUT_G)}] = length - lin[o + L_LO * LANES]",
            f"        lout[{at(LOUT_G + 1)}] = n1",
            f"        lout[{at(LOUT_G + 2)}] = n2",
            f"        lout[{at(LOUT_G + 3)}] = length - lin[o + MIN_LENGTH * LANES]",
            # the unloading event F·L/m from the acceleration at the new state (the last stage's)
            f"        lout[{at(LOUT_G + 4)}] = ax * n0 + (az + lin[o + GRAVITY * LANES]) * n1", "", ""]
    return out


def tangent_lines() -> list[str]:
    """``tangent_step``: the derivatives of ``rk_step``'s stages in two directions (the
    variational equations on the state's mesh), the stages in scalars."""
    out = ["@njit(**KERNEL)",
           "def tangent_step(row, aux, h, y, K, P, P_new):",
           '    """Advance the tangent ``P`` (``P[c, k] = ∂y_k/∂z_c``, two directions) over the step of',
           '    size ``h`` from ``y`` whose stages ``rk_step`` left in ``K``, into ``P_new``."""',
           "    inv_mass = 1.0 / row[MASS]"]
    for s in range(N_STAGES):
        if s == 0:
            out += [f"    s{k} = y[{k}]" for k in range(4)]
        else:
            out += [f"    s{k} = y[{k}] + h * ({combo(c.A[s, :s], range(s), k)})" for k in range(4)]
        out.append("    q, w0, w1, w2, w3 = tangent_coefficients(row, aux, inv_mass, s0, s1, s2, s3)")
        for d in range(2):
            for k in range(4):
                terms = combo(c.A[s, :s], range(s), k, "p{q}_" + f"{d}_" + "{k}") if s else "0.0"
                out.append(f"    t{k} = P[{d}, {k}]" + (f" + h * ({terms})" if s else ""))
            out += ["    dq = w0 * t0 + w1 * t1 + w2 * t2 + w3 * t3",
                    f"    p{s}_{d}_0 = t2", f"    p{s}_{d}_1 = t3",
                    f"    p{s}_{d}_2 = dq * s0 + q * t0", f"    p{s}_{d}_3 = dq * s1 + q * t1"]
    for d in range(2):
        for k in range(4):
            terms = combo(c.B, range(N_STAGES), k, "p{q}_" + f"{d}_" + "{k}")
            out.append(f"    P_new[{d}, {k}] = P[{d}, {k}] + h * ({terms})")
    return out + ["", ""]


def lane_laws() -> list[str]:
    """The names of the laws with lane kernels: the keys of ``LANE_LAWS`` in
    ``leglab/legs/_laws.py`` (read from its source: no import needed)."""
    import ast

    tree = ast.parse(LAWS.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "LANE_LAWS" for t in node.targets):
            return [k.value for k in node.value.keys]
    raise RuntimeError(f"no LANE_LAWS in {LAWS}")


def law_imports() -> str:
    """The import line of the lane laws' code constants (a name's upper case)."""
    return f"from ..legs._laws import {', '.join(sorted(n.upper() for n in lane_laws()))}"


def source() -> str:
    out = ['"""Generated by tools/generate_dop853.py from SciPy\'s DOP853 tableau: do not edit.', "",
           "The passive stance state is (x, z, vx, vz); see the generator for why it is unrolled.",
           '"""', "", "import math", "", "from numba import njit", "", "from .._jit import KERNEL", law_imports(),
           "from ._layout import GRAVITY, L_LO, LANES, MASS, MIN_LENGTH", "from ._stepsize import growth, shrink",
           "from .dynamics import stance_accel_call, stance_accel_of, stance_accel_pair, tangent_coefficients",
           "", ""]
    out += ['@njit(**KERNEL)',
            "def rk_step(row, aux, t, y, h, K, y_new):",
            '    """One DOP853 step from ``y`` with ``K[0]`` = f(y): ``K[1:13]`` (``K[12]`` = f at the',
            '    new point) and ``y_new``."""', "    inv_mass = 1.0 / row[MASS]"]
    for s in range(1, N_STAGES):
        stage(out, s, "y", None)
    for k in range(4):
        out.append(f"    y_new[{k}] = y[{k}] + h * ({combo(c.B, range(N_STAGES), k)})")
    out += ["    ax, az = stance_accel_call(row, 0, aux, inv_mass, y_new[0], y_new[1], y_new[2], y_new[3])",
            f"    K[{N_STAGES}, 0] = y_new[2]", f"    K[{N_STAGES}, 1] = y_new[3]",
            f"    K[{N_STAGES}, 2] = ax", f"    K[{N_STAGES}, 3] = az", "", ""]
    out += pair_step() + tangent_lines()
    for name in lane_laws():
        out += lanes_step(name)
    out += error_norm_lines(4)
    out += ['@njit(**KERNEL)',
            "def dense_coefficients(row, aux, h, y_old, y_new, K, F):",
            '    """The 7th-order interpolant of the last step into ``F[7, 4]``."""',
            "    inv_mass = 1.0 / row[MASS]"]
    for s in range(N_STAGES + 1, N_EXT):
        looped_stage(out, s, "y_old", "F[0, {k}]")  # (F is written at the end)
    out += interpolant_lines(4)
    return "\n".join(out) + "\n"


def generic_source(n: int, module: str, rhs: str) -> str:
    """The same three kernels for any state size and a right-hand side
    ``rhs(row, aux, t, s0, ..., s{n-1}) -> (d0, ..., d{n-1})``, inlined into every stage, the
    interpolant's three extra stages too (the hopper samples each stance step's interpolant
    for its table; its ``rhs`` is a small dispatch to the phases' own calls)."""
    state = ", ".join(f"s{k}" for k in range(n))
    derivs = ", ".join(f"d{k}" for k in range(n))

    def gstage(lines, s, base, t_expr, rhs=rhs):
        for k in range(n):
            lines.append(f"    s{k} = {base}[{k}] + h * ({combo(c.A[s, :s], range(s), k)})")
        lines.append(f"    {derivs} = {rhs}(row, aux, {t_expr}, {state})")
        for k in range(n):
            lines.append(f"    K[{s}, {k}] = d{k}")

    def looped_gstage(lines, s, base, t_expr, rhs):
        """The interpolant's stage, its state in ``F[0]`` (see :func:`looped_stage`)."""
        lines += [f"    for k in range({n}):",
                  f"        F[0, k] = {base}[k] + h * ({combo(c.A[s, :s], range(s), 'k')})",
                  f"    {derivs} = {rhs}(row, aux, {t_expr}, "
                  + ", ".join(f"F[0, {k}]" for k in range(n)) + ")"]
        for k in range(n):
            lines.append(f"    K[{s}, {k}] = d{k}")

    out = ['"""Generated by tools/generate_dop853.py from SciPy\'s DOP853 tableau: do not edit.', "",
           f"State size {n}; right-hand side ``{rhs}``; see the generator for why it is unrolled.",
           '"""', "", "import math", "", "from numba import njit", "", "from .._jit import KERNEL", f"from {module} import {rhs}", "", ""]
    out += ['@njit(cache=True, error_model="numpy", inline="always")',
            "def rk_step(row, aux, t, y, h, K, y_new):",
            '    """One DOP853 step from ``y`` with ``K[0]`` = f(t, y): ``K[1:13]`` and ``y_new``."""']
    for s_ in range(1, N_STAGES):
        gstage(out, s_, "y", f"t + {float(c.C[s_])!r} * h")
    for k in range(n):
        out.append(f"    y_new[{k}] = y[{k}] + h * ({combo(c.B, range(N_STAGES), k)})")
    out.append(f"    {derivs} = {rhs}(row, aux, t + h, " + ", ".join(f"y_new[{k}]" for k in range(n)) + ")")
    for k in range(n):
        out.append(f"    K[{N_STAGES}, {k}] = d{k}")
    out += ["", ""] + error_norm_lines(n)
    out += ['@njit(**KERNEL)',
            "def dense_coefficients(row, aux, t, h, y_old, y_new, K, F):",
            f'    """The 7th-order interpolant of the last step into ``F[7, {n}]``."""']
    for s_ in range(N_STAGES + 1, N_EXT):
        looped_gstage(out, s_, "y_old", f"t + {float(c.C[s_])!r} * h", rhs)
    out += interpolant_lines(n)
    return "\n".join(out) + "\n"


def hopper_lanes_source() -> str:
    """``leglab.control._hopper_lanes``: the hopper's DOP853 step (``_dop853_hopper.rk_step``)
    in ``LANES`` SIMD lanes, one kernel for flights and one per laned leg law for stances, and
    the commands each lane's step needs, computed lane by lane before it."""
    H = _HL
    n = H.STATE_SIZE

    def at(slot):
        return f"{slot * LANES} + l" if slot else "l"

    times = [f"t + {float(c.C[e + 1])!r} * h" for e in range(H.N_EVALS - 1)] + ["t + h"]
    out = ['"""Generated by tools/generate_dop853.py from SciPy\'s DOP853 tableau: do not edit.', "",
           "The controlled hopper's DOP853 step in SIMD lanes: ``rk_step`` of",
           "``leglab.control._dop853_hopper`` for ``LANES`` phases at once, the same operations in",
           "the same order (the same numbers, bit for bit).  The motor's commands and the leg's",
           "commanded length depend on time only; :func:`set_commands` computes them for one lane's",
           "step before it (the replayed table, a lookup per time, would keep the lanes' loop from",
           "vectorizing).  The lanes' layouts are ``LANE_IN`` and ``LANE_OUT`` of",
           "``leglab.control._layout``.",
           '"""', "", "from numba import njit", "", "from .._jit import KERNEL",
           "from ..engine._layout import LANES",
           law_imports(),
           "from . import _layout as H",
           "from ._dynamics import flight_length, flight_rhs_of, motor, stance_commands, stance_rhs_of", "", "",
           "@njit(**KERNEL)",
           "def set_lane(p, y, h, k0, lin, l):",
           '    """Lane ``l`` of ``lin``: the hopper row ``p``, the state ``y``, the step size ``h`` and',
           '    f at the state, ``k0`` (the commands are :func:`set_commands`\')."""',
           "    for q in range(H.STATE_SIZE):",
           "        lin[(H.LIN_Y + q) * LANES + l] = y[q]",
           "        lin[(H.LIN_K0 + q) * LANES + l] = k0[q]",
           "    lin[H.LIN_H * LANES + l] = h",
           "    for q in range(H.WIDTH):",
           "        lin[(H.LIN_ROW + q) * LANES + l] = p[q]", "", "",
           "@njit(**KERNEL)",
           "def set_commands(p, aux, t, h, lin, l):",
           '    """The commands at each of the step\'s times after its first, for the phase of row ``p``',
           "    (tables ``aux``) from ``t`` with step ``h``, into lane ``l`` of ``lin``: in flight the",
           "    motor's angle and rate and the commanded leg length, in stance :func:`stance_commands`",
           '    (the motor\'s angle and rate, and the leg near which the leg angle is taken)."""',
           "    if p[H.PHASE] == H.FLIGHT:"]
    for e, tt in enumerate(times):
        slot = H.LIN_CMD + H.COMMANDS * e
        out += [f"        angle, rate = motor(p, aux, {tt})",
                f"        lin[{at(slot)}] = angle", f"        lin[{at(slot + 1)}] = rate",
                f"        lin[{at(slot + 2)}] = flight_length(p, {tt})"]
    out += ["        return"]
    for e, tt in enumerate(times):
        slot = H.LIN_CMD + H.COMMANDS * e
        out += [f"    angle, rate, ref, ref_x, ref_z = stance_commands(p, aux, {tt})"]
        out += [f"    lin[{at(slot + q)}] = {name}" for q, name in enumerate(("angle", "rate", "ref", "ref_x", "ref_z"))]
    out += ["", ""]

    def kernel(kind):
        name = "rk_lanes_flight" if kind is None else f"rk_lanes_stance_{kind}"
        what = "flights" if kind is None else f"stances (the {kind} law)"
        lines = ["@njit(**KERNEL)",
                 f"def {name}(lin, lout, aux):",
                 f'    """One DOP853 step in each of the ``LANES`` lanes, {what}: f at the step\'s',
                 '    times after its first and the new state into ``lout``."""',
                 "    for l in range(LANES):",
                 f"        h = lin[{at(H.LIN_H)}]",
                 f"        o = {H.LIN_ROW * LANES} + l"]
        lines += [f"        y{k} = lin[{at(H.LIN_Y + k)}]" for k in range(n)]
        lines += [f"        k0_{k} = lin[{at(H.LIN_K0 + k)}]" for k in range(n)]
        for e in range(H.N_EVALS):
            s_ = e + 1
            last = s_ == H.N_EVALS
            coeffs, rows = (c.B, range(N_STAGES)) if last else (c.A[s_, :s_], range(s_))
            v = "n" if last else "s"
            # (the stages' state: what the phase's right-hand side reads, the flight's angle and
            # rate, the stance's COM; the new state whole)
            used = n if last else (2 if kind is None else 4)
            lines += [f"        {v}{k} = y{k} + h * ({combo(coeffs, rows, k, 'k{q}_{k}')})" for k in range(used)]
            cmd = H.LIN_CMD + H.COMMANDS * e
            if kind is None:
                lines += [f"        k{s_}_0, k{s_}_1 = flight_rhs_of(lin, o, LANES, lin[{at(cmd + 2)}], "
                          f"lin[{at(cmd)}], lin[{at(cmd + 1)}], {v}0, {v}1)"]
                lines += [f"        k{s_}_{k} = 0.0" for k in range(2, n)]
            else:
                lines += [f"        {', '.join(f'k{s_}_{k}' for k in range(n))} = stance_rhs_of("
                          f"lin, o, LANES, aux, {kind.upper()}, "
                          f"{', '.join(f'lin[{at(cmd + q)}]' for q in range(H.COMMANDS))}, "
                          f"{', '.join(f'{v}{k}' for k in range(4))})"]
            lines += [f"        lout[{at(H.LOUT_K + n * e + k)}] = k{s_}_{k}" for k in range(n)]
        lines += [f"        lout[{at(H.LOUT_Y_NEW + k)}] = n{k}" for k in range(n)]
        return lines + ["", ""]

    out += kernel(None)
    for name in lane_laws():
        out += kernel(name)
    return "\n".join(out).rstrip() + "\n"


def outputs():
    yield TARGET, source()
    yield HOPPER_LANES, hopper_lanes_source()
    for path, n, module, rhs in GENERIC:
        yield path, generic_source(n, module, rhs)


def main(check: bool = False) -> int:
    stale = 0
    for path, text in outputs():
        if check:
            stale += not path.exists() or path.read_text() != text
        else:
            path.write_text(text)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main(check="--check" in sys.argv))
