"""Compiling the engine ahead of its first use, in parallel processes (leglab.warmup)."""

import os
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from leglab import warmup
from leglab.cli import app


def test_bad_tasks_and_jobs_are_refused_before_any_work():
    with pytest.raises(ValueError, match="tasks: unknown 'everything'; valid: 'the bounding quadruped', 'the controlled hopper'"):
        warmup.compile_engine(["everything"])
    with pytest.raises(ValueError, match="jobs must be an integer >= 1, got 0"):
        warmup.compile_engine(["single steps"], jobs=0)
    runner = CliRunner()
    result = runner.invoke(app, ["compile", "--jobs", "0"])
    assert result.exit_code == 2 and "--jobs must be >= 1, got 0" in result.output
    result = runner.invoke(app, ["compile", "--task", "nonsense"])
    assert result.exit_code == 2 and "valid: 'the bounding quadruped', 'the controlled hopper'" in result.output


def test_a_task_runs_in_a_process_of_its_own():
    """The suite's cache is warm, so the task loads its kernels; it must still run its
    call in a fresh (spawned) interpreter and report its time."""
    heard = []
    seconds = warmup.compile_engine(["apex-map stability maps"], jobs=1, echo=heard.append)
    assert list(seconds) == ["apex-map stability maps"] and seconds["apex-map stability maps"] > 0
    assert heard == [f"  compiled apex-map stability maps ({seconds['apex-map stability maps']:.0f} s)"]


def test_cache_is_cold_in_an_empty_cache_folder(tmp_path):
    import leglab

    leglab.step(leglab.SpringMass(leglab.Telescopic(1.0, 2e4), 80.0, 1.2), 1.0, 5.0)
    assert not warmup.cache_is_cold()  # a kernel has run: its cache is on disk
    code = "from leglab.warmup import cache_is_cold; print(cache_is_cold())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))).stdout
    assert out.strip() == "True"


def test_if_cold_skips_a_warm_cache():
    import leglab

    leglab.step(leglab.SpringMass(leglab.Telescopic(1.0, 2e4), 80.0, 1.2), 1.0, 5.0)
    result = CliRunner().invoke(app, ["compile", "--if-cold"])
    assert result.exit_code == 0 and "nothing to compile" in result.output
