"""numba's cache for leglab's kernels is keyed on the whole engine's source."""

import shutil
from pathlib import Path

import leglab
from leglab import _cache
from leglab.engine import step as step_module
from leglab.legs import _laws


def test_kernels_use_the_engine_stamped_locator():
    for kernel in (step_module.step_kernel, _laws.leg_force, leglab.engine.batch.lanes_kernel.kernel):
        locator = kernel._cache._impl.locator
        assert type(locator).__name__.startswith("Leglab")
        assert Path(locator.get_cache_path()).name == _cache.STAMP_FOLDER


def test_a_kernel_run_is_stored_under_the_stamp_and_loads_under_it_alone(monkeypatch):
    """After a step, the step kernel's index lies in the stamped folder and numba accepts it
    under the engine's stamp; under any other stamp numba reads it as empty (recompiles)."""
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, 1.2)
    leglab.step(runner, 1.0, 5.0)
    cache_file = step_module.step_kernel._cache._cache_file
    index = Path(cache_file._index_path)
    assert index.exists() and index.parent.name == _cache.STAMP_FOLDER
    assert len(cache_file._load_index()) >= 1
    monkeypatch.setattr(cache_file, "_source_stamp", "another engine")
    assert cache_file._load_index() == {}


def test_editing_an_inlined_file_changes_every_kernels_stamp(tmp_path, monkeypatch):
    """An edit of the force laws (inlined into every stance kernel) must invalidate the
    cached step kernel too, although step.py itself did not change."""
    copy = tmp_path / "leglab"
    shutil.copytree(_cache.PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(_cache, "PACKAGE", copy)
    before = _cache.engine_stamp()
    laws = copy / "legs" / "_laws.py"
    laws.write_text(laws.read_text().replace("force -= damping * length_rate",
                                             "force -= 2.0 * damping * length_rate"))
    assert _cache.engine_stamp() != before


def test_plain_python_edits_do_not_recompile(tmp_path, monkeypatch):
    copy = tmp_path / "leglab"
    shutil.copytree(_cache.PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(_cache, "PACKAGE", copy)
    before = _cache.engine_stamp()
    (copy / "cli.py").write_text("# the CLI is not engine code\n")
    for name in _cache.PURE_PYTHON:  # nor is the gait analysis
        (copy / name).write_text((copy / name).read_text() + "\n# edited\n")
    assert _cache.engine_stamp() == before


def test_files_kept_out_of_the_stamp_hold_no_compiled_code():
    for name in _cache.PURE_PYTHON:
        text = (_cache.PACKAGE / name).read_text()
        # (calling a kernel from another module is fine: its code is stamped there)
        assert "import numba" not in text and "from numba" not in text
        assert "@njit" not in text and "BatchKernel(" not in text and "**KERNEL" not in text


def test_a_slow_first_call_is_announced_once_on_stderr(capsys, monkeypatch):
    """A kernel not yet run in this process whose call takes over NOTICE_AFTER says why."""
    import time
    from types import SimpleNamespace

    from leglab import _jit

    monkeypatch.setattr(_jit, "NOTICE_AFTER", 0.05)
    fresh = SimpleNamespace(signatures=[], overloads={})
    for _ in range(2):
        with _jit.compile_notice(fresh, "a test kernel"):
            time.sleep(0.3)
    with _jit.compile_notice(SimpleNamespace(signatures=["compiled"], overloads={"f8": 1}), "a warm kernel"):
        time.sleep(0.3)
    with _jit.compile_notice(SimpleNamespace(signatures=[], overloads={}), "a quick kernel"):
        pass
    # compiled (or loaded) at once, then slow for its work: not a compile, so not announced
    busy = SimpleNamespace(signatures=[], overloads={})
    with _jit.compile_notice(busy, "a busy kernel"):
        busy.overloads["f8"] = 1
        time.sleep(0.3)
    err = capsys.readouterr().err
    assert err.count("leglab: compiling the engine for a test kernel (first run only") == 1
    assert "warm" not in err and "quick" not in err and "busy" not in err


def test_each_engine_version_caches_in_a_folder_of_its_own():
    """numba unpickles a cache's index before it checks the stamp; an index of another
    version (types that no longer exist) must not be read: each stamp has its folder."""
    locator = step_module.step_kernel._cache._impl.locator
    path = locator.get_cache_path()
    assert path.endswith(_cache.STAMP_FOLDER)
    assert _cache.engine_stamp()[:16] in _cache.STAMP_FOLDER


def test_making_this_versions_folder_removes_the_others(tmp_path, monkeypatch):
    base = tmp_path / "cache"
    old = base / "leglab-0123456789abcdef"
    old.mkdir(parents=True)
    (old / "stale.nbi").write_bytes(b"not a pickle of today's types")
    (base / "flat.nbi").write_bytes(b"an index from before the folders")

    class Base:
        def get_cache_path(self):
            return str(base)

        def ensure_cache_path(self):
            pass

    class Locator(_cache._EngineStamped, Base):
        pass

    monkeypatch.setattr(_cache, "_MADE", set())
    locator = Locator()
    (base / _cache.STAMP_FOLDER).mkdir()
    locator.ensure_cache_path()
    assert not old.exists() and not (base / "flat.nbi").exists()
    assert (base / _cache.STAMP_FOLDER).exists()


def test_a_model_package_is_stamped_with_the_engine_and_itself():
    """The quadruped's kernels inline the engine's: their stamp is the engine's and their
    package's, so an edit of either recompiles them, and an edit of the quadruped alone
    leaves the engine's kernels cached."""
    package = _cache.PACKAGE
    assert _cache._stamp_of(package / "engine" / "step.py") == _cache._STAMP
    quad = _cache._stamp_of(package / "quadruped" / "_kernels.py")
    assert quad != _cache._STAMP
    assert quad == _cache.engine_stamp(("quadruped",), _cache._STAMP)
    assert quad != _cache.engine_stamp(("quadruped",), "another engine")


def test_the_drivers_functions_are_stamped_with_every_model_package():
    """numba compiles the integrator driver's functions once per model type and caches them
    under the driver's file: they inline a model's events, so an edit of the quadruped's must
    recompile them (else its stances would run its old events), and the engine's other
    kernels keep theirs.  Their folder sits beside the engine's, and neither removes the
    other."""
    package = _cache.PACKAGE
    driver = _cache._stamp_of(package / "engine" / "driver.py")
    assert driver == _cache.engine_stamp(_cache.MODEL_PACKAGES, _cache._STAMP)
    assert driver != _cache._STAMP  # (with one model package, that package's own stamp)
    assert _cache._stamp_of(package / "engine" / "stance.py") == _cache._STAMP
    assert {f"leglab-{driver[:16]}", _cache.STAMP_FOLDER} <= _cache._CURRENT_FOLDERS



def test_every_model_of_the_driver_is_registered_at_import():
    """The modules that implement the integrator driver's functions for a model (its
    overloads) are imported with leglab, before any kernel is typed.  One imported later, by
    unpickling a cache index that names its types, changes a driver function's overloads in
    the middle of typing another kernel, which numba refuses ("Cannot unify Function(rk_step)
    and Function(rk_step)"): a fresh cache filled by a quadruped, then single steps, then a
    gait, each in its own process, failed so."""
    import subprocess
    import sys

    registering = sorted(
        ".".join(("leglab",) + p.relative_to(_cache.PACKAGE).with_suffix("").parts)
        for p in _cache.PACKAGE.rglob("*.py") if "@implements(" in p.read_text())
    assert "leglab.quadruped._kernels" in registering and "leglab.engine.stance" in registering
    code = f"import sys, leglab; print(sorted(m for m in {registering!r} if m not in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
