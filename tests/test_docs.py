"""The tutorial and the README's example run as written."""

import re
from pathlib import Path

import matplotlib.pyplot as plt
import pytest

ROOT = Path(__file__).resolve().parent.parent


def python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


@pytest.mark.parametrize("doc", ["docs/tutorial.md", "README.md", "docs/hopper.md",
                                 "docs/robustness.md"])
def test_doc_runs(doc, tmp_path, monkeypatch):
    blocks = python_blocks(ROOT / doc)
    assert blocks
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile("\n".join(blocks), doc, "exec"), namespace)
    plt.close("all")
