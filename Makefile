# Two entry points, each self-contained on a fresh machine (Rust + Python 3.9+ needed):
#   make run   -- set up a venv, build the extension, run the main job: the default finger's displacement
#                 table + figure, then the paper's design study (report folder finray_study/)
#   make test  -- set up a venv, build, then: cargo fmt --check, clippy, cargo test, pytest, the wheel
#                 (built, installed in a fresh venv without Rust on PATH, smoke-tested) and the
#                 docs site (mkdocs --strict: API reference from the docstrings, warnings are errors)
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
PIP     = $(VENV)/bin/pip

.PHONY: run test setup build rust-checks pytest wheel wheel-test docs clean bench

$(VENV)/.deps: pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet "maturin>=1.9.4,<2" "numpy>=1.22" "pytest>=7" "hypothesis>=6" "scipy>=1.9" "matplotlib>=3.5" "dask[distributed]>=2023.1" \
		"mkdocs>=1.5,<2" "mkdocstrings[python]>=0.24" "mypy>=1.8" "ezdxf>=1.1" "shapely>=2.1" "trimesh>=4"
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
	cargo clippy --features python,abi3 -- -D warnings
	cargo test --release

pytest: build
	$(PY) -m pytest tests -q

# The wheel (abi3: one file for every CPython >= 3.9 on this platform) into target/wheels/. It reuses
# the release build of `make build` (same profile and features), so after it the wheel takes ~1 s.
WHEEL_VENV = target/wheel-venv
NO_RUST_PATH := $(shell printf '%s' "$$PATH" | tr ':' '\n' | grep -v -e '\.cargo' -e rustup | paste -sd: -)

wheel: setup
	rm -rf target/wheels
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin build --release --quiet

# Install the wheel in a fresh venv with no Rust toolchain on PATH and smoke-test it from outside
# the source tree (tests/wheel_smoke.py: import, a solve against the elastica, `finray --version`),
# with $(PYTHON) and, when one is found (pyenv), the oldest Python the abi3 wheel is for (3.9).
# For Python >= 3.10 the venv is made without pip (ensurepip alone takes longer than the rest) and
# the build venv's pip installs into it (pip --python, which current pip allows for >= 3.10 only);
# 3.9 gets a venv with its own pip. numpy comes from the index, as for a user.
WHEEL_PIP_FLAGS = --quiet --no-compile --disable-pip-version-check
PYTHON_OLDEST ?= $(firstword $(wildcard $(shell pyenv root 2>/dev/null)/versions/3.9*/bin/python3.9))

wheel-test: wheel
	whl=$$(ls "$$PWD"/target/wheels/finray_rs-*.whl) && \
	for py in $(PYTHON) $(PYTHON_OLDEST); do \
		rm -rf $(WHEEL_VENV) && \
		if $$py -c 'import sys; sys.exit(sys.version_info < (3, 10))'; then \
			PATH="$(NO_RUST_PATH)" $$py -m venv --without-pip $(WHEEL_VENV) && \
			PATH="$(NO_RUST_PATH)" $(PIP) --python $(WHEEL_VENV)/bin/python install $(WHEEL_PIP_FLAGS) "$$whl"; \
		else \
			PATH="$(NO_RUST_PATH)" $$py -m venv $(WHEEL_VENV) && \
			PATH="$(NO_RUST_PATH)" $(WHEEL_VENV)/bin/pip install $(WHEEL_PIP_FLAGS) "$$whl"; \
		fi && \
		(cd / && PATH="$(abspath $(WHEEL_VENV))/bin:$(NO_RUST_PATH)" python $(abspath tests/wheel_smoke.py) "$$whl") \
		|| exit 1; \
	done

# The documentation site (docs/ + the API reference from the docstrings) into site/; warnings fail.
docs: setup
	$(VENV)/bin/mkdocs build --strict --quiet

test: rust-checks pytest wheel-test docs

clean:
	rm -rf $(VENV) target site

# Speed against error (not part of `make test`): tables, CSV and PNG in results/benchmarks/
bench: build
	$(PY) -m benchmarks
