# The two commands a new user needs: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

PHONY_TARGETS := demo test bench clean clean-cache
.PHONY: $(PHONY_TARGETS)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/leglab demo --out out

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/step_speed.py
	$(BIN)/python benchmarks/maps.py
	$(BIN)/python benchmarks/leg_laws.py
	$(BIN)/python benchmarks/hopper_speed.py
	$(BIN)/python benchmarks/threads.py
	$(BIN)/python benchmarks/cold_start.py

# The kernels' cache is keyed on a hash of the engine's sources (src/leglab/_cache.py), so an
# edit recompiles on its own; this only frees the disk space of old entries.
clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) out build src/*.egg-info
