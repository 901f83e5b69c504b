# Two entry points, both self-contained on a fresh machine with Python 3.11:
#   make run   - install into .venv, then run the main job
#   make test  - install into .venv (with the test extra), then run the test suite
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
OUTDIR ?= out

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

.PHONY: install run test bench mutants clean
install: $(VENV)/.installed

run: install
	$(BIN)/vivo-bench compare --out $(OUTDIR)/compare --overwrite

# One pytest worker per core (pytest-xdist); --dist loadfile keeps a file's tests on one
# worker so a module-scoped SPH fixture is built once, not once per worker. PYTEST_ARGS
# replaces these (PYTEST_ARGS= for a serial run).
PYTEST_ARGS ?= -n auto --dist loadfile
test: install
	$(BIN)/python -m pytest -q $(PYTEST_ARGS)

bench: install
	$(BIN)/python benchmarks/bench_materials.py
	$(BIN)/python benchmarks/bench_run.py

# Mutation harness (not part of CI): curated bugs from mutants/mutants.toml, each
# applied alone to a temporary copy with its own numba cache; MUTANTS_JOBS at once.
MUTANTS_JOBS ?= 1
mutants: install
	$(BIN)/python mutants/harness.py -j $(MUTANTS_JOBS) $(MUTANTS_ARGS)

clean:
	rm -rf $(VENV) $(OUTDIR) build *.egg-info
