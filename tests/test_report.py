"""The HTML report in a real browser (headless Chromium driven by Playwright): the page loads
without console errors, every image loads, every table has rows, and hovering a stable cell of
an interactive map shows its parameters and steps.

Skipped, with the reason, where no browser is found, unless LEGLAB_REQUIRE_BROWSER=1 (set by
.ci/run, which installs Chromium): then a missing browser fails the test.
"""

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import leglab
from leglab.experiments import load_experiment, run_experiment
from leglab.report import animations, experiment_section, write_report

pytestmark = pytest.mark.slow  # (see pyproject's markers)

TOML = """title = "A small report"
figure = "Seyfarth et al. 2002, Fig. 2A (coarse)"
description = "The SLIP's α0 × k plane and its α0 branch."

[model]
leg = "telescopic"
rest_length = 1.0
stiffness = 20000.0
mass = 80.0
angle_of_attack_deg = 68.0

[[maps]]
name = "alpha_k"
method = "steps_to_fall"
fixed = { speed = 5.0, apex_height = 1.0 }
sweep = { angle_of_attack_deg = [60.0, 76.0, 17], stiffness = [10000.0, 40000.0, 13] }

[[branches]]
name = "alpha"
parameter = "angle_of_attack_deg"
range = [64.0, 72.0]
fixed = { speed = 5.0, apex_height = 1.0 }

[[published]]
quantity = "stable fraction of the plane (a table row of the report's machinery)"
published = "n/a"
source = "this test"
map = "alpha_k"
measure = "stable_fraction"
"""


def _browser():
    exe = os.environ.get("LEGLAB_CHROMIUM") or shutil.which("chromium") or \
        shutil.which("chromium-browser") or shutil.which("google-chrome")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        exe = None
        why = "the playwright package is not installed"
    else:
        why = "no Chromium found (set LEGLAB_CHROMIUM or install Debian's chromium)"
    if exe is None:
        if os.environ.get("LEGLAB_REQUIRE_BROWSER") == "1":
            pytest.fail(f"LEGLAB_REQUIRE_BROWSER=1 but {why}")
        pytest.skip(why)
    return exe


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    path = out / "small.toml"
    path.write_text(TOML)
    exp = load_experiment(path)
    summaries = run_experiment(exp, out, echo=lambda s: None)
    page = write_report(out, [experiment_section(exp, summaries, out, 1.0, 1.0)], animations(out))
    return page, leglab.load(out / "small" / "alpha_k.nc")


def test_report_in_a_real_browser(report):
    exe = _browser()
    from playwright.sync_api import sync_playwright

    page_path, ds = report
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        errors = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(Path(page_path).resolve().as_uri())
        page.wait_for_function("document.querySelectorAll('.map .main-svg').length > 0")
        assert errors == []
        images = page.evaluate("Array.from(document.images).map(i => [i.src, i.complete && "
                               "i.naturalWidth > 0])")
        assert len(images) >= 5 and all(ok for _, ok in images), images
        assert any(src.endswith(".gif") for src, _ in images)  # the animations
        rows = page.evaluate("Array.from(document.querySelectorAll('table')).map(t => t.rows.length)")
        assert rows and all(r > 1 for r in rows)
        # hover a stable cell (25 steps) of the interactive map
        steps = ds.steps.transpose("stiffness", "angle_of_attack").values
        j, i = np.argwhere(steps == 25)[len(np.argwhere(steps == 25)) // 2]
        alpha = float(np.degrees(ds.angle_of_attack.values[i]))
        k = float(ds.stiffness.values[j]) * 1e-3
        page.locator("#map0").scroll_into_view_if_needed()
        x, y = page.evaluate(
            "([a, k]) => { const gd = document.getElementById('map0'); const r = "
            "gd.getBoundingClientRect(); const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;"
            " return [r.left + xa._offset + xa.l2p(a), r.top + ya._offset + ya.l2p(k)]; }",
            [alpha, k])
        page.mouse.move(x, y)
        tip = page.wait_for_selector("#map0 .hovertext", timeout=5000)
        text = tip.text_content()
        assert "steps = 25" in text and f"{alpha:.4g}" in text
        browser.close()


def test_report_is_self_contained(report):
    """No network needed: every src and href of the page is a file beside it."""
    page_path, _ = report
    text = Path(page_path).read_text()
    assert "http://" not in text and "https://" not in text
    folder = Path(page_path).parent
    import re

    for ref in re.findall(r"(?:src|href)='([^']+)'", text):
        assert (folder / ref).exists(), ref
