#!/usr/bin/env bash
# Builds the checkpoint fuzzer (clang, libFuzzer, ASan, UBSan) and runs it for SECONDS (default 60)
# on a corpus seeded with real network, agent and trainer checkpoints and two with hundreds of
# sections (make_seeds.cpp; no seed is larger than -max_len). Exits non-zero on a finding
# (a crash, a sanitizer report, an exception other than CheckpointError, or a refused load that
# changed its target); the input that found it is left in the build directory (crash-*).
#   tests/fuzz/run.sh [SECONDS]      environment: CXX_FUZZ (default clang++-14),
#                                    SIMBA_FUZZ_BUILD_DIR (default build-fuzz)
set -euo pipefail
seconds=${1:-60}
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${SIMBA_FUZZ_BUILD_DIR:-$root/build-fuzz}
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER="${CXX_FUZZ:-clang++-14}" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSIMBA_BUILD_TESTS=OFF -DSIMBA_BUILD_EXAMPLES=OFF \
  -DSIMBA_BUILD_BENCHMARKS=OFF -DSIMBA_BUILD_FUZZERS=ON >/dev/null
cmake --build "$build" -j2 --target checkpoint_fuzz checkpoint_fuzz_seeds
corpus="$build/fuzz_corpus"
mkdir -p "$corpus"
"$build/tests/fuzz/checkpoint_fuzz_seeds" "$corpus"
cd "$build"
./tests/fuzz/checkpoint_fuzz -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 \
  -max_len=65536 -print_final_stats=1 "$corpus"
