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

# The emulated aarch64 CPython of test-wheel-aarch64 (.ci/aarch64-python.sh makes it once).
AARCH64_PY ?= $(CURDIR)/target/aarch64-python
# The tests the aarch64 wheel runs under emulation: the kernels (every path), the search, the
# parsers, the features and HumanML3D. The rest of the suite is Python over these.
AARCH64_TESTS ?= test_reference.py test_kernel_paths.py test_invariance.py test_search.py \
	test_numerical_edges.py test_bad_rows.py test_bad_arguments.py io/test_bvh.py \
	io/test_bvh_malformed.py io/test_deepmimic.py test_features.py humanml3d/test_humanml3d.py
ARM := aarch64-unknown-linux-gnu

# Windows, cross-built from Linux with Debian's mingw-w64 (the GNU toolchain; the release
# workflow builds the published wheel natively with MSVC). Wine runs the core's tests.
WINDOWS_TARGET := x86_64-pc-windows-gnu
WINE ?= wine

.PHONY: help build-dev test test-rust test-kernels test-rust-aarch64 lint fmt typecheck bench study study-quick fuzz wheel \
	docs docs-test \
	wheel-aarch64 sdist test-wheel test-wheel-aarch64 test-sdist cross-windows test-windows

help: ## list the verbs
	@grep -E '^[a-z][a-z0-9-]*:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-19s %s\n", $$1, $$2}'

build-dev: ## editable install of dirinv with the test and build tools, into the current env
	$(PYTHON) -m pip install -e ".[dev]"

test: ## the README's test command (after an install: make build-dev)
	$(PYTHON) -m pytest -q

test-rust: ## the Rust core's own tests
	cargo test -p dirinv-core

# The Python tests that run the fused yaw kernel; `make test` runs them on the auto path.
KERNEL_TESTS := tests/test_reference.py tests/test_invariance.py tests/test_bad_rows.py \
	tests/test_numerical_edges.py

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
	ruff check python tests benches studies docs
	ruff format --check python tests benches studies docs

fmt: ## format the Rust and Python code (cargo fmt, ruff format; `ruff check --fix` sorts imports)
	cargo fmt --all
	ruff format python tests benches studies docs

typecheck: ## mypy --strict on the package, and the _core.pyi stub against the compiled module
	# Both always run, so one CI log shows every type error; either one failing fails the verb.
	status=0
	$(PYTHON) -m mypy --strict python/dirinv || status=1
	$(PYTHON) -m mypy.stubtest dirinv._core || status=1
	exit $$status

bench: ## the full benchmark harness (docs/performance.md gives the latest run and its time)
	$(PYTHON) benches/bench.py

# The manual: Sphinx + pydata-sphinx-theme + numpydoc + myst-parser (docs/architecture.md
# says why). -E rereads every page, so a warning on an unchanged page is not hidden by the
# cache; -n makes every unresolved cross-reference a warning, -W every warning an error.
DOCS_BUILD ?= docs/_build

docs: ## the manual into docs/_build/html, warnings as errors (needs: pip install -e ".[docs]")
	$(PYTHON) -m sphinx -b html -E -W --keep-going -n -q docs $(DOCS_BUILD)/html
	echo "built $(DOCS_BUILD)/html/index.html"

docs-test: ## after make docs: the reference's inventory, and its pages in headless Chromium (screenshots in docs/_build/screenshots)
	# Required here: a missing Chromium or built site fails instead of skipping.
	DIRINV_DOCS_BUILD="$(abspath $(DOCS_BUILD))" DIRINV_DOCS_REQUIRE=1 \
		$(PYTHON) -m pytest -q -p no:cacheprovider tests/test_docs_site.py

# The learning study (studies/learning, docs/study.md); needs the learning extra (torch,
# matplotlib) and ../shared/data. Without torch it says so and exits 0.
study: ## the learning study's full run (designed for <= 30 min on 2 cores; docs/study.md gives the run it shows): study.json, figures and docs/study.md's results
	$(PYTHON) -m studies.learning --json study.json --figures docs/_static/study --doc docs/study.md

study-quick: ## the learning study's --quick run (CI; under a minute, same code path)
	$(PYTHON) -m studies.learning --quick --json "$${TMPDIR:-/tmp}/dirinv-study-quick.json"

fuzz: ## every cargo-fuzz target for FUZZ_SECONDS (default 50) each; installs cargo-fuzz if missing
	bash rust/fuzz/run.sh

wheel: ## manylinux2014 (glibc 2.17) x86_64 release wheel into dist/, linked by zig; tag checked
	rm -f $(DIST)/dirinv-*.whl
	# zig links against glibc 2.17's symbols whatever this machine's glibc is (ziglang is in
	# the dev extra); auditwheel then judges the tag (.ci/wheel_tag.py).
	maturin build --release --compatibility manylinux2014 --zig -o $(DIST)
	$(PYTHON) .ci/wheel_tag.py $(DIST)/dirinv-*manylinux_2_17_x86_64.whl x86_64

wheel-aarch64: ## manylinux2014 aarch64 wheel into dist/aarch64/, cross-built with zig; tag checked
	rustup target list --installed | grep -qx $(ARM) || rustup target add $(ARM)
	rm -f $(DIST)/aarch64/dirinv-*.whl
	maturin build --release --target $(ARM) --compatibility manylinux2014 --zig -o $(DIST)/aarch64
	$(PYTHON) .ci/wheel_tag.py $(DIST)/aarch64/dirinv-*manylinux_2_17_aarch64.whl aarch64

test-rust-aarch64: ## the Rust core's tests cross-compiled for aarch64, run under qemu-aarch64
	# Debian's gcc-aarch64-linux-gnu links them and qemu-user runs them on its arm64 libc.
	rustup target list --installed | grep -qx $(ARM) || rustup target add $(ARM)
	# Optimised, with debug assertions kept: unoptimised under emulation, the streamed-store
	# and invalid-row tests took minutes each.
	CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc \
	CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64 -L /usr/aarch64-linux-gnu" \
	CARGO_PROFILE_DEV_OPT_LEVEL=3 CARGO_PROFILE_DEV_DEBUG=0 \
		cargo test -p dirinv-core --target $(ARM)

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

test-wheel-aarch64: wheel-aarch64 ## the aarch64 wheel in an emulated aarch64 CPython: AARCH64_TESTS
	# Needs, once as root: dpkg --add-architecture arm64 && apt-get update; apt-get install
	# qemu-user (.ci/aarch64-python.sh says so when they are missing).
	bash .ci/aarch64-python.sh "$(AARCH64_PY)"
	wheel=$$(realpath $(DIST)/aarch64/dirinv-*.whl)
	echo "wheel: $$(basename "$$wheel")"
	"$(AARCH64_PY)/bin/pip-install" --no-deps --force-reinstall "$$wheel"
	tmp=$$(mktemp -d "$${TMPDIR:-/tmp}/dirinv-test-aarch64.XXXXXX")
	trap 'rm -rf "$$tmp"' EXIT
	cp -r tests "$$tmp/tests"
	cd "$$tmp/tests"
	export PYTHONPATH="$(AARCH64_PY)/site"
	"$(AARCH64_PY)/bin/python" - <<-'EOF'
		import platform, dirinv
		print("dirinv", dirinv.__version__, "on", platform.machine(), "from", dirinv.__file__)
		assert platform.machine() == "aarch64", platform.machine()
		assert dirinv.__file__.startswith("$(AARCH64_PY)/site/"), dirinv.__file__
	EOF
	DIRINV_SHARED="$(DIRINV_SHARED)" DIRINV_REPO="$(CURDIR)" \
		"$(AARCH64_PY)/bin/python" -m pytest -q -ra -p no:cacheprovider $(AARCH64_TESTS)

cross-windows: ## Windows wheel cross-built with mingw-w64 into dist/; checks dirinv/_core.pyd and its DLLs
	# Needs: apt-get install gcc-mingw-w64-x86-64 (or mingw-w64); the rustup target is added if missing.
	command -v x86_64-w64-mingw32-gcc >/dev/null || { echo "needs mingw-w64: apt-get install gcc-mingw-w64-x86-64"; exit 1; }
	rustup target list --installed | grep -qx $(WINDOWS_TARGET) || rustup target add $(WINDOWS_TARGET)
	rm -f $(DIST)/dirinv-*-win_amd64.whl
	# pyo3 writes python3.dll's import library itself (rust/python/Cargo.toml): no Windows Python.
	maturin build --release --locked --target $(WINDOWS_TARGET) -o $(DIST)
	wheels=($(DIST)/dirinv-*-win_amd64.whl)
	[ $${#wheels[@]} -eq 1 ] || { echo "expected one Windows wheel in $(DIST)/: $${wheels[*]}"; exit 1; }
	tmp=$$(mktemp -d "$${TMPDIR:-/tmp}/dirinv-cross-windows.XXXXXX")
	trap 'rm -rf "$$tmp"' EXIT
	$(PYTHON) - "$${wheels[0]}" "$$tmp" <<-'EOF'
		import sys, zipfile
		wheel, tmp = sys.argv[1:]
		z = zipfile.ZipFile(wheel)
		names = z.namelist()
		assert "dirinv/_core.pyd" in names, f"{wheel} lacks dirinv/_core.pyd"
		z.extract("dirinv/_core.pyd", tmp)
		print(wheel, "holds dirinv/_core.pyd and", len(names) - 1, "other files")
	EOF
	# A mingw runtime DLL (libgcc_s_seh-1.dll, libwinpthread-1.dll...) would be missing on
	# the user's machine: the extension may import system DLLs and python3.dll only.
	dlls=$$(x86_64-w64-mingw32-objdump -p "$$tmp/dirinv/_core.pyd" | sed -n 's/^\s*DLL Name: //p')
	echo "_core.pyd imports:" $$dlls
	grep -qx python3.dll <<<"$$dlls" || { echo "_core.pyd does not import python3.dll (abi3)"; exit 1; }
	if grep -i '^lib' <<<"$$dlls"; then echo "_core.pyd needs the mingw runtime DLLs above"; exit 1; fi

test-windows: ## the Rust core's tests cross-built for Windows and run under Wine (private prefix, no display)
	# Needs: apt-get install gcc-mingw-w64-x86-64 wine wine64; the rustup target is added if missing.
	command -v x86_64-w64-mingw32-gcc >/dev/null || { echo "needs mingw-w64: apt-get install gcc-mingw-w64-x86-64"; exit 1; }
	command -v $(WINE) >/dev/null || { echo "needs Wine: apt-get install wine wine64"; exit 1; }
	rustup target list --installed | grep -qx $(WINDOWS_TARGET) || rustup target add $(WINDOWS_TARGET)
	prefix=$$(mktemp -d "$${TMPDIR:-/tmp}/dirinv-wine.XXXXXX")
	export WINEPREFIX="$$prefix" WINEDEBUG=-all
	trap 'wineserver -k 2>/dev/null || true; rm -rf "$$prefix"' EXIT
	# No Mono or Gecko installer (no display to ask on); the ProcessPrng stand-in below is native.
	export WINEDLLOVERRIDES="mscoree,mshtml=;bcryptprimitives=n"
	timeout 300 wineboot --init
	# Wine 8.0 (Debian bookworm) has no bcryptprimitives.dll, which every Rust .exe imports.
	x86_64-w64-mingw32-gcc -O2 -shared -o "$$prefix/drive_c/windows/system32/bcryptprimitives.dll" \
		rust/wine/bcryptprimitives.c -ladvapi32
	# Optimised, with debug assertions kept: unoptimised, the yaw tests took 260 s under Wine.
	CARGO_TARGET_X86_64_PC_WINDOWS_GNU_RUNNER="timeout 900 $(WINE)" \
	CARGO_PROFILE_DEV_OPT_LEVEL=3 CARGO_PROFILE_DEV_DEBUG=0 \
		cargo test --locked -p dirinv-core --target $(WINDOWS_TARGET)
