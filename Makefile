# The two set-up commands in the README: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: run test lint bench clean

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml $(BIN)/activate
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml $(BIN)/activate
	$(BIN)/python -m pip install --quiet -e ".[test,cluster,hardware]"
	touch $@ $(VENV)/.installed

# The paper's experiment: Table I reproduced, report written to reports/paper.
run: $(VENV)/.installed
	$(BIN)/swarmhive campaign --out reports/paper

# Every test: the simulated ones on both cores, then the real-time ones alone (they share the
# wall clock with their own threads only); then the type checker and ruff.
test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -n 2 -q -m "not realtime"
	$(BIN)/python -m pytest -q -m realtime
	$(BIN)/mypy
	$(BIN)/ruff check src tests benchmarks

bench: $(VENV)/.installed-test
	$(BIN)/python -m benchmarks.run_all

clean:
	rm -rf $(VENV) reports .pytest_cache
