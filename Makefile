# Quick start: `make demo` reproduces the paper into results/, `make test` runs the suite.
# Each target creates (once) its own virtual environment in .venv and installs into it the
# exact, hashed versions pinned in requirements/lock.txt, so a fresh machine next month
# installs what CI installed today. pyproject.toml keeps the version ranges for users who
# install flexteleop into their own environment.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
LOCK   := requirements/lock.txt
STAMP  := $(VENV)/.installed-stamp
OUT    ?= results
# The lock is universal over Python >= 3.11; markers inside it pick per-version wheels.
LOCK_ARGS := pyproject.toml requirements/build.in --extra dev --universal \
             --python-version 3.11 --generate-hashes --no-header -o $(LOCK)

.PHONY: demo test bench lint docs lock mutate clean

$(STAMP): $(LOCK) pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "flexteleop needs Python >= 3.11")'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --require-hashes --no-deps -r $(LOCK)
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	@$(BIN)/python -m pip check
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/flexteleop reproduce --out $(OUT)

test: $(STAMP)
	$(BIN)/ruff check src tests examples docs/_hooks
	$(BIN)/mypy
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/flexteleop bench

lint: $(STAMP)
	$(BIN)/ruff check src tests examples docs/_hooks
	$(BIN)/mypy

docs: $(STAMP)
	$(BIN)/mkdocs build --strict --site-dir site

# Single-line mutations of the controllers, safety layer, datagram checks and campaign
# resume, each against the tests that should notice (docs/mutation-testing.md). It edits
# the source files it mutates (and restores them): run it where nothing else is testing.
mutate: $(STAMP)
	$(BIN)/python scripts/mutate.py

# Maintainers: refresh the lock to the newest versions pyproject.toml allows, reinstall,
# and run the suite. Do this when a dependency's range changes or to take up new
# releases on purpose; commit requirements/lock.txt only if `make test` passes.
lock: $(STAMP)
	$(BIN)/uv pip compile --upgrade $(LOCK_ARGS)
	rm -f $(STAMP)
	$(MAKE) test

clean:
	rm -rf $(VENV) $(OUT) site .pytest_cache .ruff_cache .mypy_cache
