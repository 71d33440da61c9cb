# One entry point for users and CI. `make test` works as the first command on a fresh clone.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup test lint format bench torques workspace gait optimise view urdf clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

lint: setup
	$(VENV)/bin/ruff check exo_pin tests bench
	$(VENV)/bin/ruff format --check exo_pin tests bench
	$(VENV)/bin/mypy

format: setup
	$(VENV)/bin/ruff format exo_pin tests bench
	$(VENV)/bin/ruff check --fix exo_pin tests bench

test: lint
	$(PY) -m pytest -q

bench: setup
	$(PY) bench/run.py

torques: setup
	$(VENV)/bin/exo-pin torques --out results

workspace: setup
	$(VENV)/bin/exo-pin workspace --step-deg 1 --out results

gait: setup
	$(VENV)/bin/exo-pin gait --out results

optimise: setup
	$(VENV)/bin/exo-pin optimise --out results

view: setup
	$(VENV)/bin/exo-pin view

urdf: setup
	$(VENV)/bin/exo-pin urdf --out urdf --force

clean:
	rm -rf results .pytest_cache
