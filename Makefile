# Every target creates .venv on first use and installs the project into it, at the versions the
# suite was last run with (constraints.txt; `make constraints` refreshes it from the dev venv, as
# name==version only: never a local file path).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
PIP := $(BIN)/python -m pip install --quiet --constraint constraints.txt
RUNTIME_STAMP := $(VENV)/.runtime-stamp
DEV_STAMP := $(VENV)/.dev-stamp

.PHONY: test demo lint typecheck pytest bench constraints clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# `make demo` needs only the runtime dependencies.
$(RUNTIME_STAMP): pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) -e .
	touch $(RUNTIME_STAMP)

# `make test` adds the dev extra (linters, test tools, third-party MAVLink peers).
$(DEV_STAMP): $(RUNTIME_STAMP)
	$(PIP) -e '.[dev]'
	touch $(DEV_STAMP)

test: $(DEV_STAMP)
	$(BIN)/ruff check gcs_planner mission tests bench
	$(BIN)/mypy
	$(BIN)/pytest -n 2 -m "not serial"
	$(BIN)/pytest -m serial

demo: $(RUNTIME_STAMP)
	$(BIN)/gcs-planner demo

bench: $(DEV_STAMP)
	$(BIN)/gcs-planner bench table2

constraints: $(DEV_STAMP)
	$(BIN)/python -m pip list --format=freeze --exclude-editable | grep -vE '^(pip|setuptools|wheel)==' > constraints.txt

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache .ruff_cache demo-output
