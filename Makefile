# Two commands on a fresh clone: `make demo` (the main job) and `make test`.
# Every target creates/updates the virtualenv and builds the Rust core itself.

VENV   := .venv
PY     := $(VENV)/bin/python
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.deps-stamp
CORE   := python/cardiokin/_core.abi3.so
RUST_SOURCES := $(shell find crates -name '*.rs' -o -name Cargo.toml) Cargo.toml
PYTHON ?= python3

# The browser viewer: the core as wasm, the TypeScript app built by Vite into the package.
WASM       := web/public/cardiokin.wasm
NPM_STAMP  := web/node_modules/.install-stamp
WEB_APP    := python/cardiokin/viewer/app/index.html
WEB_SOURCES := $(shell find web/src web/index.html web/vite.config.ts -type f 2>/dev/null)

.PHONY: all venv lock build core web-app toolchain demo view test test-rust test-python test-web lint bench dist dist-check fuzz clean

all: build

# Exactly the pinned versions of constraints.txt (regenerate with `make lock`).
$(STAMP): constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r constraints.txt
	touch $(STAMP)

venv: $(STAMP)

# Re-resolves the newest versions within pyproject.toml's ranges into constraints.txt.
lock:
	$(PYTHON) scripts/lock-deps

# maturin builds the PyO3 extension in release mode and installs cardiokin editable.
$(CORE): $(STAMP) $(RUST_SOURCES) | toolchain
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(BIN)):$$PATH $(BIN)/maturin develop --release --quiet
	touch $(CORE)

core: $(CORE)

# The pinned toolchain of rust-toolchain.toml with the wasm32 target; rustup installs it
# once (a no-op after).
toolchain:
	@scripts/ensure-rust-toolchain

$(WASM): $(RUST_SOURCES) | toolchain
	cargo build -p cardiokin-wasm --release --target wasm32-unknown-unknown
	mkdir -p web/public
	cp target/wasm32-unknown-unknown/release/cardiokin_wasm.wasm $(WASM)

$(NPM_STAMP): web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund
	touch $(NPM_STAMP)

$(WEB_APP): $(WASM) $(NPM_STAMP) $(WEB_SOURCES)
	cd web && npm run build

web-app: $(WEB_APP)

build: $(CORE) $(WEB_APP)

# The demo builds the viewer too, so that `cardiokin view` works right after it. It beats
# the anatomical heart when its template can be had: $CARDIOKIN_HEART_DATA, else the copy in
# the shared data beside the clone (what the tests use), else the download cache or the
# pinned download; offline with none of them, the idealized heart (docs/anatomy.md).
HEART_DATA := $(abspath $(wildcard ../shared/data/heart-meshes/heartdeformnets-wholeheart))
demo: build
	$(if $(HEART_DATA),CARDIOKIN_HEART_DATA="$${CARDIOKIN_HEART_DATA:-$(HEART_DATA)}") \
	  $(BIN)/cardiokin demo --out out/demo

view: build
	$(BIN)/cardiokin view

test: build test-rust lint test-web test-python

test-rust: toolchain
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --release -- -D warnings
	cargo test -p cardiokin-core -p cardiokin-wasm --release
	cargo build -p cardiokin-core --release --target wasm32-unknown-unknown --no-default-features
	cargo clippy -p cardiokin-wasm --release --target wasm32-unknown-unknown -- -D warnings
	cargo clippy -p cardiokin-core --release --target aarch64-unknown-linux-gnu -- -D warnings

lint: $(STAMP)
	$(BIN)/ruff check python tests examples
	$(BIN)/mypy python/cardiokin

# Unit tests, lint and types of the TypeScript, then the end-to-end tests in headless Chromium.
test-web: $(WEB_APP)
	cd web && npm run lint && npm run typecheck && npm run test:unit
	web/scripts/ensure-chromium
	cd web && npm run test:e2e

test-python: build
	$(PY) -m pytest tests

# The fuzz suites (API, scenarios, command line) with the long hypothesis profile; ends with
# the examples each test ran. `make test` runs the same suites with the bounded `ci` profile.
fuzz: $(CORE)
	$(PY) -m pytest tests -m fuzz -p no:cacheprovider --hypothesis-profile=fuzz \
		--hypothesis-show-statistics

bench: build
	$(BIN)/cardiokin bench --hearts A B C --shuffled 29000 --wasm $(WASM) --sweep-workers 1 2 \
		--json out/bench.json
	web/scripts/ensure-chromium
	cd web && npm run bench

# The abi3 wheel (holding the built viewer app) and the sdist, in dist/.
dist: build
	rm -rf dist
	$(BIN)/maturin build --release --sdist --out dist --quiet

# Installs the wheel into a fresh virtualenv outside the source tree and runs the demo and
# the static export there.
dist-check: dist
	scripts/check-wheel dist

clean:
	rm -rf $(VENV) target out dist $(CORE) web/node_modules web/dist $(WASM) python/cardiokin/viewer/app
