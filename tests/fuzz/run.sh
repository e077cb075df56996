#!/usr/bin/env bash
# Builds the fuzzers (clang, libFuzzer, ASan, UBSan) and runs each for SECONDS (default 60):
#   checkpoint   the checkpoint readers, on a corpus seeded with real network, agent and trainer
#                checkpoints and two with hundreds of sections (make_seeds.cpp; no seed is larger
#                than -max_len);
#   safetensors  the safetensors reader and the named-tensor loader, seeded with a network's
#                tensors in every float dtype, PyTorch-style names and every hostile case of
#                tests/support/safetensors_cases.hpp (make_safetensors_seeds.cpp).
# Exits non-zero on a finding (a crash, a sanitizer report, an exception other than the format's
# own error, or a refused load that changed its target); the input that found it is left in the
# build directory (crash-*).
#   tests/fuzz/run.sh [SECONDS] [TARGET...]   (default: checkpoint safetensors)
#   environment: CXX_FUZZ (default clang++-14), SIMBA_FUZZ_BUILD_DIR (default build-fuzz)
set -euo pipefail
seconds=${1:-60}
shift || true
targets=("$@")
if ((${#targets[@]} == 0)); then
  targets=(checkpoint safetensors)
fi
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${SIMBA_FUZZ_BUILD_DIR:-$root/build-fuzz}
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER="${CXX_FUZZ:-clang++-14}" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSIMBA_BUILD_TESTS=OFF -DSIMBA_BUILD_EXAMPLES=OFF \
  -DSIMBA_BUILD_BENCHMARKS=OFF -DSIMBA_BUILD_FUZZERS=ON >/dev/null
build_targets=()
for target in "${targets[@]}"; do
  case $target in
    checkpoint | safetensors) build_targets+=("${target}_fuzz" "${target}_fuzz_seeds") ;;
    *) echo "run.sh: unknown fuzz target '$target' (checkpoint, safetensors)" >&2; exit 2 ;;
  esac
done
cmake --build "$build" -j2 --target "${build_targets[@]}"
declare -A max_len=([checkpoint]=65536 [safetensors]=8192)
for target in "${targets[@]}"; do
  corpus="$build/fuzz_corpus/$target"
  mkdir -p "$corpus"
  "$build/tests/fuzz/${target}_fuzz_seeds" "$corpus"
  (cd "$build" && "./tests/fuzz/${target}_fuzz" -max_total_time="$seconds" -timeout=20 \
    -rss_limit_mb=2048 -max_len="${max_len[$target]}" -print_final_stats=1 "$corpus")
done
