"""numba's on-disk cache for leglab's kernels, keyed on the engine's whole source.

numba keys a cached kernel on its own file's contents and its own bytecode.  A
leglab kernel inlines functions from other files (the force laws, the Runge–Kutta
step, the layouts' constants), so an edit there would leave stale machine code in
the cache.  The locators below serve leglab's files only and stamp every entry with
a hash of all the engine's sources: any edit of any of them recompiles every
kernel, and nothing stale can run.  Where the cache lives follows numba's own
rules (``NUMBA_CACHE_DIR``, else the package's ``__pycache__``, else the user's
cache directory), in a folder named after the hash: numba reads a cache's index
(pickled types) before its stamp, so an index written by another version of the
engine, whose types may no longer exist, must never be read.  The folders of
other versions are removed when this version's is made.

A model built on the engine in a package of its own (the bounding quadruped, ``quadruped/``)
is stamped with the engine's hash and its own package's: an edit of the engine recompiles it
too, an edit of it recompiles it and the engine's functions compiled for each model's type
(``MODEL_GENERIC``: the integrator driver's, which inline the model's events and steps), not
the engine's own kernels.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numba
from numba.core import caching

PACKAGE = Path(__file__).resolve().parent
#: the folders and files whose code the kernels compile (directly or inlined)
ENGINE_SOURCES = ("engine", "legs", "control", "stability", "_jit.py", "_cache.py")
#: files among them that hold no compiled code (no kernel can inline from them): an edit
#: there keeps the cache
PURE_PYTHON = ("stability/gaits.py", "stability/continuation.py", "stability/fixed_points.py",
               "control/hopper.py", "control/studies.py", "control/controllers.py",
               "control/terrain.py", "control/gait.py", "quadruped/model.py",
               "quadruped/studies.py", "quadruped/trajectory.py")
#: the models on the engine in packages of their own: their kernels' stamp is the engine's and
#: their package's
MODEL_PACKAGES = ("quadruped",)
#: the engine's files whose functions numba compiles once per model type (the driver, for
#: each model's stance): they inline the models' code, so their stamp is the engine's and
#: every model package's
MODEL_GENERIC = ("engine/driver.py",)


def engine_stamp(sources=ENGINE_SOURCES, base: str = "") -> str:
    """Hash of every engine source file (paths and contents) and of numba's version (or of
    ``sources`` after the hash ``base``)."""
    digest = hashlib.sha256((base or numba.__version__).encode())
    for entry in sources:
        path = PACKAGE / entry
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            if f.relative_to(PACKAGE).as_posix() in PURE_PYTHON:
                continue
            digest.update(str(f.relative_to(PACKAGE)).encode())
            digest.update(f.read_bytes())
    return digest.hexdigest()


_STAMP = engine_stamp()
#: each model package's stamp (the engine's and its own sources')
_PACKAGE_STAMPS = {name: engine_stamp((name,), _STAMP) for name in MODEL_PACKAGES}
#: the stamp of the functions compiled per model type
_GENERIC_STAMP = engine_stamp(MODEL_PACKAGES, _STAMP)


def _stamp_of(py_file) -> str:
    """The stamp of the kernels in ``py_file``: its model package's, else the engine's."""
    if py_file is None:
        return _STAMP
    try:
        parts = Path(py_file).resolve().relative_to(PACKAGE).parts
    except (OSError, ValueError):
        return _STAMP
    if "/".join(parts) in MODEL_GENERIC:
        return _GENERIC_STAMP
    return _PACKAGE_STAMPS.get(parts[0], _STAMP) if len(parts) > 1 else _STAMP


#: the folders of this version's kernels (one per stamp): kept where others are removed
_CURRENT_FOLDERS = {f"leglab-{s[:16]}" for s in (_STAMP, _GENERIC_STAMP, *_PACKAGE_STAMPS.values())}


def _in_package(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(PACKAGE)
    except (OSError, ValueError):
        return False


#: the folder, inside numba's cache folder, of this version's kernels
STAMP_FOLDER = f"leglab-{_STAMP[:16]}"
_MADE: set[str] = set()


class _EngineStamped:
    """Mixin for numba's locators: leglab files only, stamped with :func:`engine_stamp`,
    in a folder of their own per stamp."""

    def get_source_stamp(self):
        return _stamp_of(getattr(self, "_py_file", None))

    def get_cache_path(self):
        stamp = _stamp_of(getattr(self, "_py_file", None))
        return str(Path(super().get_cache_path()) / f"leglab-{stamp[:16]}")

    def ensure_cache_path(self):
        super().ensure_cache_path()
        path = Path(self.get_cache_path())
        if str(path) not in _MADE:  # once per folder and process: other versions' out
            _MADE.add(str(path))
            for other in path.parent.glob("leglab-*"):  # (a folder shares its parent with
                # another of this version's stamps: the driver's beside the engine's)
                if other != path and other.name not in _CURRENT_FOLDERS and other.is_dir():
                    shutil.rmtree(other, ignore_errors=True)
            for old in (*path.parent.glob("*.nbi"), *path.parent.glob("*.nbc")):
                old.unlink(missing_ok=True)  # (leglab's before its versions had folders)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _in_package(py_file):
            return None
        return super().from_function(py_func, py_file)


_LOCATORS = [type(f"Leglab{base.__name__}", (_EngineStamped, base), {})
             for base in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                          caching.UserWideCacheLocator)]


def install() -> None:
    """Put leglab's locators ahead of numba's (once; before any kernel is decorated)."""
    classes = caching.CacheImpl._locator_classes
    if not any(getattr(c, "__name__", "").startswith("Leglab") for c in classes):
        classes[0:0] = _LOCATORS
