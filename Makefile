# Set-up and the two Quick start commands. Each target creates the virtual environment
# and installs pbd_drake into it on first use (Python >= 3.10, network access to PyPI).
VENV ?= .venv
PYTHON ?= python3
OUT ?= out

STAMP := $(VENV)/.pbd_drake-installed

.PHONY: run test models clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

## run: the main job on the bundled task and demonstrations
run: $(STAMP)
	$(VENV)/bin/pbd-drake task --plot $(OUT)/task.png
	$(VENV)/bin/pbd-drake demonstrate --out $(OUT)/demonstrations --html $(OUT)/replay.html
	$(VENV)/bin/pbd-drake learn --demos $(OUT)/demonstrations --out $(OUT)/skill.json \
		--commands $(OUT)/commands.json --plots $(OUT)
	$(VENV)/bin/pbd-drake execute --skill $(OUT)/skill.json --preset time --html $(OUT)/execution.html
	$(VENV)/bin/pbd-drake evaluate --skill $(OUT)/skill.json --trials 4 --perturbation none --out $(OUT)/trials.json

## test: the whole test suite
test: $(STAMP)
	$(VENV)/bin/python -m pytest

## models: regenerate models/ from models/spindle_task.yaml
models: $(STAMP)
	$(VENV)/bin/pbd-drake models

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
