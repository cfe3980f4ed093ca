"""docs/developing.md's recipes, followed as written: a leg law with SIMD lanes added in the
three files the recipe names (and a generator run) runs in single steps, in pairs and in
lanes, bit for bit alike and as its own ``force()`` says.

The recipe is applied to a copy of the package, which compiles in a cache of its own, so
that nothing here touches the installed engine."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

#: the toy law: F = k (L0 - L) (1 + c (L0 - L) / L0), a spring that stiffens as it shortens
LAW_EDITS = [
    ("TABULATED = 4\n", "TABULATED = 4\nQUADRATIC = 5\n"),
    ('    TABULATED: ("rest_length", "aux_start", "knots"),\n',
     '    TABULATED: ("rest_length", "aux_start", "knots"),\n'
     '    QUADRATIC: ("rest_length", "stiffness", "curvature"),\n'),
    ('LANE_LAWS = {"telescopic": TELESCOPIC, "pantograph": PANTOGRAPH, "power_law": POWER_LAW}',
     'LANE_LAWS = {"telescopic": TELESCOPIC, "pantograph": PANTOGRAPH, "power_law": POWER_LAW,\n'
     '             "quadratic": QUADRATIC}'),
    ('TAB_AUX_START, TAB_KNOTS = slot(TABULATED, "aux_start"), slot(TABULATED, "knots")\n',
     'TAB_AUX_START, TAB_KNOTS = slot(TABULATED, "aux_start"), slot(TABULATED, "knots")\n'
     'QUAD_STIFFNESS, QUAD_CURVATURE = slot(QUADRATIC, "stiffness"), slot(QUADRATIC, "curvature")\n'),
    ("    else:\n        force = _other_law(p, o, aux, length, kind)  # scalar rows only (s = 1)\n",
     "    elif kind == QUADRATIC:\n"
     "        dl = p[o + REST_LENGTH * s] - length\n"
     "        force = p[o + QUAD_STIFFNESS * s] * dl * (1.0 + p[o + QUAD_CURVATURE * s] * dl / p[o + REST_LENGTH * s])\n"
     "    else:\n        force = _other_law(p, o, aux, length, kind)  # scalar rows only (s = 1)\n"),
    ("    elif kind == TABULATED:\n        slope = _tabulated_slope(",
     "    elif kind == QUADRATIC:\n"
     "        dl = p[o + REST_LENGTH] - length\n"
     "        slope = -p[o + QUAD_STIFFNESS] * (1.0 + 2.0 * p[o + QUAD_CURVATURE] * dl / p[o + REST_LENGTH])\n"
     "    elif kind == TABULATED:\n        slope = _tabulated_slope("),
]

LEG_MODULE = '''\
"""A spring that stiffens as it shortens (the recipe's toy law)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from .._validate import check_positive
from ._base import AbstractLeg
from ._laws import QUADRATIC


@dataclass(frozen=True)
class Quadratic(AbstractLeg):
    """``F = k (L0 - L) (1 + c (L0 - L) / L0)``."""

    rest_length: float
    stiffness: float
    curvature: float

    FIELDS = {"curvature": ("1", "stiffening c")}

    def __post_init__(self):
        check_positive("rest_length", self.rest_length, "m", scalar=True)
        check_positive("stiffness", self.stiffness, "N/m", scalar=True)
        check_positive("curvature", self.curvature, "1", scalar=True)

    @classmethod
    def example(cls):
        return cls(1.0, 15e3, 3.0)

    def with_k10(self, k10):
        return dataclasses.replace(self, stiffness=k10 / (1.0 + 0.1 * self.curvature))

    @property
    def min_length(self):
        return 0.0

    def _force(self, length):
        dl = self.rest_length - length
        return self.stiffness * dl * (1.0 + self.curvature * dl / self.rest_length)

    def _potential(self, length):
        dl = self.rest_length - length
        return self.stiffness * (dl ** 2 / 2 + self.curvature * dl ** 3 / (3 * self.rest_length))

    def _law(self):
        return QUADRATIC, {"rest_length": self.rest_length, "stiffness": self.stiffness,
                           "curvature": self.curvature}
'''

CHECK = textwrap.dedent('''
    import math
    import numpy as np
    import leglab
    from leglab.engine.batch import lane_law
    from leglab.legs import Quadratic
    from reference import reference_for

    assert 'copy' in leglab.__file__, leglab.__file__  # (the copy, not the installed package)
    leg = Quadratic.example()
    L = np.linspace(0.6, 1.0, 41)
    np.testing.assert_allclose(leg.axial_force(L), leg.force(L), rtol=1e-13, atol=1e-9)
    runner = leglab.SpringMass(leg, 80.0, math.radians(68.0))
    assert "curvature" in runner.parameters and "k10" in runner.parameters
    assert abs(runner.replace(k10=20e3).leg.k10 - 20e3) < 1e-6
    ys = np.linspace(0.98, 1.08, 16)
    vs = np.linspace(4.5, 5.5, 16)
    # lanes: one law throughout; pairs: beside a two-segment leg, which has no lanes
    assert lane_law(np.stack([runner.pack()] * 16)) == 5
    lanes = leglab.steps_to_fall([runner] * 16, ys, vs, max_steps=6)
    other = leglab.SpringMass(leglab.TwoSegment.example(), 80.0, math.radians(68.0))
    pairs = leglab.steps_to_fall([runner, other] * 16, np.repeat(ys, 2), np.repeat(vs, 2), max_steps=6)
    for k in range(16):
        y, v, steps = float(ys[k]), float(vs[k]), 0
        while steps < 6 and y >= runner.touchdown_height and v > 0:  # (step() refuses others)
            r = leglab.step(runner, y, v)
            if r.status is not leglab.StepStatus.OK:
                break
            y, v, steps = r.apex_height, r.speed, steps + 1
        assert lanes.steps[k] == steps == pairs.steps[2 * k], (k, lanes.steps[k], steps)
        if steps == 6:  # bit for bit
            assert (lanes.apex_height[k], lanes.speed[k]) == (y, v)
            assert (pairs.apex_height[2 * k], pairs.speed[2 * k]) == (y, v)
    # and one step against SciPy's DOP853 on the leg's own NumPy force
    r = leglab.step(runner, 1.0, 5.0, rtol=1e-12, atol=1e-14)
    ref = reference_for(runner, 1.0, 5.0)
    assert ref["ok"] and abs(r.apex_height - ref["apex_height"]) < 1e-9 and abs(r.speed - ref["speed"]) < 1e-9
    assert int(lanes.steps.min()) >= 1 and int((lanes.steps == 6).sum()) >= 4  # (runs to compare)
    print("recipe ok", int(lanes.steps.sum()))
''')


@pytest.mark.slow
def test_a_leg_law_added_by_the_recipe_runs_in_steps_pairs_and_lanes(tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(REPO / "src" / "leglab", copy / "src" / "leglab",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "tools", copy / "tools", ignore=shutil.ignore_patterns("__pycache__"))
    package = copy / "src" / "leglab"
    before = {p: p.read_bytes() for p in package.rglob("*.py")}

    # the recipe: 1. the law (legs/_laws.py), 2. the leg class, 3. its export
    laws = package / "legs" / "_laws.py"
    text = laws.read_text()
    for old, new in LAW_EDITS:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    laws.write_text(text)
    (package / "legs" / "quadratic.py").write_text(LEG_MODULE)
    init = package / "legs" / "__init__.py"
    init.write_text(init.read_text().replace(
        "from .pantograph import Pantograph as Pantograph\n",
        "from .pantograph import Pantograph as Pantograph\nfrom .quadratic import Quadratic as Quadratic\n"))
    touched = {p.relative_to(package).as_posix() for p in package.rglob("*.py")
               if before.get(p) != p.read_bytes()}
    assert touched == {"legs/_laws.py", "legs/quadratic.py", "legs/__init__.py"}

    # then the generator writes the law's lane kernels
    subprocess.run([sys.executable, str(copy / "tools" / "generate_dop853.py")], check=True)
    assert "def rk_lanes_quadratic(" in (package / "engine" / "_dop853_unrolled.py").read_text()

    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(copy / "src"), str(REPO / "tests")]),
                        "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, "-c", CHECK], env=env, capture_output=True, text=True,
                          timeout=1500, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-4000:]
    assert "recipe ok" in done.stdout
