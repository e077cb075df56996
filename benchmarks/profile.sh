#!/usr/bin/env bash
# Where a benchmark's time goes, by category, from a perf cpu-clock profile of its steady state.
#
#   benchmarks/profile.sh BUILD_DIR [BENCHMARK_REGEX] [PROGRAM] [SECONDS]
#
# Defaults: 'critic91/fwd_bwd_adamw/threads:1' of bench_networks for 20 s. BUILD_DIR is best a
# Release build with debug info (-DCMAKE_CXX_FLAGS_RELEASE="-O3 -DNDEBUG -g": the same code, with
# symbols). Only the second half of the run is reported, so network construction and the first
# iterations (buffer sizing, page faults) are left out. Runs in compare.py's best environment
# (OPENBLAS_CORETYPE unset for this command only). Needs linux-perf; hardware counters are not
# required (cpu-clock sampling works in VMs without a PMU).
set -euo pipefail

build=${1:?usage: profile.sh BUILD_DIR [BENCHMARK_REGEX] [PROGRAM] [SECONDS]}
filter=${2:-critic91/fwd_bwd_adamw/threads:1}
program=${3:-bench_networks}
seconds=${4:-20}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

env -u OPENBLAS_CORETYPE GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967295 \
  perf record -q -e cpu-clock -F 2000 -o "$work/perf.data" -- \
  "$build/benchmarks/$program" --benchmark_filter="$filter" --benchmark_min_time="$seconds" \
  2>/dev/null | grep -E '^[a-z_0-9]+/' || true
perf report -i "$work/perf.data" --stdio --no-children --sort dso,sym --time 50%-100% \
  -F overhead,dso,sym 2>/dev/null >"$work/report.txt"

/usr/bin/python3 - "$work/report.txt" <<'PY'
import re, sys
# First matching rule wins: (category, regex on "dso sym").
RULES = [
    ("GEMM micro-kernel (Eigen gebp)", r"gebp_kernel"),
    ("GEMM packing (Eigen)", r"gemm_pack_(lhs|rhs)"),
    ("OpenBLAS (sgemm kernels, copies, threads)", r"libopenblas|libblas"),
    ("GEMM/GEMV driver (Eigen)", r"general_matrix_(matrix|vector)|gemv_|generic_product_impl|"
                                 r"parallelize_gemm|evaluateProductBlocking"),
    ("AdamW step", r"AdamW"),
    ("memset (zero_grad, setZero)", r"memset"),
    ("memcpy/memmove (copies)", r"memcpy|memmove"),
    ("LayerNorm", r"LayerNorm"),
    ("other layer code (bias, ReLU, residual adds, input copies, heads)",
     r"simba::(Linear|ReLU|ResidualBlock|SimbaEncoder|ValueHead|Critic|Actor|TanhGaussian|"
     r"RunningNorm)"),
    ("SAC update glue (losses, noise, Polyak)", r"simba::Sac|polyak|ParameterStore|mersenne|"
                                                 r"standard_normal|fill_standard_normal|libm"),
    ("malloc/free", r"malloc|free|_int_|sysmalloc|cfree"),
    ("OpenMP runtime (spinning, barriers)", r"libgomp"),
    ("kernel (page faults, scheduling)", r"\[kernel"),
]
def short(sym):
    """The symbol without template arguments and parameter lists."""
    out, depth = [], 0
    for ch in sym:
        if ch in "<(":
            depth += 1
        elif ch in ">)":
            depth = max(0, depth - 1)
        elif depth == 0:
            out.append(ch)
    return "".join(out).strip()

totals, examples = {}, {}
for line in open(sys.argv[1]):
    m = re.match(r"\s*([0-9.]+)%\s+(\S+)\s+\[.\]\s+(.*)", line)
    if not m:
        continue
    share, dso, sym = float(m.group(1)), m.group(2), m.group(3).strip()
    text = f"{dso} {sym}"
    cat = next((c for c, r in RULES if re.search(r, text)), "other")
    totals[cat] = totals.get(cat, 0.0) + share
    examples.setdefault(cat, []).append((share, short(sym)))
print("| share of CPU time | category | top symbols |")
print("|---|---|---|")
for cat, share in sorted(totals.items(), key=lambda kv: -kv[1]):
    tops = "; ".join(f"{s:.1f}% {n}" for s, n in sorted(examples[cat], reverse=True)[:3])
    print(f"| {share:.1f}% | {cat} | {tops.replace('|', '/')} |")
PY
