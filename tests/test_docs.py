"""The tutorial and the README's example run as written."""

import re
from pathlib import Path

import matplotlib.pyplot as plt
import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.slow  # (see pyproject's markers)


def python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


@pytest.mark.parametrize("doc", ["docs/tutorial.md", "README.md", "docs/hopper.md", "docs/quadruped.md",
                                 "docs/robustness.md"])
def test_doc_runs(doc, tmp_path, monkeypatch):
    blocks = python_blocks(ROOT / doc)
    assert blocks
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile("\n".join(blocks), doc, "exec"), namespace)
    plt.close("all")


def _build_site(root, tmp_path):
    import subprocess
    import sys

    mkdocs = Path(sys.executable).with_name("mkdocs")
    return subprocess.run([str(mkdocs), "build", "--strict", "-f", str(root / "mkdocs.yml"),
                           "-d", str(tmp_path / "site")], capture_output=True, text=True,
                          cwd=root, timeout=600)


def test_documentation_site_builds_strictly(tmp_path):
    """`make docs`: every page and the API reference from the docstrings, no warning."""
    done = _build_site(ROOT, tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "continue_gait" in api and "rough_ground" in api


def test_a_broken_reference_fails_the_build(tmp_path):
    import shutil

    copy = tmp_path / "repo"
    shutil.copytree(ROOT / "docs", copy / "docs")
    shutil.copy(ROOT / "mkdocs.yml", copy / "mkdocs.yml")
    shutil.copytree(ROOT / "src", copy / "src", ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    page = copy / "docs" / "api.md"
    page.write_text(page.read_text() + "\nSee [the missing page](missing.md).\n")
    done = _build_site(copy, tmp_path)
    assert done.returncode != 0 and "missing.md" in done.stderr
