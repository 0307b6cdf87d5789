# Two entry points for a fresh machine that has only Python:
#   make run   - set up .venv, install skyflock, run the default scenario
#   make test  - set up .venv with the dev and rl extras, run the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEVSTAMP := $(VENV)/.installed-dev

.PHONY: run test check bench lint docs baselines clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

$(DEVSTAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[dev,rl]"
	touch $(STAMP) $(DEVSTAMP)

run: $(STAMP)
	$(BIN)/skyflock run default

# the suite is mostly numba compilation: two pytest workers (one per core here), each test
# file on one worker (module fixtures computed once); JOBS=1 for a single worker
JOBS ?= 2
test: $(DEVSTAMP)
	$(BIN)/python -m pytest -q -n $(JOBS) --dist loadfile --durations=30

# the everyday fast target: lint, then every test not marked slow (a few minutes with the
# numba cache warm; the first run on a fresh checkout compiles the kernels)
check: $(DEVSTAMP)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/python -m pytest -q -x -n $(JOBS) --dist loadfile -m "not slow"

# redraw the image-test baselines (tests/figures/baseline) after an intended figure change
baselines: $(DEVSTAMP)
	SKYFLOCK_REGEN_BASELINES=1 $(BIN)/python -m pytest -q tests/test_figures.py

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_core.py

lint: $(DEVSTAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

docs: $(STAMP)
	$(BIN)/python -m skyflock.config.reference > docs/configuration.md

clean:
	rm -rf $(VENV) runs .pytest_cache
