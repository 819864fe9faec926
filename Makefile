# Two commands for a fresh machine: `make demo` (the main job) and `make test` (the whole test suite).
# Both create the venv from requirements*.txt on first use.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   ?= .venv
PY     := $(VENV)/bin/python

# DDS stays on this machine, on a domain of our own (override ROS_DOMAIN_ID to share one).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 57
export FASTRTPS_DEFAULT_PROFILES_FILE ?= $(CURDIR)/config/fastdds_localhost.xml

.PHONY: setup demo reproduce lint test bench clean

$(VENV)/.installed: requirements.txt requirements-test.txt setup.py
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements-test.txt
	$(PY) -m pip install -q --no-deps -e .
	touch $@

setup: $(VENV)/.installed

demo: setup
	bash scripts/demo.sh

reproduce: setup
	$(VENV)/bin/sea reproduce --out out/reproduce

# ruff (ruff.toml) formats and checks everything; mypy strict on the ROS-free core and hardware layers, and
# with the defaults on the whole package (setup.cfg [mypy]).
lint: setup
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy --strict sea_control/core sea_control/hardware
	$(VENV)/bin/mypy sea_control sea_msgs_py

# Lint, then the whole suite (every shipped config drives the CAN twin, backend: twin), then the driver,
# whole-suite and closed-loop node tests again with every driver on the bus-less plant backend.
PLANT_PASS := test/nodes/test_driver.py test/nodes/test_suite.py test/nodes/test_torque_controller.py test/nodes/test_impedance.py
test: lint
	$(PY) -m pytest -q test
	SEA_TEST_BACKEND=plant $(PY) -m pytest -q $(PLANT_PASS)

bench: setup
	$(PY) bench/bench_core.py

clean:
	rm -rf out build install log .pytest_cache
