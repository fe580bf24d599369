# Everything installs from nothing: only Python 3.11, make and the package registries are assumed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: test lint typecheck pytest bench reproduce clean clean-cache

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(VENV)/.dev-installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[dev]'
	touch $@

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e .
	touch $@

lint: $(VENV)/.dev-installed
	$(BIN)/ruff check src tests bench docs
	$(BIN)/ruff format --check src tests bench docs

typecheck: $(VENV)/.dev-installed
	$(BIN)/mypy

pytest: $(VENV)/.dev-installed
	MPLBACKEND=Agg $(BIN)/pytest

test: lint typecheck pytest

reproduce: $(VENV)/.installed
	$(BIN)/antislip reproduce --out report

bench: $(VENV)/.installed
	$(BIN)/python bench/bench.py
	MPLBACKEND=Agg $(BIN)/python bench/closed_loop.py

# numba's disk cache does not notice edits to a kernel's callees in other modules: after
# changing a kernel, drop it.
clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
