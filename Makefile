# Each target does its own set-up: a .venv with the package and its dev tools.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-dev
export MUJOCO_GL ?= egl

.PHONY: compare demo test lint setup bench bench-docs

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# the CPU build of torch first (a plain requirement may pull a multi-GB CUDA build)
	$(BIN)/python -m pip install --quiet "torch==2.13.0"
	$(BIN)/python -m pip install --quiet -e ".[dev,train,eval]"
	touch $(STAMP)

setup: $(STAMP)

compare: $(STAMP)
	$(BIN)/m2r compare --out out/compare

bench: $(STAMP)
	mkdir -p out/bench
	$(BIN)/m2r bench all --json out/bench/bench.json --markdown out/bench/bench.md --plot out/bench/scaling.png

# the stored run that every benchmark figure in the docs is rendered from (m2r docs --check in the tests)
bench-docs: $(STAMP)
	$(BIN)/m2r bench all --json docs/benchmarks.json --plot docs/figures/scaling.png
	$(BIN)/m2r docs --write

demo: $(STAMP)
	$(BIN)/m2r demo --out out/demo

test: $(STAMP)
	$(BIN)/ruff check m2r_gym tests baselines
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check m2r_gym tests baselines
	$(BIN)/ruff format --check m2r_gym tests baselines
