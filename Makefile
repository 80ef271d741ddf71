# Each target does its own set-up: a .venv with the package and its dev tools.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-dev
export MUJOCO_GL ?= egl
# torch's build, chosen when .venv is made (to switch: rm -r .venv): cpu (PyTorch's CPU wheel index; torch's
# pure-Python dependencies come from the default index with the package) or cuda (the default index, whose
# Linux x86_64 wheel is the CUDA build: 2.6 GiB to download with its CUDA packages). docs/install.md
TORCH ?= cpu
TORCH_VERSION := 2.13.0
ifeq ($(TORCH),cpu)
TORCH_FROM := --no-deps --index-url https://download.pytorch.org/whl/cpu
else ifeq ($(TORCH),cuda)
TORCH_FROM :=
else
$(error TORCH=$(TORCH): use TORCH=cpu (the default) or TORCH=cuda)
endif

.PHONY: compare demo test lint setup bench bench-docs zoo docs package

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# torch first, so that the package's torch requirement is already met by the chosen build
	$(BIN)/python -m pip install --quiet $(TORCH_FROM) "torch==$(TORCH_VERSION)"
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

# the shipped agents in rl_zoo3's layout, out/zoo/<agent>/ (symlinks to m2r_gym/agents/; docs/zoo.md)
zoo: $(STAMP)
	$(BIN)/python baselines/export_zoo.py $$(dirname m2r_gym/agents/*/model.zip) --out out/zoo  # the SB3 runs

test: $(STAMP)
	$(BIN)/ruff check m2r_gym tests baselines
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check m2r_gym tests baselines
	$(BIN)/ruff format --check m2r_gym tests baselines

# the docs site into site/ (mkdocs.yml; tests/test_docs_site.py builds it the same way in CI)
docs: $(STAMP)
	$(BIN)/mkdocs build --strict

# the sdist and the wheel into dist/, their metadata checked (tests/test_package.py does the same in CI)
package: $(STAMP)
	rm -rf dist
	$(BIN)/python -m build --no-isolation --outdir dist .
	$(BIN)/twine check --strict dist/*
