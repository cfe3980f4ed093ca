"""The command line through typer's runner: outputs written, summaries printed, errors clear."""

from pathlib import Path

import pytest
import xarray as xr
from typer.testing import CliRunner

from leglab.cli import app

runner = CliRunner()


def run(*args):
    result = runner.invoke(app, list(args))
    return result.exit_code, result.output


def test_version():
    from leglab import __version__

    code, out = run("--version")
    assert code == 0 and out.strip() == f"leglab {__version__}"


def _commands(command, path=()):
    """Every command of the app, the nested groups' included, with its path of names."""
    yield path, command
    for name, sub in getattr(command, "commands", {}).items():  # (a group)
        yield from _commands(sub, path + (name,))


def test_help_on_every_command():
    """Each command's help, found by walking the app (a new command is covered without a
    list to keep), names the command and every one of its options."""
    import typer.main

    walked = list(_commands(typer.main.get_command(app)))
    assert {"map", "hopper", "compare-designs", "design-search"} <= {p[0] for p, _ in walked if p}
    assert ("hopper", "step-study") in {p for p, _ in walked}
    for path, command in walked:
        code, out = run(*path, "--help")
        assert code == 0, (path, out)
        words = out.split()  # "Usage: <program> <path...> [OPTIONS] ..."
        assert words[0] == "Usage:" and tuple(words[2:2 + len(path)]) == path, (path, words[:6])
        for param in command.params:
            for name in param.opts:
                if name.startswith("--"):
                    assert name in out, (path, name)


def test_map_from_flags(tmp_path):
    code, out = run("map", "--sweep", "angle_of_attack_deg=64:72:5", "--sweep", "stiffness=15000:25000:3",
                    "--speed", "5", "--mass", "80", "--rest-length", "1", "--out", str(tmp_path))
    assert code == 0, out
    assert "stable" in out and "wrote" in out
    ds = xr.open_dataset(tmp_path / "map.nc", engine="h5netcdf")
    assert ds["steps"].shape == (5, 3)
    assert (tmp_path / "map.png").exists()


def test_map_from_toml(tmp_path):
    toml = tmp_path / "exp.toml"
    toml.write_text("""
title = "tiny"
figure = "none"
[model]
leg = "telescopic"
rest_length = 1.0
stiffness = 20000.0
mass = 80.0
angle_of_attack_deg = 68.0
[[maps]]
name = "a"
method = "steps_to_fall"
fixed = { speed = 5.0 }
sweep = { angle_of_attack_deg = [64.0, 72.0, 5] }
""")
    code, out = run("map", str(toml), "--out", str(tmp_path / "o"))
    assert code == 0, out
    assert (tmp_path / "o" / "exp" / "a.nc").exists()


def test_degrees_and_radians_at_the_edge(tmp_path):
    code, out = run("map", "--sweep", "angle_of_attack_deg=1.0:1.3:3", "--speed", "5", "--out", str(tmp_path))
    assert code == 2 and "looks like radians" in out
    code, out = run("map", "--sweep", "angle_of_attack=1.0:1.3:3", "--speed", "5", "--out", str(tmp_path))
    assert code == 2 and "angle_of_attack_deg" in out
    code, out = run("map", "--sweep", "stiffnes=1:2:3", "--speed", "5", "--out", str(tmp_path))
    assert code == 2 and "did you mean 'stiffness'" in out


def test_bad_values_are_reported_in_the_units_and_names_typed(tmp_path):
    code, out = run("map", "--sweep", "angle_of_attack_deg=50:100:10", "--speed", "5", "--out",
                    str(tmp_path))
    assert code == 2
    assert "angle_of_attack_deg must be in (0, 90) deg; got values up to 100" in out
    code, out = run("fixed-points", "--alpha-deg", "95", "--speed", "1.5")
    assert code == 2 and "--alpha-deg must be in (0, 90) deg; got 95" in out
    toml = tmp_path / "bad.toml"
    toml.write_text('title = "t"\nfigure = "f"\n[model]\nleg = "telescopic"\nrest_length = 1.0\n'
                    'stiffness = 2e4\nmass = 80.0\nangle_of_attack_deg = 120.0\n[[maps]]\nname = "a"\n'
                    'method = "steps_to_fall"\nfixed = { speed = 5.0 }\n'
                    'sweep = { stiffness = [1e4, 2e4, 3] }\n')
    code, out = run("map", str(toml), "--out", str(tmp_path / "o"))
    assert code != 0 and "angle_of_attack_deg must be in (0, 90) deg; got 120" in out


def test_fixed_points_and_poincare(tmp_path):
    code, out = run("fixed-points", "--speed", "1.5", "--alpha-deg", "65", "--out", str(tmp_path))
    assert code == 0, out
    assert "y* = 0.1472" in out and "stable" in out
    code, out = run("poincare", "--energy", "1.7848", "--out", str(tmp_path))
    assert code == 0, out
    assert (tmp_path / "poincare.png").exists() and (tmp_path / "poincare.nc").exists()


def test_reproduce_list_and_unknown():
    code, out = run("reproduce", "--list")
    assert code == 0 and "seyfarth2002" in out and "Figs. 2.13 and 2.15" in out
    code, out = run("reproduce", "seyfart2002")
    assert code == 2 and "did you mean 'seyfarth2002'" in out


def test_compare_designs_and_design_search(tmp_path):
    code, out = run("compare-designs", "--speeds", "1.0:2.0:2", "--out", str(tmp_path))
    assert code == 0, out
    assert "two-segment, knee 170°" in out and "min stable speed" in out
    assert (tmp_path / "design_comparison.png").exists()
    code, out = run("design-search", "--resolution", "6", "--out", str(tmp_path))
    assert code == 0, out
    assert "best pantograph: ν2" in out and (tmp_path / "design_search.png").exists()


def test_hopper_commands(tmp_path):
    code, out = run("hopper", "step-study", "--out", str(tmp_path))
    assert code == 0, out  # the closest reading passes the step down, falls at the step up
    assert "LIFTOFF_DOWNWARD:" in out and (tmp_path / "step_study.png").exists()
    code, out = run("hopper", "step-study", "--down", "-0.01", "--up", "0.0", "--out", str(tmp_path))
    assert code == 0 and "OK:" in out
    code, out = run("hopper", "--seed-table", "step-study", "--out", str(tmp_path))
    assert code == 0 and "REVERSED:" in out  # the Table's values fall within a few steps
    code, out = run("hopper", "sensing", "--out", str(tmp_path))
    assert code == 0 and "β = 122°" in out
    code, out = run("hopper", "readings", "--out", str(tmp_path))
    assert code == 0 and "replay  relative    200  OK" in out
    import leglab

    ds = leglab.load(tmp_path / "readings.nc")
    assert ds.sizes == {"stance_motor": 4, "damper": 2} and int(ds.steps.sel(stance_motor="off", damper="relative")) == 200
    code, out = run("hopper", "--stance-motor", "hold", "min-speed")
    assert code != 0 and "stance_motor must be one of 'replay', 'sweep', 'model', 'off'; got 'hold'" in out


def test_hopper_map_command(tmp_path):
    import leglab

    code, out = run("hopper", "map", "--sweep", "angle_of_attack_deg=73:75:3", "--sweep",
                    "rotational_stiffness=0.5:1:2", "--max-steps", "20", "--out", str(tmp_path))
    assert code == 0, out
    ds = leglab.load(tmp_path / "hopper_map.nc")
    assert ds.steps.shape == (3, 2) and int(ds.steps.sel(rotational_stiffness=1.0)[1]) == 20
    assert (tmp_path / "hopper_map.png").exists() and "steps_to_fall map" in out
    code, out = run("hopper", "map", "--sweep", "angle_of_attack=1.2:1.3:2")
    assert code != 0 and "write angle_of_attack_deg" in out


def test_hopper_design_search_command(tmp_path):
    import leglab

    code, out = run("hopper", "design-search", "--designs", "4", "--rounds", "1", "--out", str(tmp_path))
    assert code == 0, out
    ds = leglab.load(tmp_path / "hopper_design_search.nc")
    assert ds.sizes["design"] == 4 and f"best meets {int(ds.claims_met.max())} of 6 claims" in out
    assert (tmp_path / "hopper_design_search.png").exists()
    code, out = run("hopper", "design-search", "--designs", "1")
    assert code != 0 and "designs must be an integer >= 2; got 1" in out


def test_hopper_gait_command(tmp_path):
    import leglab

    code, out = run("hopper", "gait", "--out", str(tmp_path))
    assert code == 0, out
    assert "period-1 gait: apex 0.158365 m, 0.96643 m/s, energy 1.010275 J" in out and "stable)" in out
    ds = leglab.load(tmp_path / "hopper_gait.nc")
    assert ds.attrs["status"] == "converged" and float(ds.multiplier_modulus[0]) < 1
    assert ds.replay_angle.size == ds.replay_time.size > 100
    code, out = run("hopper", "--seed-table", "gait", "--out", str(tmp_path))
    assert code == 0 and "no gait from this guess" in out
    code, out = run("hopper", "gait", "--period", "0")
    assert code != 0 and "period must be an integer >= 1; got 0" in out


def test_gait_of_a_damped_runner(tmp_path):
    import leglab

    code, out = run("gait", "--leg", "telescopic", "--rest-length", "1", "--stiffness", "20000",
                    "--mass", "80", "--alpha-deg", "70", "--damping", "20", "--touchdown-length",
                    "0.97", "--liftoff-length", "1.0", "--apex-height", "0.94", "--speed", "5.49",
                    "--out", str(tmp_path))
    assert code == 0, out
    assert "period-1 gait: y* = 0.956530 m" in out and "unstable" in out
    ds = leglab.load(tmp_path / "gait.nc")
    assert ds.attrs["status"] == "converged" and ds.sizes["multiplier"] == 2
    code, out = run("gait", "--apex-height", "0.1", "--out", str(tmp_path))
    assert code == 2 and "apex_height must be >= the touchdown height" in out


def test_continue_and_boundary(tmp_path):
    """The default SLIP (Seyfarth et al. 2002) continued in degrees at the edge; its
    period doubling at 68.85° (test_continuation checks it against an independent search)."""
    import leglab

    code, out = run("continue", "--stop", "72", "--out", str(tmp_path))
    assert code == 0, out
    assert "period doubling at angle_of_attack = 68.85" in out
    ds = leglab.load(tmp_path / "branch.nc")
    assert ds.attrs["parameter"] == "angle_of_attack" and (tmp_path / "branch.png").exists()
    code, out = run("continue", "--parameter", "angle_of_attack", "--stop", "1.2")
    assert code == 2 and "write angle_of_attack_deg" in out
    code, out = run("continue", "--parameter", "stiffnes", "--stop", "1e4")
    assert code == 2 and "did you mean 'stiffness'" in out
    code, out = run("boundary", "--sweep", "angle_of_attack_deg=60:75", "--sweep",
                    "stiffness=15000:30000", "--out", str(tmp_path))
    assert code == 0, out
    assert "2 curves (fold, period_doubling)" in out
    assert leglab.load(tmp_path / "boundary.nc").sizes["curve"] == 2


def test_continue_from_a_toml_file(tmp_path):
    toml = tmp_path / "gaits.toml"
    toml.write_text('title = "t"\nfigure = "f"\n[model]\nleg = "telescopic"\nrest_length = 1.0\n'
                    'stiffness = 20000.0\nmass = 80.0\nangle_of_attack_deg = 68.0\n'
                    '[[branches]]\nname = "a"\nparameter = "angle_of_attack_deg"\n'
                    'range = [66.0, 70.0]\nfixed = { speed = 5.0, apex_height = 1.0 }\n')
    code, out = run("continue", str(toml), "--out", str(tmp_path))
    assert code == 0, out
    assert "fold at 66.305°, period doubling at 68.854°" in out
    assert (tmp_path / "gaits" / "a_low.nc").exists() and (tmp_path / "gaits" / "a.png").exists()
    toml.write_text(toml.read_text().replace("range = [66.0, 70.0]", "range = [66.0]"))
    code, out = run("continue", str(toml))
    assert code == 2 and "range must be [low, high]" in out


def test_basin_and_rough_ground(tmp_path):
    import leglab

    code, out = run("basin", "--apex-heights", "0.93:1.3:8", "--speeds", "4.5:5.5:5",
                    "--out", str(tmp_path))
    assert code == 0, out
    ds = leglab.load(tmp_path / "basin.nc")
    assert ds.outcome.shape == (8, 5) and f"{int((ds.outcome == 0).sum())} fell" in out
    code, out = run("rough-ground", "--sigma", "0.005", "--trials", "50", "--max-steps", "20",
                    "--out", str(tmp_path))
    assert code == 0, out
    runs = leglab.load(tmp_path / "rough_ground.nc")
    assert runs.sizes["trial"] == 50 and f"{runs.attrs['mfpt']:.4g} steps" in out
    code, out = run("rough-ground", "--trials", "0")
    assert code == 2 and "trials must be an integer in [1" in out
    code, out = run("basin", "--speeds", "4:5")
    assert code == 2 and "--speeds must look like 'low:high:num'" in out


def test_animate(tmp_path):
    code, out = run("animate", str(tmp_path / "run.gif"), "--steps", "1")
    assert code == 0, out
    assert (tmp_path / "run.gif").exists() and "frames" in out
    code, out = run("animate", str(tmp_path / "run.avi"))
    assert code == 2 and "path must end in .gif or .mp4" in out


def test_reproduce_with_a_report(tmp_path):
    code, out = run("reproduce", "precompressed", "--report", "--out", str(tmp_path))
    assert code == 0, out
    page = tmp_path / "index.html"
    assert f"report: {page.resolve()}" in out
    text = page.read_text()
    assert "Preload against pre-compressed landing" in text and "seed §2.5, Fig. 2.12" in text
    assert (tmp_path / "plotly.min.js").exists()


def test_an_interrupted_map_is_written_beside_a_complete_one_and_exits_130(tmp_path, monkeypatch):
    """Ctrl-C in the middle of `leglab map` (the sweep returns its partial map) exits 130,
    says how far it got, and writes map.partial.nc: the complete map.nc of an earlier run
    into the same folder is left as it was."""
    from leglab.sweep import maps as maps_module

    args = ("map", "--sweep", "angle_of_attack_deg=64:72:5", "--speed", "5", "--out", str(tmp_path))
    code, out = run(*args)
    assert code == 0, out
    complete = xr.load_dataset(tmp_path / "map.nc", engine="h5netcdf")
    assert complete.attrs["complete"] == 1

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(maps_module, "_run_block", interrupted)
    import leglab

    with pytest.warns(leglab.InterruptedSweepWarning, match="after 0 of 5 points"):
        code, out = run(*args)
    assert code == 130, out
    assert "interrupted: 0 of 5 points computed" in out and "left as it was" in out
    assert xr.load_dataset(tmp_path / "map.nc", engine="h5netcdf").identical(complete)
    partial = xr.load_dataset(tmp_path / "map.partial.nc", engine="h5netcdf")
    assert partial.attrs["complete"] == 0 and partial.attrs["points_done"] == 0
    assert not list(tmp_path.glob("*.part"))  # (no temporary file left behind)


def test_two_writers_of_one_path_use_temporary_files_of_their_own(tmp_path, monkeypatch):
    """save writes each result to a temporary file of its own before renaming it into place:
    a second writer starting while the first one writes does not touch the first's file."""
    import leglab
    from leglab import io

    ds = xr.Dataset({"a": ("x", [1.0, 2.0])}, attrs={"complete": 1})
    seen = []
    real = xr.Dataset.to_netcdf

    def write(self, path, *a, **k):
        seen.append(path)
        if len(seen) == 1:  # the second writer runs in the middle of the first's write
            io.save(ds.assign(a=ds.a * 2), tmp_path / "r.nc")
        return real(self, path, *a, **k)

    monkeypatch.setattr(xr.Dataset, "to_netcdf", write)
    leglab.save(ds, tmp_path / "r.nc")
    assert len(seen) == 2 and seen[0] != seen[1]
    assert leglab.load(tmp_path / "r.nc").identical(ds)  # (the last rename wins, whole)
    assert not list(tmp_path.glob("*.part"))


def test_an_out_that_cannot_take_the_results_fails_before_any_work(tmp_path, monkeypatch):
    """--out is made and probed when the command line is read (exit 2, naming it): a file, or
    a folder that cannot be made, no longer fails after the whole map was computed."""
    from leglab.sweep import maps as maps_module

    def no_work(*a, **k):
        raise AssertionError("a block ran")

    monkeypatch.setattr(maps_module, "_run_block", no_work)
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for out, match in ((a_file, "is a file, not a folder"), ("/proc/leglab/out", "cannot be made")):
        code, text = run("map", "--sweep", "angle_of_attack_deg=64:72:3", "--speed", "5", "--out", str(out))
        assert code == 2 and match in " ".join(text.split()), text
    code, text = run("map", "--sweep", "angle_of_attack_deg=64:72:3", "--speed", "5", "--out",
                     str(tmp_path / "new" / "folder"))
    assert code != 2 and (tmp_path / "new" / "folder").is_dir()  # (made; the map then ran into no_work)


def test_a_folder_or_checkpoint_in_use_by_another_run_is_refused(tmp_path):
    """Two runs into one --out, or on one checkpoint, would interleave their files: while one
    holds the folder's (the checkpoint's) lock, the other is refused, naming it; once it is
    released, a run goes ahead."""
    import numpy as np

    import leglab
    from leglab.io import InUse, lock

    with lock(tmp_path / ".leglab.lock", "the first run"):
        code, text = run("map", "--sweep", "angle_of_attack_deg=64:72:3", "--speed", "5", "--out", str(tmp_path))
        assert code == 2 and "is in use by another leglab run" in " ".join(text.split()), text
    code, text = run("map", "--sweep", "angle_of_attack_deg=64:72:3", "--speed", "5", "--out", str(tmp_path))
    assert code == 0, text
    ckpt = tmp_path / "c.nc"
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, 1.2)
    with lock(tmp_path / "c.nc.lock", "the first run"):
        with pytest.raises(InUse, match=rf"checkpoint '{ckpt}' is in use by another leglab run"):
            leglab.stability_map(runner, {"angle_of_attack": np.radians([64.0, 68.0])}, speed=5.0,
                                 checkpoint=ckpt)
    ds = leglab.stability_map(runner, {"angle_of_attack": np.radians([64.0, 68.0])}, speed=5.0,
                              checkpoint=ckpt)
    assert ds.attrs["complete"] == 1


def test_ctrl_c_of_the_real_command_exits_130_and_keeps_what_was_computed(tmp_path):
    """The console script in a process of its own, sent SIGINT in the middle of a long map:
    status 130, 'interrupted' on stderr, the partial map beside (no map.nc written)."""
    import signal
    import subprocess
    import sys
    import time

    leglab_bin = Path(sys.executable).with_name("leglab")
    proc = subprocess.Popen([str(leglab_bin), "map", "--method", "apex_map", "--sweep",
                             "angle_of_attack_deg=50:80:700", "--sweep", "stiffness=5000:50000:700",
                             "--speed", "5", "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(6.0)
    assert proc.poll() is None, "the map finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (out, err)
    assert "interrupted" in err
    assert (tmp_path / "map.partial.nc").exists() and not (tmp_path / "map.nc").exists()
    partial = xr.load_dataset(tmp_path / "map.partial.nc", engine="h5netcdf")
    assert partial.attrs["complete"] == 0 and 0 < partial.attrs["points_done"] < 490_000


@pytest.mark.parametrize("args, match", [
    (["map", "--sweep", "stiffness=5000:50000:3", "--sweep", "stiffness=1000:2000:3", "--speed", "5"],
     "--sweep stiffness is given 2 times"),
    (["map", "--stiffness", "20000", "--sweep", "stiffness=5000:50000:3", "--speed", "5"],
     "--stiffness 20000 is given and stiffness is swept"),
    (["map", "--alpha-deg", "65", "--sweep", "angle_of_attack_deg=60:70:3", "--speed", "5"],
     "--alpha-deg 65 is given and angle_of_attack is swept"),
    (["map", "--stiffness", "20000", "--k10", "500", "--sweep", "angle_of_attack_deg=60:70:3", "--speed", "5"],
     "give stiffness or k10, not both"),
    (["map", "--sweep", "angle_of_attack_deg=60:70:0", "--speed", "5"], "num must be >= 1"),
    (["fixed-points", "--energy", "1.3", "--speed", "1.5"], "give --energy, or --speed (with --apex-height), not both"),
    (["fixed-points", "--spring-stiffness", "3000", "--k10", "600", "--energy", "1.3"],
     "give spring_stiffness or k10, not both"),
    (["hopper", "--alpha-deg", "1.29", "gait"], "--alpha-deg 1.29 looks like radians"),
    (["hopper", "--alpha-deg", "95", "gait"], r"--alpha-deg must be in (0, 90) deg; got 95"),
    (["basin", "--retraction-deg", "0.5", "--apex-heights", "0.9:1.5:3", "--speeds", "4:7:3"],
     "--retraction-deg 0.5 looks like radians"),
])
def test_conflicting_options_and_wrong_units_are_refused_naming_them(tmp_path, args, match):
    """Each of these ran before, resolving the conflict without a word (the last axis, the
    sweep over the flag, k10 over the stiffness, the energy over the speed) or reading radians
    as degrees; each is now refused before any work, naming both sides."""
    code, out = run(*args, "--out", str(tmp_path))
    assert code == 2, out
    assert match in " ".join(out.split()), out


def test_a_spring_given_replaces_the_commands_default_k10(tmp_path):
    code, out = run("fixed-points", "--spring-stiffness", "3000", "--energy", "1.3", "--out", str(tmp_path))
    assert code == 0, out


def _number_options():
    """(command path, option, its kind) for every float and integer option of every command."""
    import typer.main

    for path, command in _commands(typer.main.get_command(app)):
        if not path or getattr(command, "commands", None):
            continue
        for param in command.params:
            kind = str(param.bare_type()) if hasattr(param, "bare_type") else ""
            if param.opts and param.opts[0].startswith("--") and not param.is_flag and kind in ("float", "integer"):
                yield path, param.opts[0], kind


_BASE = {("map",): ["--sweep", "angle_of_attack_deg=64:72:3", "--speed", "5"],
         ("boundary",): ["--sweep", "angle_of_attack_deg=60:75", "--sweep", "stiffness=15000:30000"],
         ("quadruped", "continue"): ["energy", "100"]}


@pytest.mark.parametrize("path, option, kind", list(_number_options()),
                         ids=lambda v: " ".join(v) if isinstance(v, tuple) else str(v))
def test_every_number_option_of_every_command_refuses_a_bad_value_naming_it(tmp_path, path, option, kind):
    """The command line's float type takes 'nan' and 'inf', and its integers any sign: every
    number option of every command (found by walking the app) refuses NaN or a negative count
    with exit 2, naming the option (or its parameter), before any work."""
    bad = "nan" if kind == "float" else "-5"
    args = list(path) + _BASE.get(path, [])
    if path[-1] == "animate":
        args.append(str(tmp_path / "a.gif"))
    else:
        args += ["--out", str(tmp_path)]
    code, out = run(*args, option, bad)
    name = option[2:]
    text = " ".join(out.split())
    assert code == 2 and (name in text or name.replace("-", "_") in text), text[-300:]


def test_a_large_map_says_its_size_first_and_a_huge_one_needs_yes(tmp_path, monkeypatch):
    from leglab import cli
    from leglab.sweep import maps as maps_module

    def no_work(*a, **k):
        raise AssertionError("a block ran")

    monkeypatch.setattr(maps_module, "_run_block", no_work)
    big = ["map", "--sweep", "angle_of_attack_deg=50:80:2000", "--sweep", "stiffness=5000:50000:2000",
           "--sweep", "speed=3:7:100", "--out", str(tmp_path)]
    code, out = run(*big)  # 4 * 10^8 points, about 8 GiB of results: refused before any work
    assert code == 2 and "400,000,000 points" in out and "add --yes to run it" in " ".join(out.split())
    monkeypatch.setattr(cli, "ESTIMATE_POINTS", 5)
    code, out = run("map", "--sweep", "angle_of_attack_deg=64:72:3", "--sweep", "stiffness=15000:25000:3",
                    "--speed", "5", "--out", str(tmp_path / "small"))
    assert "this map holds 9 points" in out and "min of work" in out


def test_quadruped_gait_and_map(tmp_path):
    """leglab quadruped: a preset's gait (its phases and multipliers) and an angle map, the
    angles in degrees at the command line."""
    import numpy as np

    import leglab

    result = runner.invoke(app, ["quadruped", "--preset", "cheetah", "--inertia", "1.2", "gait",
                                 "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "phases: flight, HF, flight" in result.output and "(stable;" in result.output
    assert leglab.load(tmp_path / "quadruped_gait.nc").attrs["stable"] == 1
    result = runner.invoke(app, ["quadruped", "map", "--angles-deg", "72:74:3", "--max-steps", "3",
                                 "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    ds = leglab.load(tmp_path / "quadruped_map.nc")
    np.testing.assert_allclose(np.degrees(ds.front_angle.values), [72.0, 73.0, 74.0])
    bad = runner.invoke(app, ["quadruped", "--angle-deg", "1.2", "gait"])
    assert bad.exit_code == 2 and "deg" in bad.output
