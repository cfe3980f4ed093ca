# The two commands a new user needs: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
# the runtime dependencies (what `make demo` needs), and the test and docs extras on top
STAMP  := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

PHONY_TARGETS := demo test test-fast docs bench clean clean-cache wheel-check
.PHONY: $(PHONY_TARGETS)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

$(TEST_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(TEST_STAMP)

demo: $(STAMP)
	$(BIN)/leglab demo --out out

# A fresh clone compiles the engine first, on every core (numba alone uses one).
test: $(TEST_STAMP)
	$(BIN)/leglab compile --if-cold
	$(BIN)/python -m pytest -q

# The quick loop while editing: every test but those marked slow (docs builds, notebooks,
# Chromium, Dask clusters, whole experiments).  CI runs `make test`.
test-fast: $(TEST_STAMP)
	$(BIN)/leglab compile --if-cold
	$(BIN)/python -m pytest -q -m "not slow"

# The documentation site (MkDocs + mkdocstrings, numpydoc docstrings) into build/site; strict:
# a broken link or reference fails the build.  The test suite builds it too.
docs: $(TEST_STAMP)
	$(BIN)/mkdocs build --strict

# The packaged wheel installs in a fresh venv and runs a small map from the command line there.
WHEEL_VENV ?= build/wheel-venv
wheel-check: $(STAMP)
	$(BIN)/python -m pip install --quiet build
	rm -rf build/dist $(WHEEL_VENV)
	$(BIN)/python -m build --wheel --outdir build/dist .
	$(PYTHON) -m venv $(WHEEL_VENV)
	$(WHEEL_VENV)/bin/python -m pip install --quiet build/dist/leglab-*.whl
	cd build && $(abspath $(WHEEL_VENV))/bin/leglab --version
	cd build && $(abspath $(WHEEL_VENV))/bin/leglab map --sweep angle_of_attack_deg=64:72:3 --speed 5 --out wheel-map
	test -f build/wheel-map/map.nc

bench: $(TEST_STAMP)
	$(BIN)/python benchmarks/step_speed.py
	$(BIN)/python benchmarks/maps.py
	$(BIN)/python benchmarks/leg_laws.py
	$(BIN)/python benchmarks/hopper_speed.py
	$(BIN)/python benchmarks/hopper_lanes.py
	$(BIN)/python benchmarks/threads.py
	$(BIN)/python benchmarks/gaits.py
	$(BIN)/python benchmarks/robustness.py
	$(BIN)/python benchmarks/quadruped.py
	$(BIN)/python benchmarks/cold_start.py

# The kernels' cache is keyed on a hash of the engine's sources (src/leglab/_cache.py), so an
# edit recompiles on its own; this only frees the disk space of old entries.
clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) out build src/*.egg-info
