# Set-up and everyday commands. `make test` works on a fresh clone: it creates the virtual
# environment, installs everything and runs the suite.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
export MUJOCO_GL ?= egl
export SDL_VIDEODRIVER ?= dummy
export OMP_NUM_THREADS ?= 1

.PHONY: venv test lint demo benchmarks clean

venv: $(VENV)/.installed

# torch first, pinned to the CPU build: a bare requirement could pull a multi-GB CUDA build.
$(VENV)/.installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $@

# one pytest worker per CPU (pytest-xdist): every test stands on its own (own temporary
# directories, ports and stores), so the order and the worker a test lands on do not matter
test: venv
	$(PY) -m pytest -q -n auto
	$(VENV)/bin/ruff check .

lint: venv
	$(VENV)/bin/ruff check .

# The main job on embedded defaults: simulate every participant of the demo study, then analyse
# it; the last line printed is the report's path. Simulated participants resume, so a second
# `make demo` only re-analyses (the baselines come from the report's cache).
demo: venv
	$(VENV)/bin/study simulate --protocol protocols/demo.yaml
	$(VENV)/bin/study analyze --protocol protocols/demo.yaml

benchmarks: venv
	$(PY) -m benchmarks.latency
	$(PY) -m benchmarks.learning

clean:
	rm -rf $(VENV) .pytest_cache
