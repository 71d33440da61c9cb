# One entry point for users and CI. `make test` works as the first command on a fresh clone.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
BYTECODE := $(VENV)/.compiled

.PHONY: setup test lint format bench torques links workspace gait optimise sweep view urdf id wearer clean

setup: $(STAMP) $(BYTECODE)

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

# The package's bytecode, compiled whenever a module changed: an editable install has none,
# and where PYTHONDONTWRITEBYTECODE is set no run writes it, so every command compiled each
# of its modules again (+0.5 billion instructions, a third of `make torques`' own imports).
$(BYTECODE): $(STAMP) $(shell find exo_pin -name '*.py')
	@$(PY) -m compileall -q exo_pin
	@touch $(BYTECODE)

lint: setup
	$(VENV)/bin/ruff check exo_pin tests bench
	$(VENV)/bin/ruff format --check exo_pin tests bench
	$(VENV)/bin/mypy

format: setup
	$(VENV)/bin/ruff format exo_pin tests bench
	$(VENV)/bin/ruff check --fix exo_pin tests bench

# Two pytest processes: the opensim wheel cannot share one with casadi (see tests/conftest.py).
test: lint
	$(PY) -m pytest -q --part core
	$(PY) -m pytest -q --part opensim

bench: setup
	$(PY) bench/run.py

torques: setup
	$(VENV)/bin/exo-pin torques --out results

links: setup
	$(VENV)/bin/exo-pin links --out results

workspace: setup
	$(VENV)/bin/exo-pin workspace --step-deg 1 --out results

gait: setup
	$(VENV)/bin/exo-pin gait --out results

optimise: setup
	$(VENV)/bin/exo-pin optimise --out results

sweep: setup
	$(VENV)/bin/exo-pin sweep --grid a5_mm=20:150:14,l6_mm=120:180:4 --gaits default-variants --out results/sweep

view: setup
	$(VENV)/bin/exo-pin view

urdf: setup
	$(VENV)/bin/exo-pin urdf --out urdf --force

id: setup
	$(VENV)/bin/exo-pin id --setup ../shared/data/opensim/Gait10dof18musc/ID/walk_Setup_ID.xml --out results/id

.PHONY: so
so: setup
	$(VENV)/bin/exo-pin so --setup ../shared/data/opensim/Gait10dof18musc/SO/walk_Setup_SO.xml --out results/so

clean:
	rm -rf results .pytest_cache

# The wearer study on the shared Gait10dof18musc example: the device of its parts on both legs,
# its CS fitted to the motion, a 20 kg load, the parameter file's spring.
SHARED ?= ../shared
wearer: setup
	$(VENV)/bin/exo-pin wearer --setup $(SHARED)/data/opensim/Gait10dof18musc/ID/walk_Setup_ID.xml --load-kg 20 --out results/wearer
