# naogait: set-up and main jobs. Each target installs what it needs into .venv.
# PYTHON: the interpreter of the venv, 3.11 (CI), 3.12 or 3.13 (e.g. make test PYTHON=python3.12).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

export MUJOCO_GL ?= egl

.PHONY: demo test lint bench system-deps clean

system-deps:
	bash scripts/install-system-deps.sh $(PYTHON)

$(STAMP): pyproject.toml setup.py src/naogait/_kernels.c $(wildcard src/naogait/_kernels_c/*) \
		scripts/install-system-deps.sh
	bash scripts/install-system-deps.sh $(PYTHON)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[sim,dev]"
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/naogait demo --out $(OUT)

test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks setup.py
	$(BIN)/python -m pytest -n 2 -q

# The code is laid out by hand (line length 99, `# fmt: skip` where a layout carries
# meaning); the linter checks it, no formatter rewrites it.
lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks setup.py

bench: $(STAMP)
	$(BIN)/naogait bench

clean:
	rm -rf $(VENV) $(OUT)
