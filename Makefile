# Set-up and the two Quick start commands. Each target creates the virtual environment
# and installs pbd_drake into it on first use (Python >= 3.10, network access to PyPI).
# It installs the test, ray and parquet extras, so that the tests of the Ray backend and the
# Parquet rows file run too (the package itself needs neither).
VENV ?= .venv
PYTHON ?= python3
OUT ?= out

STAMP := $(VENV)/.pbd_drake-installed

.PHONY: run test demonstrations models clean

# PYTHONWARNINGS: setuptools tells every editable install of a folder shipped under another
# name (models/ as pbd_drake_models) to beware of same-named folders; information, not a fault.
$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	PYTHONWARNINGS='ignore:Editable installation' $(VENV)/bin/python -m pip install --quiet -e '.[test,ray,parquet]'
	touch $(STAMP)

## run: the main job on the bundled demonstrations: learn, execute, evaluate, report (out/report/report.md)
run: $(STAMP)
	$(VENV)/bin/pbd-drake run --out $(OUT)

## demonstrations: the simulated demonstrator performs D1-D6 again (identical to the bundled ones)
demonstrations: $(STAMP)
	$(VENV)/bin/pbd-drake task --plot $(OUT)/task.png
	$(VENV)/bin/pbd-drake demonstrate --out $(OUT)/demonstrations --html $(OUT)/replay.html

## test: the linter (ruff, with pyproject.toml's settings), then the whole test suite, one worker
## per core (pytest-xdist; work stealing keeps both busy while the long tests run), with the ten
## slowest tests and the total time at the end
test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/python -m pytest -n auto --dist worksteal --durations=10

## models: regenerate models/ from models/spindle_task.yaml
models: $(STAMP)
	$(VENV)/bin/pbd-drake models

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
