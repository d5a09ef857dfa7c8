# One Makefile for both test suites. `make demo` and `make test` work on a fresh clone: they create
# .venv, install the Python dependencies, build the extension in release mode and run.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# pyo3 (clippy, cargo test of dependents) must see the same interpreter that maturin builds for.
export PYO3_PYTHON := $(abspath $(PY))
export VIRTUAL_ENV := $(abspath $(VENV))

.PHONY: demo test develop rust-test lint fmt py-test bench bench-rust bench-dynamics envpool-venv clean browser

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip "maturin>=1.7,<2"

# maturin installs the package with its test extra (the reference packages: scipy, pin, mujoco, ...)
# and the viewer extra (viser), which the viewer tests drive.
develop: | $(PY)
	$(VENV)/bin/maturin develop --release --quiet --extras test,viewer
	$(PY) -c "import geta._native"

demo: develop
	$(PY) evals/eval_lqr_push.py

rust-test:
	cargo test --workspace --exclude geta-py

lint: develop
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	$(VENV)/bin/ruff check py evals training
	$(VENV)/bin/ruff format --check py evals training

py-test: develop
	$(PY) -m pytest -q

test: develop browser rust-test lint py-test

# Debian's headless Chromium for the viewer's end-to-end test (py/tests/test_viewer.py), which skips
# with a reason where it is missing; so this target never fails.
browser:
	@if command -v chromium >/dev/null 2>&1; then \
		echo "browser: $$(command -v chromium)"; \
	elif command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
			|| echo "browser: apt-get could not install chromium; the viewer screenshot test will skip"; \
	else \
		echo "browser: no apt-get (or not root); the viewer screenshot test will skip"; \
	fi

fmt:
	cargo fmt --all
	$(VENV)/bin/ruff format py evals training
	$(VENV)/bin/ruff check --fix py evals training

bench-rust:
	cargo bench --workspace --exclude geta-py

bench: develop
	$(PY) evals/bench_step.py
	$(PY) evals/bench_vector.py

# EnvPool (the reference of evals/bench_vector.py) pins an older numpy: it gets a venv of its own.
envpool-venv:
	$(PYTHON) -m venv .venv-envpool
	.venv-envpool/bin/pip install -q envpool

bench-dynamics: develop
	$(PY) -m pip install -q cmeel-eigen cmeel-urdfdom-headers
	$(PY) evals/bench_dynamics.py

clean:
	cargo clean
	rm -rf $(VENV)
