#!/usr/bin/env bash
# The sanitizer check, which .ci/run runs after the README's test command: a clang tree (default build-san/) with
# AddressSanitizer and UBSan and the libFuzzer targets (-DAACHER_FUZZ=ON), then its tests: the unit and conformance
# tests, the plugin, bridge, MPI and CLI checks, and a fixed-length pass of each fuzz target (tests/fuzz/README.md).
# Left to the Release tree: the `slow` tests, the learning, Slurm and video-encoding runs, and the `install` test
# (packaging: it would install and package the sanitizer build). Any report fails.
set -euo pipefail
cd "$(dirname "$0")/.."
tree=${1:-build-san}
cxx=$(command -v clang++-14 || command -v clang++ || true)
cc=$(command -v clang-14 || command -v clang || true)
if [ -z "$cxx" ] || [ -z "$cc" ]; then
  echo "check-sanitizers: clang not found (scripts/install-deps.sh installs clang-14 and libclang-rt-14-dev)" >&2
  exit 1
fi
cmake -S . -B "$tree" -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-O1 -gline-tables-only" "-DCMAKE_C_FLAGS_DEBUG=-O1 -gline-tables-only" \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_C_COMPILER="$cc" -DAACHER_FUZZ=ON -DAACHER_BUILD_BENCHMARKS=OFF
cmake --build "$tree" -j2
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
# clang 14's runtime takes some thread-local blocks of dlopen'd libraries (the plugins') for old-glibc ones, reads a
# bogus range from the bytes before them, and its leak checker's tracer then crashes at exit now and then ("Tracer
# caught signal 11", no leak report). Not intercepting __tls_get_addr avoids that; glibc's own heap pointers keep
# those blocks reachable, so the leak check still sees what they hold.
export ASAN_OPTIONS=intercept_tls_get_addr=0${ASAN_OPTIONS:+:$ASAN_OPTIONS}
ctest --test-dir "$tree" --output-on-failure -j2 -LE '^(slow|install)$' -E '^(learning|slurm)[.]|[.]RenderCommand[.]'
