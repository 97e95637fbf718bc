# Two commands on a fresh clone: `make demo` (the main job) and `make test`.
# Every target creates/updates the virtualenv and builds the Rust core itself.

VENV   := .venv
PY     := $(VENV)/bin/python
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.deps-stamp
CORE   := python/cardiokin/_core.abi3.so
RUST_SOURCES := $(shell find crates -name '*.rs' -o -name Cargo.toml) Cargo.toml
PYTHON ?= python3

.PHONY: all venv build demo test test-rust test-python lint bench clean

all: build

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "maturin>=1.5,<2" numpy scipy meshio matplotlib tqdm \
		gmsh cardiac-geometries-core pytest hypothesis ruff mypy
	touch $(STAMP)

venv: $(STAMP)

# maturin builds the PyO3 extension in release mode and installs cardiokin editable.
$(CORE): $(STAMP) $(RUST_SOURCES)
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(BIN)):$$PATH $(BIN)/maturin develop --release --quiet
	touch $(CORE)

build: $(CORE)

demo: build
	$(BIN)/cardiokin demo --out out/demo

test: build test-rust lint test-python

test-rust:
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --release -- -D warnings
	cargo test -p cardiokin-core --release
	cargo build -p cardiokin-core --release --target wasm32-unknown-unknown --no-default-features

lint: $(STAMP)
	$(BIN)/ruff check python tests examples
	$(BIN)/mypy python/cardiokin

test-python: build
	$(PY) -m pytest tests

bench: build
	$(BIN)/cardiokin bench --json out/bench.json

clean:
	rm -rf $(VENV) target out $(CORE)
