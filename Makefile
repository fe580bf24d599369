# Everything installs from nothing: only Python 3.11, make and the package registries are assumed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: test lint typecheck pytest bench reproduce docs clean clean-cache

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(VENV)/.dev-installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[dev]'
	touch $@

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e .
	touch $@

$(VENV)/.docs-installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[docs]'
	touch $@

lint: $(VENV)/.dev-installed
	$(BIN)/ruff check src tests bench docs examples
	$(BIN)/ruff format --check src tests bench docs examples

typecheck: $(VENV)/.dev-installed
	$(BIN)/mypy

# One pytest worker a core (pytest-xdist), each test file on one worker (its module-level
# fixtures computed once), the files in the order tests/conftest.py gives them (those with a
# slow test first, so that no long file starts last); the 25 slowest tests listed at the end.
PYTEST_WORKERS ?= auto
pytest: $(VENV)/.dev-installed
	MPLBACKEND=Agg $(BIN)/pytest -n $(PYTEST_WORKERS) --dist loadfile --no-loadscope-reorder \
		--durations=25

test: lint typecheck pytest

reproduce: $(VENV)/.installed
	$(BIN)/antislip reproduce --out report

# API reference and guides into site/; --strict turns a reference to a missing module, a broken
# link, an unresolved cross-reference or a docstring warning into a failure, and
# docs/check_site.py fails on a Sphinx role the pages would show as raw text.
docs: $(VENV)/.docs-installed
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site
	$(BIN)/python docs/check_site.py site

bench: $(VENV)/.installed $(VENV)/.dev-installed
	$(BIN)/python bench/bench.py
	MPLBACKEND=Agg $(BIN)/python bench/first_run.py
	$(BIN)/python bench/critic_kernels.py
	$(BIN)/python bench/export_c.py
	NUMBA_NUM_THREADS=1 $(BIN)/python bench/step_profile.py --doc docs/performance.md
	MPLBACKEND=Agg $(BIN)/python bench/closed_loop.py
	MPLBACKEND=Agg $(BIN)/python bench/suite.py
	MPLBACKEND=Agg $(BIN)/python bench/longrun.py
	$(BIN)/python bench/envs.py
	NUMBA_NUM_THREADS=1 $(BIN)/python bench/gym_step.py
	MPLBACKEND=Agg $(BIN)/python bench/dask_sweep.py
	$(BIN)/python bench/pytest_pace.py  # make test's pytest, timed (informational)

# numba's disk cache does not notice edits to a kernel's callees in other modules: after
# changing a kernel, drop it.
clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) build dist site src/*.egg-info .pytest_cache .mypy_cache .ruff_cache

# Release artefacts: the sdist and the wheel into dist/ (python -m build), their metadata
# checked as a package index shows it (twine check --strict), then tests/test_dist.py: the
# wheel installed, not editable, into a fresh virtual environment with its dependencies from
# the package index, and `antislip --version` and a short `antislip learn` (twice: the second
# from numba's cache) run from there over a read-only site-packages. Takes minutes, so
# `make test` leaves it to this target (the test is skipped without ANTISLIP_DIST).
.PHONY: dist
$(VENV)/.release-installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[dev,release]'
	touch $@

dist: $(VENV)/.release-installed
	rm -rf dist
	$(BIN)/python -m build --outdir dist .
	$(BIN)/twine check --strict dist/*
	ANTISLIP_DIST=dist $(BIN)/pytest -q -p no:cacheprovider -m slow tests/test_dist.py
