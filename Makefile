# The team's verbs. CI (.ci/run) calls these; CONTRIBUTING.md says when to use which.
# Each recipe runs as one bash script that stops at the first failing command.

SHELL := bash
.SHELLFLAGS := -euo pipefail -c
.ONESHELL:
.DEFAULT_GOAL := help

PYTHON ?= python
DIST ?= dist
# The real motion capture the tests read; by default ../shared beside the repository.
DIRINV_SHARED ?= $(abspath $(CURDIR)/../shared)

.PHONY: help build-dev test test-rust test-kernels lint fmt typecheck bench fuzz wheel sdist test-wheel test-sdist

help: ## list the verbs
	@grep -E '^[a-z][a-z-]*:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-12s %s\n", $$1, $$2}'

build-dev: ## editable install of dirinv with the test and build tools, into the current env
	$(PYTHON) -m pip install -e ".[dev]"

test: ## the README's test command (after an install: make build-dev)
	$(PYTHON) -m pytest -q

test-rust: ## the Rust core's own tests
	cargo test -p dirinv-core

# The Python tests that run the fused yaw kernel; `make test` runs them on the auto path.
KERNEL_TESTS := tests/test_reference.py tests/test_invariance.py tests/test_invalid.py \
	tests/test_edges.py

test-kernels: ## every fused-kernel path, bit for bit: core yaw tests, test_kernel_paths.py, KERNEL_TESTS per path
	# The core's yaw tests run every path the host has, each in turn (release: the
	# proptest and the 64 MiB outputs are slow unoptimised).
	cargo test -p dirinv-core --release --lib yaw::
	$(PYTHON) -m pytest -q tests/test_kernel_paths.py
	for k in portable scalar; do
		got=$$(DIRINV_KERNEL=$$k $(PYTHON) -c 'import dirinv._core as c; print(c._kernel())')
		[ "$$got" = "$$k" ] || { echo "DIRINV_KERNEL=$$k ran the $$got path"; exit 1; }
		echo "KERNEL_TESTS with DIRINV_KERNEL=$$k"
		DIRINV_KERNEL=$$k $(PYTHON) -m pytest -q $(KERNEL_TESTS)
	done

lint: ## rustfmt check, clippy and rustdoc with warnings as errors, ruff check and ruff format --check
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --document-private-items --quiet
	ruff check python tests benches
	ruff format --check python tests benches

fmt: ## format the Rust and Python code (cargo fmt, ruff format; `ruff check --fix` sorts imports)
	cargo fmt --all
	ruff format python tests benches

typecheck: ## mypy --strict on the package, and the _core.pyi stub against the compiled module
	# Both always run, so one CI log shows every type error; either one failing fails the verb.
	status=0
	$(PYTHON) -m mypy --strict python/dirinv || status=1
	$(PYTHON) -m mypy.stubtest dirinv._core || status=1
	exit $$status

bench: ## the full benchmark harness (about 5 minutes)
	$(PYTHON) benches/bench.py

fuzz: ## every cargo-fuzz target for FUZZ_SECONDS (default 50) each; installs cargo-fuzz if missing
	bash rust/fuzz/run.sh

wheel: ## release wheel into dist/ (old dirinv wheels there are removed first)
	rm -f $(DIST)/dirinv-*.whl
	maturin build --release -o $(DIST)

sdist: ## source distribution into dist/
	rm -f $(DIST)/dirinv-*.tar.gz
	maturin sdist -o $(DIST)

test-wheel: wheel ## install the wheel in a fresh venv and run a copy of tests/ outside the tree
	tmp=$$(mktemp -d "$${TMPDIR:-/tmp}/dirinv-test-wheel.XXXXXX")
	trap 'rm -rf "$$tmp"' EXIT
	wheels=($(DIST)/dirinv-*.whl)
	[ $${#wheels[@]} -eq 1 ] || { echo "expected one wheel in $(DIST)/, found: $${wheels[*]}"; exit 1; }
	wheel=$$(realpath "$${wheels[0]}")
	echo "wheel: $$(basename "$$wheel")"
	$(PYTHON) -m venv "$$tmp/venv"
	py="$$tmp/venv/bin/python"
	"$$py" -m pip install --quiet --disable-pip-version-check "dirinv[test] @ file://$$wheel"
	cp -r tests "$$tmp/tests"
	cd "$$tmp"
	unset PYTHONPATH
	# dirinv must come from the venv's site-packages, never from the source tree.
	"$$py" - <<-'EOF'
		import sysconfig, dirinv
		site = sysconfig.get_paths()["platlib"]
		print("dirinv", dirinv.__version__, "from", dirinv.__file__)
		assert dirinv.__file__.startswith(site + "/"), f"dirinv not imported from {site}"
	EOF
	DIRINV_SHARED="$(DIRINV_SHARED)" DIRINV_REPO="$(CURDIR)" \
		"$$py" -m pytest -q -ra -p no:cacheprovider tests

test-sdist: sdist wheel ## the sdist holds the sources; a wheel built from it matches the tree's
	sdists=($(DIST)/dirinv-*.tar.gz)
	[ $${#sdists[@]} -eq 1 ] || { echo "expected one sdist in $(DIST)/, found: $${sdists[*]}"; exit 1; }
	sdist="$${sdists[0]}"
	echo "sdist: $$(basename "$$sdist")"
	files=$$(tar tzf "$$sdist")
	for f in Cargo.toml Cargo.lock pyproject.toml README.md rust/core/Cargo.toml \
		rust/python/Cargo.toml python/dirinv/__init__.py python/dirinv/_core.pyi; do
		grep -qx "[^/]*/$$f" <<<"$$files" || { echo "$$sdist lacks $$f"; exit 1; }
	done
	tmp=$$(mktemp -d "$${TMPDIR:-/tmp}/dirinv-test-sdist.XXXXXX")
	trap 'rm -rf "$$tmp"' EXIT
	# A cold build of the unpacked sdist in its own target dir (about a minute): a shared
	# target dir could reuse objects compiled from the repository's sources.
	env -u CARGO_TARGET_DIR $(PYTHON) -m pip wheel --quiet --no-deps \
		--disable-pip-version-check -w "$$tmp" "$$sdist"
	# The wheel built from the sdist holds the same package files as the one from the tree.
	$(PYTHON) - "$$tmp"/dirinv-*.whl $(DIST)/dirinv-*.whl <<-'EOF'
		import sys, zipfile
		names = [set(zipfile.ZipFile(w).namelist()) for w in sys.argv[1:]]
		from_sdist, from_tree = ({n for n in s if ".dist-info/" not in n} for s in names)
		print(sys.argv[1].rsplit("/", 1)[-1], "built from the sdist:", len(from_sdist), "files")
		assert from_sdist == from_tree, f"differ: {sorted(from_sdist ^ from_tree)}"
	EOF
