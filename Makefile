# The two commands a newcomer needs:  `make demo`  and  `make test`.
# Both set up (or reuse) .venv and the Debian packages first; see envs/setup.sh.
SHELL := /bin/bash
VENV ?= .venv
CORES ?= all
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: setup demo test test-fast lint bench clean

setup:
	@./envs/setup.sh

## Run the embedded demo: synthesise the demo bouts and run the whole workflow on them (results/, reports).
demo: setup
	$(VENV)/bin/snakemake --cores $(CORES)
	@echo "demo: open results/dataset/index.html"

## Lint the workflow, then run the unit tests and the small end-to-end workflow runs.
test: setup lint
	@./envs/slurm-local.sh
	$(VENV)/bin/python -m pytest -q

test-fast: setup
	$(VENV)/bin/python -m pytest -q -m "not slow"

## Lint the workflow (snakemake --lint), then src/ with ruff and mypy (their settings: pyproject.toml).
lint: setup
	$(VENV)/bin/snakemake --lint
	$(VENV)/bin/ruff check src
	$(VENV)/bin/mypy

## Benchmarks print figures (they are not tests); they need the peers in envs/bench.txt. Each runs with its small
## defaults (minutes in all on 2 cores); the scripts' docstrings give the arguments of the README's figures.
bench: setup
	$(VENV)/bin/pip install -q --no-deps -r envs/bench.txt
	@for b in tests/benchmarks/bench_*.py; do echo "== $$b"; $(VENV)/bin/python $$b || exit 1; done

clean:
	rm -rf results logs benchmarks .snakemake
