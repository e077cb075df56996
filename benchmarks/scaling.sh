#!/usr/bin/env bash
# Critic forward+backward cost against width (64..1024, batch 256) and batch (32..1024, width 512):
# simba, PyTorch, and the critic's GEMMs alone through OpenBLAS and Eigen. Writes
# <out>/scaling.md, <out>/scaling_width.dat, <out>/scaling_batch.dat and <out>/scaling.png.
#
#   benchmarks/scaling.sh BUILD_DIR [THREADS] [OUT_DIR] [BLAS_BUILD_DIR]
#
# BUILD_DIR holds a Release build with benchmarks (bench_scaling). THREADS defaults to 1, OUT_DIR to
# benchmarks/results. BLAS_BUILD_DIR, if given, is a -DSIMBA_USE_BLAS=ON build whose bench_scaling
# adds a "simba BLAS" series. Both sides run in the best environment of compare.py: OPENBLAS_CORETYPE
# unset (for these commands only), OPENBLAS_NUM_THREADS=THREADS, glibc malloc tuned.
# SCALING_MIN_TIME (default 0.3 s per case), SCALING_ROUNDS (default 3; medians are reported) and
# SCALING_CLOCK (real, the default, or cpu: CPU time, for a loaded machine and one thread) adjust
# the measurement.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
build=${1:?usage: scaling.sh BUILD_DIR [THREADS] [OUT_DIR] [BLAS_BUILD_DIR]}
threads=${2:-1}
out=${3:-$here/results}
blas_build=${4:-}
min_time=${SCALING_MIN_TIME:-0.3}
clock=${SCALING_CLOCK:-real}
rounds=${SCALING_ROUNDS:-3}
mkdir -p "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

best_env=(env -u OPENBLAS_CORETYPE OPENBLAS_NUM_THREADS="$threads"
          GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967295)

# simba and PyTorch alternately, SCALING_ROUNDS times; the tables take the median per shape.
for round in $(seq 1 "$rounds"); do
  "${best_env[@]}" "$build/benchmarks/bench_scaling" --benchmark_filter="/threads:$threads/" \
    --benchmark_min_time="$min_time" --benchmark_out="$work/ours$round.json" \
    --benchmark_out_format=json >/dev/null 2>&1
  if [[ -n $blas_build ]]; then
    "${best_env[@]}" "$blas_build/benchmarks/bench_scaling" \
      --benchmark_filter="^critic_fwd_bwd/.*/threads:$threads/" --benchmark_min_time="$min_time" \
      --benchmark_out="$work/blas$round.json" --benchmark_out_format=json >/dev/null 2>&1
  fi
  "${best_env[@]}" /usr/bin/python3 "$here/pytorch/simba_torch.py" --scaling --threads "$threads" \
    --min-time "$min_time" --json "$work/torch$round.json" >/dev/null
done

/usr/bin/python3 - "$work" "$out" "$threads" "$clock" <<'PY'
import glob, json, os, re, statistics, sys
work, out, threads, clock = sys.argv[1:5]
samples, gflop = {}, {}
def key(name):
    m = re.search(r"width:(\d+)/batch:(\d+)", name)
    return int(m.group(1)), int(m.group(2))
for path in glob.glob(os.path.join(work, "ours*.json")):
    for b in json.load(open(path))["benchmarks"]:
        k = key(b["name"])
        samples.setdefault(k, {}).setdefault(b["name"].split("/")[0], []).append(b[f"{clock}_time"])
        gflop[k] = b["GFLOP"]
for path in glob.glob(os.path.join(work, "blas*.json")):
    for b in json.load(open(path))["benchmarks"]:
        samples.setdefault(key(b["name"]), {}).setdefault("blas", []).append(b[f"{clock}_time"])
for path in glob.glob(os.path.join(work, "torch*.json")):
    for b in json.load(open(path))["benchmarks"]:
        samples.setdefault(key(b["name"]), {}).setdefault("torch", []).append(
            b[f"{clock}_time_ms"])
rows = {k: dict({s: statistics.median(v) for s, v in series.items()}, gflop=gflop[k])
        for k, series in samples.items()}
series = ["critic_fwd_bwd", "blas", "torch", "gemms_openblas", "gemms_eigen"]
labels = ["simba", "simba BLAS", "PyTorch", "GEMMs OpenBLAS", "GEMMs Eigen"]
def line(w, n, r):
    ms = [r.get(s, float("nan")) for s in series]
    return [w, n, r["gflop"]] + ms + [r["gflop"] / t * 1e3 for t in ms]
with open(os.path.join(out, "scaling.md"), "w") as f:
    f.write(f"Critic (d_in 91, 2 blocks) forward+backward, {threads} thread(s), best environment, "
            f"{clock} time, median of {len(glob.glob(os.path.join(work, 'ours*.json')))} rounds.\nTimes in ms; GFLOP/s counts matrix products only. "
            "simba/torch < 1: simba faster.\n\n")
    f.write("| width | batch | GFLOP | " + " | ".join(f"{l} ms" for l in labels) +
            " | simba/torch | simba BLAS/torch | " + " | ".join(f"{l} GFLOP/s" for l in labels) +
            " |\n")
    f.write("|" + "---|" * (5 + 2 * len(labels)) + "\n")
    k = len(series)
    for (w, n), r in sorted(rows.items()):
        v = line(w, n, r)
        f.write(f"| {w} | {n} | {v[2]:.3f} | " + " | ".join(f"{x:.2f}" for x in v[3:3 + k]) +
                f" | {v[3] / v[5]:.2f} | {v[4] / v[5]:.2f} | " +
                " | ".join(f"{x:.1f}" for x in v[3 + k:]) + " |\n")
for name, pick, col in (("width", lambda k: k[1] == 256, 0), ("batch", lambda k: k[0] == 512, 1)):
    with open(os.path.join(out, f"scaling_{name}.dat"), "w") as f:
        f.write("# width batch gflop " + " ".join(f"ms_{s}" for s in series) + " " +
                " ".join(f"gflops_{s}" for s in series) + "\n")
        for k in sorted(k for k in rows if pick(k)):
            f.write(" ".join(f"{x:.6g}" for x in line(*k, rows[k])) + "\n")
PY

gnuplot -e "dir='$out'; threads='$threads'; clock='$clock'" "$here/scaling.gp"
echo "wrote $out/scaling.md and $out/scaling.png"
