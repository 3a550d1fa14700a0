# The two set-up commands in the README: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: run test lint bench floors clean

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
	$(BIN)/ruff check src tests benchmarks tools

bench: $(VENV)/.installed-test
	$(BIN)/python -m benchmarks.run_all

# The dependency floors of pyproject.toml installed in their own environment, and the tests
# that need no hardware library run on them (tools/floor_constraints.py says why not those):
# of tests/hardware, those of the camera node, its clock and the ZeroMQ motion capture.
FLOORS := .venv-floors
FLOOR_HARDWARE_TESTS := $(addprefix tests/hardware/test_,camera_node.py camera_clock.py \
	camera_timing.py camera_calibrate_cli.py mocap_zmq.py safety.py status.py swarm_file.py)
floors:
	$(PYTHON) -m venv $(FLOORS)
	$(PYTHON) tools/floor_constraints.py constraints > $(FLOORS)/constraints.txt
	$(PYTHON) tools/floor_constraints.py requirements > $(FLOORS)/requirements.txt
	$(FLOORS)/bin/python -m pip install --quiet -c $(FLOORS)/constraints.txt -e . \
		-r $(FLOORS)/requirements.txt
	$(FLOORS)/bin/python -m pytest -n 2 -q -m "not realtime" --ignore=tests/hardware
	$(FLOORS)/bin/python -m pytest -q $(FLOOR_HARDWARE_TESTS)

clean:
	rm -rf $(VENV) $(FLOORS) reports .pytest_cache
