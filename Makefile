# Two entry points, each self-contained on a fresh machine (Rust + Python 3.9+ needed):
#   make run   -- set up a venv, build the extension, run the main job: the default finger's displacement
#                 table + figure, then the paper's design study (report folder finray_study/)
#   make test  -- set up a venv, build, then: cargo fmt --check, clippy, cargo test, pytest, and the
#                 docs site (mkdocs --strict: API reference from the docstrings, warnings are errors)
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
PIP     = $(VENV)/bin/pip

.PHONY: run test setup build rust-checks pytest docs clean bench

$(VENV)/.deps: pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet "maturin>=1.9.4,<2" "numpy>=1.22" "pytest>=7" "hypothesis>=6" "scipy>=1.9" "matplotlib>=3.5" "dask[distributed]>=2023.1" \
		"mkdocs>=1.5,<2" "mkdocstrings[python]>=0.24" "mypy>=1.8"
	touch $@

setup: $(VENV)/.deps

build: setup
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin develop --release --quiet

run: build
	$(PY) -m finray_rs
	$(PY) -m finray_rs study --out finray_study

rust-checks:
	cargo fmt --all -- --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --features python -- -D warnings
	cargo test --release

pytest: build
	$(PY) -m pytest tests -q

# The documentation site (docs/ + the API reference from the docstrings) into site/; warnings fail.
docs: setup
	$(VENV)/bin/mkdocs build --strict --quiet

test: rust-checks pytest docs

clean:
	rm -rf $(VENV) target site

# Speed against error (not part of `make test`): tables, CSV and PNG in results/benchmarks/
bench: build
	$(PY) -m benchmarks
