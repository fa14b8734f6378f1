#!/usr/bin/env bash
# Runs every cargo-fuzz target of dirinv-core for a bounded time, seeded with the committed
# seeds, the regression files and (when present) the shared test data, under low memory
# limits so that an allocation driven by a header before the data backs it is a crash.
#
#   rust/fuzz/run.sh                 # all targets, FUZZ_SECONDS (default 50) each
#   FUZZ_SECONDS=600 rust/fuzz/run.sh bvh deepmimic
#
# Exits non-zero on the first crash, leak, timeout or out-of-memory; the input that caused
# it is left in rust/fuzz/artifacts/<target>/ -- copy it to rust/fuzz/regressions/<target>/
# (rust/core/tests/fuzz_regressions.rs replays that folder) once it is fixed.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
seconds="${FUZZ_SECONDS:-50}"
mem_mb="${FUZZ_MEM_MB:-256}"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(bvh deepmimic batch)

if ! cargo fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi
toolchain="${FUZZ_TOOLCHAIN:-nightly}"
if ! rustup run "$toolchain" rustc --version >/dev/null 2>&1; then
    rustup toolchain install "$toolchain" --profile minimal
fi

shared="$here/../../../shared/data"
for t in "${targets[@]}"; do
    corpus="$here/corpus/$t"          # grows between runs; ignored by git
    mkdir -p "$corpus" "$here/artifacts/$t"
    cp -n "$here/seeds/$t/"* "$corpus/" 2>/dev/null || true
    # Small seeds cut from the shared files (header and first frames): fuzzing whole
    # megabyte files would be slow, and the shared files are not copied into the repository.
    case "$t" in
        bvh) for f in "$shared"/bvh/*.bvh; do
                 [ -f "$f" ] && head -c 6000 "$f" >"$corpus/shared_$(basename "$f")"
             done ;;
        deepmimic) for f in "$shared"/deepmimic/*.txt; do
                 [ -f "$f" ] && head -c 3000 "$f" >"$corpus/shared_$(basename "$f")"
             done ;;
    esac
    # The parsers hold no `unsafe`: they run without a sanitizer (several times faster); the
    # batch target reaches the yaw kernels' `unsafe` SIMD code and runs under AddressSanitizer.
    # Either way every allocation above 256 MB aborts (src/lib.rs), and the RSS is limited.
    case "$t" in batch) sanitizer=address ;; *) sanitizer=none ;; esac
    sanitizer="${FUZZ_SANITIZER:-$sanitizer}"
    echo "== fuzz $t: ${seconds}s, sanitizer $sanitizer, rss/malloc limit ${mem_mb} MB"
    log="$here/artifacts/$t/last.log"
    # A small ASan quarantine, so that freed memory held for use-after-free checks does not
    # count against the RSS limit.
    if ! ASAN_OPTIONS="quarantine_size_mb=16:${ASAN_OPTIONS:-}" \
        cargo "+$toolchain" fuzz run --fuzz-dir "$here" --release -s "$sanitizer" \
        --target-dir "$here/target/$sanitizer" "$t" \
        "$corpus" "$here/regressions/$t" -- \
        -max_total_time="$seconds" -timeout=10 -max_len=16384 \
        -rss_limit_mb="$mem_mb" -malloc_limit_mb="$mem_mb" \
        -artifact_prefix="$here/artifacts/$t/" -print_final_stats=1 >"$log" 2>&1; then
        grep -v '^#[0-9]' "$log" | tail -60
        echo "fuzz $t FAILED: the input is in rust/fuzz/artifacts/$t/ (full log: $log)"
        exit 1
    fi
    grep '^stat::\(number_of_executed_units\|average_exec_per_sec\|peak_rss_mb\)' "$log"
done
echo "fuzz: all targets clean"
