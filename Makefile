# The two commands of the README: `make demo` (a full simulated harvest with a preview)
# and `make test` (lint, type check, tests). Both run the idempotent set-up first.
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: setup demo test lint wheel-smoke
setup:
	bash scripts/setup.sh

demo: setup
	$(VENV)/bin/harvest-plan demo --out out/demo

lint:
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy
	clang-format --dry-run --Werror src/cpp/*

test: setup lint
	$(PY) -m pytest

# The wheel as a user installs it: built, installed into a fresh venv, run outside the checkout.
wheel-smoke: setup
	bash scripts/wheel_smoke.sh
