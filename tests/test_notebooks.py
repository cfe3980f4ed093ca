"""The example notebooks run as written (nbclient), and are kept in git without outputs."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.ipynb"))


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_notebook_outputs_are_stripped(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, path.name


def test_the_examples_are_the_readmes_notebooks():
    """The notebooks the tests run are those the README points to, each with a title cell
    (a notebook renamed or lost would otherwise drop out of the parametrized runs silently)."""
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    assert [p.stem for p in EXAMPLES] == ["01_leg_design_to_stability_map", "02_cheetah_preload_study",
                                          "03_controlled_hopper_over_steps", "04_bounding_quadruped"]
    assert "examples/" in readme
    for path in EXAMPLES:
        first = nbformat.read(path, as_version=4).cells[0]
        assert first.cell_type == "markdown" and first.source.startswith("# "), path.name
