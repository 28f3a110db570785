# Two commands: `make demo` and `make test`. Both create .venv if missing and (re)install the
# package with its test extras, at the exact versions of requirements/lock.txt, only when
# pyproject.toml or the lock changed.  `make lock` refreshes the lock; `make test-latest`
# runs the same tests in .venv-latest against the newest versions pyproject.toml allows.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := requirements/lock.txt
LATEST := .venv-latest
# `make lock LOCK_FLAGS=--upgrade`: every pin to the newest release pyproject.toml allows;
# `LOCK_FLAGS='--upgrade-package numpy'`: that one (with what it needs); none: keep the pins.
LOCK_FLAGS ?=

.PHONY: demo test test-latest lock repro lint bench clean dask-repeats

# ruff, the pyproject check and pytest, with the tools of the venv whose bin/ is $(1)
define run_tests
	$(1)/ruff check .
	$(1)/validate-pyproject pyproject.toml
	$(1)/python -m pytest -q
endef

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml $(LOCK) | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c $(LOCK) -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/synth batch problems/ --out designs/ --workers 2 || test $$? -eq 1

test: $(STAMP)
	$(call run_tests,$(BIN))

# The lock: pyproject.toml's dependencies and [test] extra, resolved for CPython 3.11 on
# x86_64 Linux.  uv is installed into .venv for this target only (`make test` needs no uv).
lock: | $(BIN)/python
	$(BIN)/python -m pip install --quiet uv
	$(BIN)/uv pip compile pyproject.toml --extra test --python-version 3.11 \
	    --python-platform x86_64-manylinux_2_28 --custom-compile-command "make lock" \
	    $(LOCK_FLAGS) -o $(LOCK)

# No lock, no stamp: every run upgrades .venv-latest to the newest resolvable versions.
test-latest:
	test -x $(LATEST)/bin/python || $(PYTHON) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install --quiet --upgrade pip
	$(LATEST)/bin/python -m pip install --quiet --upgrade --upgrade-strategy eager -e '.[test]'
	$(LATEST)/bin/python -m pip freeze --exclude-editable | \
	    grep -i -E '^(numpy|scipy|cvxpy|clarabel|control|numba)=='
	$(call run_tests,$(LATEST)/bin)

# Every shipped problem redesigned under several numerical environments (python -m
# synth.repro --help); by hand, ~20-40 min.  REPRO_FLAGS='--only mrc_lowpass --no-evaluate'
REPRO_FLAGS ?=
repro: $(STAMP)
	$(BIN)/python -m synth.repro $(REPRO_FLAGS)

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python -m benchmarks

clean:
	rm -rf $(VENV) $(LATEST) designs .pytest_cache

# Every shipped problem on a LocalCluster of 2 workers x 2 threads, compared with the process
# pool's JSON, 5 times (tests/test_batch_dask.py; ~2 min a repeat on 2 cores).
dask-repeats: $(STAMP)
	SYNTH_DASK_REPEATS=5 $(BIN)/python -m pytest -q tests/test_batch_dask.py -k repeated
