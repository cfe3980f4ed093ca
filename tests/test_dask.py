"""Sweeps on a Dask cluster of worker processes: the same map as local threads, even
when a worker dies in the middle; and the command line's --scheduler."""

import math
import os
import signal
import threading
import time

import numpy as np
import xarray as xr
import pytest
from typer.testing import CliRunner

import leglab
from leglab.cli import app

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.slow  # (see pyproject's markers)

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
SWEEP = {"angle_of_attack": np.radians(np.linspace(60, 75, 32)), "stiffness": np.linspace(1e4, 4e4, 8)}
BLOCK = 4
N_BLOCKS = 32 * 8 // BLOCK


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, silence_logs=50) as cluster:
        yield cluster


def finished_tasks(client):
    return client.run_on_scheduler(
        lambda dask_scheduler: sum(ts.state == "memory" for ts in dask_scheduler.tasks.values()))


def test_sweep_survives_a_killed_worker(cluster):
    local = leglab.stability_map(SLIP, SWEEP, method="apex_map", speed=5.0, samples=60)
    with distributed.Client(cluster) as client:
        client.wait_for_workers(2)
        box = {}

        def sweep():
            box["ds"] = leglab.stability_map(SLIP, SWEEP, method="apex_map", speed=5.0, samples=60,
                                             client=client, block_size=BLOCK)

        runner = threading.Thread(target=sweep)
        runner.start()
        deadline = time.time() + 120
        while finished_tasks(client) < 3 and time.time() < deadline and runner.is_alive():
            time.sleep(0.02)
        assert runner.is_alive(), "the sweep ended before a worker could be killed"
        done_before = finished_tasks(client)
        victim = sorted(client.run(os.getpid).values())[0]
        os.kill(victim, signal.SIGKILL)  # a worker process dies mid-sweep
        runner.join(300)
        assert not runner.is_alive()
    ds = box["ds"]
    assert 3 <= done_before < N_BLOCKS  # killed in the middle of the sweep
    assert ds.attrs["complete"] == 1
    for name in ("stable", "n_fixed_points", "apex_height_star", "multiplier"):
        np.testing.assert_array_equal(ds[name].values, local[name].values)


def test_cli_map_on_a_scheduler(cluster, tmp_path):
    args = ["map", "--sweep", "angle_of_attack_deg=60:75:6", "--speed", "5", "--out", str(tmp_path)]
    there = CliRunner().invoke(app, args + ["--scheduler", cluster.scheduler_address])
    assert there.exit_code == 0, there.output
    remote = leglab.load(tmp_path / "map.nc")
    here = CliRunner().invoke(app, args[:-1] + [str(tmp_path / "local")])
    assert here.exit_code == 0, here.output
    np.testing.assert_array_equal(remote["steps"].values, leglab.load(tmp_path / "local" / "map.nc")["steps"].values)
    env = CliRunner().invoke(app, args, env={"DASK_SCHEDULER_ADDRESS": cluster.scheduler_address})
    assert env.exit_code == 0, env.output


def test_cli_unreachable_scheduler_is_a_clear_error(tmp_path):
    result = CliRunner().invoke(app, ["map", "--sweep", "angle_of_attack_deg=60:75:3", "--speed", "5",
                                      "--out", str(tmp_path), "--scheduler", "tcp://127.0.0.1:1"])
    assert result.exit_code != 0
    assert "cannot reach the Dask scheduler at 'tcp://127.0.0.1:1'" in result.output


@pytest.mark.parametrize("command", [["reproduce", "seyfarth2002"],
                                     ["design-search", "--resolution", "3"]])
def test_cli_reproduce_and_design_search_on_a_scheduler(cluster, tmp_path, command):
    result = CliRunner().invoke(app, command + ["--out", str(tmp_path), "--scheduler",
                                                cluster.scheduler_address])
    assert result.exit_code == 0, result.output
    local = CliRunner().invoke(app, command + ["--out", str(tmp_path / "local")])
    assert local.exit_code == 0, local.output
    for path in tmp_path.rglob("*.nc"):
        if "local" in path.parts:
            continue
        twin = tmp_path / "local" / path.relative_to(tmp_path)
        xr.testing.assert_equal(leglab.load(path), leglab.load(twin))  # values, not run times


def test_basin_and_rough_ground_maps_on_the_cluster_equal_local_threads(cluster):
    """The robustness methods' blocks run on workers like the maps', with the same numbers
    (each point draws its own terrain, whichever worker computes it)."""
    heights, speeds = np.linspace(0.93, 1.3, 12), np.linspace(4.5, 5.5, 6)
    rough = {"angle_of_attack": np.radians(np.linspace(66, 70, 6))}
    local_basin = leglab.basin(SLIP, heights, speeds, max_steps=20, progress=False)
    local_rough = leglab.stability_map(SLIP, rough, method="rough_ground", sigma=0.01, trials=30,
                                       max_steps=30, speed=5.0, progress=False)
    with distributed.Client(cluster) as client:
        remote_basin = leglab.basin(SLIP, heights, speeds, max_steps=20, progress=False,
                                    client=client, block_size=16)
        remote_rough = leglab.stability_map(SLIP, rough, method="rough_ground", sigma=0.01,
                                            trials=30, max_steps=30, speed=5.0, progress=False,
                                            client=client, block_size=2)
    for name in ("outcome", "steps", "settle_steps", "final_apex_height"):
        np.testing.assert_array_equal(remote_basin[name], local_basin[name])
    np.testing.assert_array_equal(remote_rough.mfpt, local_rough.mfpt)


def test_a_quadrupeds_maps_on_the_cluster_equal_local_threads(cluster, tmp_path):
    """A model mapped through its interface: its blocks (quadrupeds, pickled to the workers)
    give the same steps and gaits as on local threads, and a checkpointed map resumes."""
    scout = leglab.scout_quadruped()
    angles = np.radians(np.linspace(71.0, 75.0, 5))
    start = dict(apex_height=0.366, speed=1.097, start={"pitch": 0.0, "pitch_rate": -3.65}, progress=False)
    local = leglab.stability_map(scout, {"front_angle": angles, "hind_angle": angles}, max_steps=10, **start)
    local_gait = leglab.stability_map(scout, {"front_angle": angles}, method="gait", **start)
    with distributed.Client(cluster) as client:
        remote = leglab.stability_map(scout, {"front_angle": angles, "hind_angle": angles}, max_steps=10,
                                      client=client, block_size=4, **start)
        remote_gait = leglab.stability_map(scout, {"front_angle": angles}, method="gait", client=client,
                                           block_size=2, **start)
    for name in ("steps", "status", "final_speed"):
        np.testing.assert_array_equal(remote[name], local[name])
    for name in ("converged", "stable", "spectral_radius", "pitch_amplitude"):
        np.testing.assert_array_equal(remote_gait[name], local_gait[name])
    saved = leglab.stability_map(scout, {"front_angle": angles, "hind_angle": angles}, max_steps=10,
                                 checkpoint=tmp_path / "scout.nc", **start)
    np.testing.assert_array_equal(saved.steps, local.steps)
