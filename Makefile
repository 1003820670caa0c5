# gantry-env: every target creates .venv and installs into it first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip

.PHONY: venv demo docs test test-slow mutate lint bench clean

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -c constraints.txt -e ".[train,test,dev,datasets,sweep]"
	touch $@

venv: $(VENV)/.installed

demo: venv
	$(PY) -m train.demo

# every results table of README and docs/, from the committed results (train/report.py)
docs: venv
	$(PY) -m train.report

# the suite runs on TEST_WORKERS processes (pytest-xdist); 2: both cores of the 2-core CI machine
TEST_WORKERS ?= 2

test: venv
	$(PY) -m pytest -q -n $(TEST_WORKERS)

test-slow: venv
	$(PY) -m pytest -q -m slow -n $(TEST_WORKERS)

# each mutation of tests/mutations.yaml alone in a copy of the tree; fails if one survives its tests
mutate: venv
	$(PY) -m tests.mutate

lint: venv
	$(PY) -m ruff check gantry_env train tests benchmarks
	$(PY) -m mypy

bench: venv
	$(PY) -m benchmarks.kinematics_speed
	$(PY) -m benchmarks.ik_benchmark
	$(PY) -m benchmarks.throughput
	$(PY) -m benchmarks.vector_throughput
	$(PY) -m benchmarks.ppo_throughput

clean:
	rm -rf $(VENV) build dist *.egg-info
