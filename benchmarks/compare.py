#!/usr/bin/python3
"""Times simba and PyTorch on the same items, alternately, in one session; prints medians and ratios.

Each round, for each thread count, runs (in an order that rotates from round to round):
  ceilings     bench_gemm: the FMA peak and the GEMMs of each network through OpenBLAS's AVX-512
               kernels and through Eigen (best environment); with --onednn-build the oneDNN
               build's bench_gemm, which adds dnnl_sgemm's set (and with --bf16 the bf16 set)
  ours         bench_networks + bench_sac of the Eigen build                (best, default env)
  ours-blas    the same programs of a -DSIMBA_USE_BLAS=ON build, if given   (best, default env)
  ours-onednn  the same programs of a -DSIMBA_USE_ONEDNN=ON build (--onednn-build): float
               products through dnnl_sgemm                                  (best, default env)
  ours-onednn-bf16  with --bf16: the same oneDNN binaries with SIMBA_BENCH_BF16=1
               (bench_support.hpp: simba::gemm::set_bf16(true), bf16 inputs / f32 accumulation;
               the programs exit non-zero, and this script stops, if bf16 is refused)
                                                                            (best, default env)
  torch        benchmarks/pytorch/simba_torch.py under /usr/bin/python3     (best, default env)
  torch-bf16   with --bf16: simba_torch.py --bf16 (forwards and losses under
               torch.autocast("cpu", dtype=torch.bfloat16), f32 master weights)
                                                                            (best, default env)
  latency      with --latency / --latency-only: bench_latency (batch 1, one thread) of each build
               and simba_torch.py --latency (eager, eager + inference_mode, TorchScript script and
               trace), best environment only
Environments:
  best     OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset (OpenBLAS detects the core and its cache
           and picks its AVX-512 kernels), OPENBLAS_NUM_THREADS =
           thread count, GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:
           glibc.malloc.trim_threshold=4294967295 (no mmap/munmap churn for large buffers)
  default  the environment this script was started in, untouched (on the project's machines
           OPENBLAS_CORETYPE=Haswell and OPENBLAS_NUM_THREADS unset, so OpenBLAS uses every core
           whatever torch.set_num_threads says)
Only the benchmark commands started here see the best environment; nothing else is changed.

The tables report the median over rounds of each program's mean time per iteration, the ratio
ours / torch (below 1: we are faster), matrix-product GFLOP/s (FLOPs counted by bench_support.hpp,
the same count for both sides), and that rate as a percentage of the same-round ceilings: the
network's own GEMMs through OpenBLAS (the best SGEMM on this machine) and the FMA peak. The
latency table gives us per call, ours / TorchScript (the faster of script and trace) and the heap
allocations per call of bench_latency. Both outputs name the CPU model (/proc/cpuinfo) and the
OpenBLAS core each environment selects (openblas_get_corename, asked in that environment).

With --onednn-build the main table gains the ours-onednn columns and the ratio ours-onednn / torch
(f32 against f32, best environment); with --bf16 also ours-onednn-bf16 and torch-bf16, and the
ratios ours-onednn-bf16 / torch (our bf16 against torch's f32) and ours-onednn-bf16 / torch-bf16
(bf16 against autocast bf16). The % SGEMM / % peak columns stay those of the Eigen build (and
ours-blas); the best-of-rounds table lists every column. Without these flags the output is as
before. The floors table divides each item's GEMM FLOPs at the fastest GEMM set rate by torch's
time: no implementation on those GEMMs can beat that ratio. --bf16 does not combine with --v2 or
the latency items (no bf16 counterparts).
"""

import argparse
import ctypes.util
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TORCH_SCRIPT = os.path.join(HERE, "pytorch", "simba_torch.py")
CLOCK = "real"  # or "cpu" (--clock)
BEST_TUNABLES = "glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967295"

# name (without /threads:n) -> which GEMM set is its SGEMM ceiling
ITEMS = {
    "critic91/predict": "critic91",
    "critic91/forward": "critic91",
    "critic91/fwd_bwd": "critic91",
    "critic91/adamw": None,
    "critic91/fwd_bwd_adamw": "critic91",
    "critic261/fwd_bwd": "critic261",
    "critic261/fwd_bwd_adamw": "critic261",
    "actor91/predict": "actor91",
    "actor91/fwd_bwd": "actor91",
    "actor91/fwd_bwd_adamw": "actor91",
    "tiny4/predict": "tiny4",
    "tiny4/fwd_bwd_adamw": "tiny4",
    "sac_paper/update": "sac_paper",
    "sac_small/update": "sac_small",
    # SimbaV2 (issue 11 item 6): no GEMM set of their own in bench_gemm, so no % SGEMM.
    "v2critic91/fwd_bwd": None,
    "v2critic91/fwd_bwd_adamw": None,
    "v2sac_paper/update": None,
}
# --v2: SimBa against SimbaV2 at the same width (and the SimbaV2 critic in torch, simbav2_torch.py);
# the SimbaV2 SAC update has no torch counterpart (ours only).
V2_ITEMS = ["critic91/fwd_bwd", "v2critic91/fwd_bwd", "critic91/fwd_bwd_adamw",
            "v2critic91/fwd_bwd_adamw", "sac_paper/update", "v2sac_paper/update"]
V2_PAIRS = [("v2critic91/fwd_bwd", "critic91/fwd_bwd"),
            ("v2critic91/fwd_bwd_adamw", "critic91/fwd_bwd_adamw"),
            ("v2sac_paper/update", "sac_paper/update")]
QUICK_ITEMS = ["critic91/fwd_bwd", "tiny4/fwd_bwd_adamw", "sac_small/update"]
# bench_latency.cpp's items (batch 1, one thread) and simba_torch.py --latency's modes.
LATENCY_ITEMS = [f"{case}/{item}" for case in ("latency_paper", "latency_small")
                 for item in ("act_deterministic", "act_stochastic", "actor", "critic")]
TORCH_LATENCY_MODES = ["eager", "eager_inference", "script", "trace"]


def env_for(config, threads):
    env = dict(os.environ)
    if config == "best":
        env.pop("OPENBLAS_CORETYPE", None)
        env.pop("OPENBLAS_L2_SIZE", None)
        env["OPENBLAS_NUM_THREADS"] = str(threads)
        env["GLIBC_TUNABLES"] = BEST_TUNABLES
    return env


def regex(names, threads):
    return "^(" + "|".join(names) + f")/threads:{threads}(/|$)"


def run(cmd, env):
    """Runs cmd quietly; on failure shows its stderr and stops."""
    done = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        raise SystemExit(f"failed ({done.returncode}): {' '.join(cmd)}")


def run_google_benchmark(binary, names, threads, env, min_time):
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        cmd = [binary, f"--benchmark_filter={regex(names, threads)}",
               f"--benchmark_min_time={min_time}", f"--benchmark_out={out.name}",
               "--benchmark_out_format=json"]
        run(cmd, env)
        data = json.load(open(out.name))
    results = {}
    for b in data["benchmarks"]:
        name = b["name"].removesuffix("/real_time").rsplit("/threads:", 1)[0]
        scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b["time_unit"]]
        results[name] = {"ms": b[CLOCK + "_time"] * scale, "gflop": b.get("GFLOP"),
                         "allocs": b.get("allocs")}
    return results


def run_torch(names, threads, env, min_time, foreach, latency=False, bf16=False):
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        cmd = ["/usr/bin/python3", TORCH_SCRIPT, "--threads", str(threads), "--min-time",
               str(min_time), "--foreach", foreach, "--json", out.name, "--filter",
               regex(names, threads)] + (["--latency"] if latency else []) + \
            (["--bf16"] if bf16 else [])
        run(cmd, env)
        data = json.load(open(out.name))
    return {b["name"].rsplit("/threads:", 1)[0]: {"ms": b[CLOCK + "_time_ms"]}
            for b in data["benchmarks"]}


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


CORENAME_SCRIPT = """
import ctypes
lib = ctypes.CDLL({lib!r})
lib.openblas_get_corename.restype = ctypes.c_char_p
lib.openblas_get_config.restype = ctypes.c_char_p
print(lib.openblas_get_corename().decode() + " (" + lib.openblas_get_config().decode() + ")")
"""


def openblas_core(env):
    """The core OpenBLAS selects in `env` (it reads OPENBLAS_CORETYPE when it is loaded, so each
    environment is asked in a process of its own)."""
    lib = ctypes.util.find_library("openblas")
    if lib is None:
        return "OpenBLAS not found"
    done = subprocess.run(["/usr/bin/python3", "-c", CORENAME_SCRIPT.format(lib=lib)], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return done.stdout.strip() if done.returncode == 0 else "unknown: " + done.stderr.strip()


def load_average():
    return os.getloadavg()[0]


def median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def round_median(rounds, threads, label, name, key="ms"):
    """Median over the rounds run at `threads` of one item's `key` in the run `label`."""
    return median([x["runs"][label].get(name, {}).get(key) for x in rounds
                   if x["threads"] == threads])


def fmt(v, digits=2):
    return "-" if v is None else f"{v:.{digits}f}"


CEILING_TITLES = {"openblas": "OpenBLAS", "eigen": "Eigen", "onednn": "oneDNN",
                  "onednn_bf16": "oneDNN bf16"}


# Items that include the critic91 AdamW step (their floors add it, when critic91/adamw was timed).
CRITIC_ADAMW_ITEMS = {"critic91/fwd_bwd_adamw", "sac_paper/update"}


def floor_table(names, med, set_rate, peak, backends, bf16):
    """The floor under each item's time: its matrix-product FLOPs (bench_support.hpp's count) at
    the fastest f32 rate measured in these rounds for the item's own GEMM set (the same products
    in the same order, run alone), and at the FMA peak; with --bf16 also at the bf16 set's rate.
    Divided by torch's time (torch-bf16's for bf16), it is the lowest ratio any implementation on
    these GEMMs could reach, whatever it did with the rest of its work. Items that include the
    critic's optimiser step also get the floor plus our critic91/adamw time (a memory-bound pass
    over the critic's 4.3M parameters, gradients and moments), where that item was timed."""
    f32 = [b for b in backends if b != "onednn_bf16"]
    adamw = med("ours/best", "critic91/adamw") if "critic91/adamw" in names else None
    lines = ["Floors: the item's GEMM FLOPs at the fastest f32 rate of its own GEMM set above (and "
             "at the FMA peak; bf16: at the bf16 set's rate), divided by torch's time "
             "(torch-bf16's for bf16); no implementation on these GEMMs goes below these ratios. "
             "'+ AdamW': the same plus our critic91/adamw time, for the items that contain that "
             "step.", ""]
    header = ["item", "GFLOP", "f32 set GFLOP/s", "f32 floor ms", "f32 floor / torch",
              "f32 floor + AdamW / torch", "FMA-peak floor / torch"]
    if bf16:
        header += ["bf16 set GFLOP/s", "bf16 floor ms", "bf16 floor / torch-bf16",
                   "bf16 floor + AdamW / torch-bf16"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]

    def plus_adamw(floor, name, torch_ms):
        if floor and adamw and torch_ms and name in CRITIC_ADAMW_ITEMS:
            return fmt((floor + adamw) / torch_ms)
        return "-"

    for name in names:
        gflop = med("ours/best", name, "gflop")
        n = ITEMS[name]
        if not gflop or not n:
            continue
        t = med("torch/best", name)
        rate = max([r for r in (set_rate(b, n) for b in f32) if r] or [0]) or None
        floor = gflop / rate * 1e3 if rate else None
        row = [name, fmt(gflop, 3), fmt(rate, 1), fmt(floor),
               fmt(floor / t if floor and t else None), plus_adamw(floor, name, t),
               fmt(gflop / peak * 1e3 / t if peak and t else None)]
        if bf16:
            tb = med("torch-bf16/best", name)
            rb = set_rate("onednn_bf16", n)
            fb = gflop / rb * 1e3 if rb else None
            row += [fmt(rb, 1), fmt(fb), fmt(fb / tb if fb and tb else None),
                    plus_adamw(fb, name, tb)]
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    return lines


def two_thread_table(names, rounds, builds, backends):
    """Two threads against one, best environment: each build's item time and each GEMM set's time
    at 2 threads divided by the same at 1 thread (medians over rounds). The GEMM set's ratio bounds
    the item's from below unless the rest of the item's work scales better than its GEMMs."""
    def med(threads, label, name):
        return round_median(rounds, threads, label, name)

    labels = [label for label in builds]
    header = (["item"] + [f"{label} 2t/1t" for label in labels] + ["torch 2t/1t"] +
              [f"GEMMs {CEILING_TITLES[b]} 2t/1t" for b in backends])
    lines = ["Two threads against one (median ms at 2 threads / median ms at 1 thread, best "
             "environment; GEMMs: the item's GEMM set alone):", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name in names:
        row = [name]
        for label in labels + ["torch"]:
            a, b = med(2, f"{label}/best", name), med(1, f"{label}/best", name)
            row.append(fmt(a / b if a and b else None))
        for b in backends:
            n = ITEMS[name]
            x = med(2, "ceilings", f"gemms_{b}/{n}") if n else None
            y = med(1, "ceilings", f"gemms_{b}/{n}") if n else None
            row.append(fmt(x / y if x and y else None))
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build", required=True, help="build directory of the Eigen build")
    parser.add_argument("--blas-build", help="build directory of a -DSIMBA_USE_BLAS=ON build")
    parser.add_argument("--onednn-build",
                        help="build directory of a -DSIMBA_USE_ONEDNN=ON build (ours-onednn)")
    parser.add_argument("--bf16", action="store_true",
                        help="with --onednn-build: also ours-onednn-bf16 (SIMBA_BENCH_BF16=1) and "
                             "torch-bf16 (simba_torch.py --bf16, autocast)")
    parser.add_argument("--items",
                        help="comma-separated item names (e.g. critic91/fwd_bwd_adamw,"
                             "sac_paper/update) instead of the default set")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--min-time", type=float, default=0.5)
    parser.add_argument("--foreach", choices=["on", "off"], default="off",
                        help="torch AdamW foreach flag (see README: off is faster here)")
    parser.add_argument("--clock", choices=["real", "cpu"], default="real",
                        help="wall time (default), or CPU time when the machine is loaded: the "
                             "main thread's for simba, the process's for torch; 1 thread only")
    parser.add_argument("--quick", action="store_true", help="three items only (smoke test)")
    parser.add_argument("--latency", action="store_true",
                        help="also the batch-1 latency items (bench_latency, simba_torch.py "
                             "--latency), at one thread")
    parser.add_argument("--latency-only", action="store_true",
                        help="only the latency items (no networks, no ceilings)")
    parser.add_argument("--v2", action="store_true",
                        help="SimbaV2 against SimBa: the V2_ITEMS only, and a SimbaV2 / SimBa "
                             "ratio table (ours and torch, same rounds)")
    parser.add_argument("--best-only", action="store_true",
                        help="only the best environment (skip the default-environment runs)")
    parser.add_argument("--markdown", help="write the tables here")
    parser.add_argument("--json", help="write every round's raw numbers here")
    args = parser.parse_args()
    global CLOCK
    CLOCK = args.clock
    if CLOCK == "cpu" and args.threads != "1":
        parser.error("--clock cpu measures one thread only: use --threads 1")
    if args.bf16 and not args.onednn_build:
        parser.error("--bf16 needs --onednn-build (bf16 products are oneDNN's)")
    if args.bf16 and (args.v2 or args.latency or args.latency_only):
        parser.error("--bf16 has no --v2 or latency counterparts")
    if args.items and (args.quick or args.v2):
        parser.error("--items replaces --quick and --v2")
    if args.items and any(n not in ITEMS for n in args.items.split(",")):
        parser.error(f"--items: unknown item; known: {', '.join(ITEMS)}")

    names = ([] if args.latency_only else args.items.split(",") if args.items
             else QUICK_ITEMS if args.quick else V2_ITEMS if args.v2
             else [n for n in ITEMS if not n.startswith("v2")])
    latency_names = LATENCY_ITEMS if args.latency or args.latency_only else []
    torch_latency_names = [f"{n}/{m}" for n in latency_names for m in TORCH_LATENCY_MODES]
    ours_names = [n for n in names if not n.startswith(("sac_", "v2sac_"))]
    sac_names = [n for n in names if n.startswith(("sac_", "v2sac_"))]
    # The GEMM sets are timed by the oneDNN build's bench_gemm when there is one: it has the
    # onednn (dnnl_sgemm) and, in a SIMBA_USE_ONEDNN build, the onednn_bf16 sets besides these.
    ceiling_backends = ["openblas", "eigen"] + (["onednn"] if args.onednn_build else []) + \
        (["onednn_bf16"] if args.bf16 else [])
    ceiling_sets = sorted({ITEMS[x] for x in names if ITEMS[x]})
    ceiling_names = ["fma_peak"] + [f"gemms_{b}/{n}" for b in ceiling_backends
                                    for n in ceiling_sets]
    threads_list = [int(t) for t in args.threads.split(",")]
    machine = {"cpu_model": cpu_model(), "node": platform.node(),
               "openblas_core": {config: openblas_core(env_for(config, 1))
                                 for config in ("best", "default")},
               "environment": {k: os.environ.get(k) for k in
                               ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS")}}

    builds = {"ours": args.build}
    if args.blas_build:
        builds["ours-blas"] = args.blas_build
    if args.onednn_build:
        builds["ours-onednn"] = args.onednn_build
    # The labels whose programs run with bf16 products (SIMBA_BENCH_BF16=1): the oneDNN build again.
    bf16_labels = set()
    if args.bf16:
        builds["ours-onednn-bf16"] = args.onednn_build
        bf16_labels.add("ours-onednn-bf16")
    # The latency items are timed for the f32 builds only (--bf16 refuses the latency items).
    latency_builds = {k: v for k, v in builds.items() if k not in bf16_labels}

    def ours(build, config, threads, bf16=False):
        def run():
            env = env_for(config, threads)
            if bf16:
                env["SIMBA_BENCH_BF16"] = "1"
            else:
                env.pop("SIMBA_BENCH_BF16", None)  # f32 columns are f32 whatever the caller set
            r = {}
            if ours_names:
                r.update(run_google_benchmark(os.path.join(build, "benchmarks", "bench_networks"),
                                              ours_names, threads, env, args.min_time))
            if sac_names:
                r.update(run_google_benchmark(os.path.join(build, "benchmarks", "bench_sac"),
                                              sac_names, threads, env, args.min_time))
            return r
        return run

    def torch(config, threads, bf16=False):
        return lambda: run_torch(names, threads, env_for(config, threads), args.min_time,
                                 args.foreach, bf16=bf16)

    def ours_latency(build):
        return lambda: run_google_benchmark(os.path.join(build, "benchmarks", "bench_latency"),
                                            latency_names, 1, env_for("best", 1), args.min_time)

    def torch_latency():
        return lambda: run_torch(torch_latency_names, 1, env_for("best", 1), args.min_time,
                                 args.foreach, latency=True)

    def ceilings(threads):
        return lambda: run_google_benchmark(
            os.path.join(args.onednn_build or args.build, "benchmarks", "bench_gemm"),
            ceiling_names, threads,
            env_for("best", threads), args.min_time)

    rounds = []
    for r in range(args.rounds):
        for threads in threads_list:
            jobs = []
            if names:
                jobs.append(("ceilings", ceilings(threads)))
                for config in ("best",) if args.best_only else ("best", "default"):
                    for label, build in builds.items():
                        jobs.append((f"{label}/{config}",
                                     ours(build, config, threads, label in bf16_labels)))
                    jobs.append((f"torch/{config}", torch(config, threads)))
                    if args.bf16:
                        jobs.append((f"torch-bf16/{config}", torch(config, threads, bf16=True)))
            if latency_names and threads == 1:
                for label, build in latency_builds.items():
                    jobs.append((f"{label}/latency", ours_latency(build)))
                jobs.append(("torch/latency", torch_latency()))
            if not jobs:  # --latency-only at a thread count other than 1
                continue
            shift = r % len(jobs)
            jobs = jobs[shift:] + jobs[:shift]
            record = {"round": r, "threads": threads, "load_before": load_average(), "runs": {}}
            for label, job in jobs:
                record["runs"][label] = job()
                print(f"round {r} threads {threads} {label} done (load {load_average():.2f})",
                      file=sys.stderr, flush=True)
            record["load_after"] = load_average()
            rounds.append(record)

    lines = [f"Measured {datetime.datetime.now().isoformat(timespec='minutes')} on "
             f"{platform.node()}: {args.rounds} rounds, min time {args.min_time} s per item, "
             f"load average {min(x['load_before'] for x in rounds):.1f}-"
             f"{max(x['load_after'] for x in rounds):.1f}, {args.clock} time. "
             f"torch AdamW foreach={args.foreach}.",
             "",
             f"CPU: {machine['cpu_model']}. OpenBLAS core: best environment "
             f"{machine['openblas_core']['best']}, default environment "
             f"{machine['openblas_core']['default']} (OPENBLAS_CORETYPE="
             f"{machine['environment']['OPENBLAS_CORETYPE'] or 'unset'}, OPENBLAS_L2_SIZE="
             f"{machine['environment']['OPENBLAS_L2_SIZE'] or 'unset'} in this session).",
             ""]
    columns = [c for c in ["ours/best", "ours/default", "ours-blas/best", "ours-blas/default",
                           "ours-onednn/best", "ours-onednn/default", "ours-onednn-bf16/best",
                           "ours-onednn-bf16/default", "torch/best", "torch/default",
                           "torch-bf16/best", "torch-bf16/default"]
               if (c.split("/")[0] in builds or c.split("/")[0] == "torch" or
                   (c.startswith("torch-bf16") and args.bf16)) and
               not (args.best_only and c.endswith("/default"))]
    # --onednn-build / --bf16 ratio columns, all in the best environment: (header, numerator label,
    # denominator label). Empty without those flags, so the tables are as before.
    extra_ratios = []
    if args.onednn_build:
        extra_ratios.append(("ours-onednn/torch", "ours-onednn", "torch"))
    if args.bf16:
        extra_ratios += [("ours-onednn-bf16/torch", "ours-onednn-bf16", "torch"),
                         ("ours-onednn-bf16/torch-bf16", "ours-onednn-bf16", "torch-bf16")]
    for threads in threads_list if names else []:
        rs = [x for x in rounds if x["threads"] == threads]

        def med(label, name, key="ms", threads=threads):
            return round_median(rounds, threads, label, name, key)

        def best(label, name):
            vals = [x["runs"][label].get(name, {}).get("ms") for x in rs]
            vals = [v for v in vals if v is not None]
            return min(vals) if vals else None

        peak = median([x["runs"]["ceilings"]["fma_peak"]["gflop"] / x["runs"]["ceilings"]
                       ["fma_peak"]["ms"] * 1e3 for x in rs])
        lines.append(f"### {threads} thread{'s' if threads > 1 else ''}: median ms per iteration")
        lines.append("")
        lines.append(f"FMA peak {peak:.0f} GFLOP/s. Ratios are ours / torch in the best "
                     "environment (below 1: simba is faster). GFLOP/s counts matrix products only; "
                     "% SGEMM is relative to the same network's GEMMs run alone through OpenBLAS "
                     "(AVX-512 kernels), % peak to the FMA peak.")
        lines.append("")
        header = ["item"] + [f"{c} ms" for c in columns]
        header += ["ours/torch", "ours-blas/torch"] if "ours-blas" in builds else ["ours/torch"]
        header += [h for h, _, _ in extra_ratios]
        header += ["ours GFLOP/s", "ours % SGEMM", "ours % peak"]
        header += ["ours-blas % SGEMM"] if "ours-blas" in builds else []
        header += ["torch % SGEMM"]
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "---|" * len(header))
        for name in names:
            row = [name] + [fmt(med(c, name)) for c in columns]
            t = med("torch/best", name)
            for label in ["ours"] + (["ours-blas"] if "ours-blas" in builds else []):
                o = med(f"{label}/best", name)
                row.append(fmt(o / t if o and t else None))
            for _, num, den in extra_ratios:
                a, b = med(f"{num}/best", name), med(f"{den}/best", name)
                row.append(fmt(a / b if a and b else None))
            o = med("ours/best", name)
            gflop = med("ours/best", name, "gflop")
            ceiling_set = ITEMS[name]
            if gflop and o and ceiling_set:
                rate = gflop / o * 1e3
                set_rate = median([x["runs"]["ceilings"][f"gemms_openblas/{ceiling_set}"]["gflop"] /
                                   x["runs"]["ceilings"][f"gemms_openblas/{ceiling_set}"]["ms"] * 1e3
                                   for x in rs])
                row += [fmt(rate, 1), fmt(100 * rate / set_rate, 0), fmt(100 * rate / peak, 0)]
                if "ours-blas" in builds:
                    ob = med("ours-blas/best", name)
                    row.append(fmt(100 * gflop / ob * 1e3 / set_rate, 0) if ob else "-")
                row.append(fmt(100 * gflop / t * 1e3 / set_rate, 0) if t else "-")
            else:
                row += ["-"] * (5 if "ours-blas" in builds else 4)
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
        lines.append(f"Ceilings, {threads} thread{'s' if threads > 1 else ''} (median ms, GFLOP/s):")
        lines.append("")
        lines.append("| GEMM set | " + " | ".join(f"{CEILING_TITLES[b]} {unit}"
                                                   for b in ceiling_backends
                                                   for unit in ("ms", "GFLOP/s")) + " |")
        lines.append("|---|" + "---|" * (2 * len(ceiling_backends)))

        def set_rate(backend, n):
            ms = med("ceilings", f"gemms_{backend}/{n}")
            g = med("ceilings", f"gemms_{backend}/{n}", "gflop")
            return g / ms * 1e3 if ms and g else None

        for n in ceiling_sets:
            cells = [n]
            for b in ceiling_backends:
                cells += [fmt(med("ceilings", f"gemms_{b}/{n}")), fmt(set_rate(b, n), 1)]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        lines += floor_table(names, med, set_rate, peak, ceiling_backends, args.bf16)
        lines.append(f"Best of {len(rs)} rounds (ms), best environment:")
        lines.append("")
        best_cols = ["ours/best"] + (["ours-blas/best"] if "ours-blas" in builds else []) + \
            ["torch/best"]
        ratio_cols = [c.split("/")[0] + "/torch" for c in best_cols[:-1]]
        # The --onednn-build / --bf16 columns go after the original ones (unchanged without them).
        extra_cols = [f"{label}/best" for label in ("ours-onednn", "ours-onednn-bf16")
                      if label in builds] + (["torch-bf16/best"] if args.bf16 else [])
        lines.append("| item | " + " | ".join(best_cols + ratio_cols + extra_cols +
                                              [h for h, _, _ in extra_ratios]) + " |")
        lines.append("|" + "---|" * (len(best_cols) + len(ratio_cols) + len(extra_cols) +
                                     len(extra_ratios) + 1))
        for name in names:
            vals = [best(c, name) for c in best_cols]
            ratios = [v / vals[-1] if v and vals[-1] else None for v in vals[:-1]]
            extra = [best(c, name) for c in extra_cols]
            extra_r = []
            for _, num, den in extra_ratios:
                a, b = best(f"{num}/best", name), best(f"{den}/best", name)
                extra_r.append(a / b if a and b else None)
            lines.append("| " + " | ".join([name] + [fmt(v) for v in vals + ratios + extra +
                                                     extra_r]) + " |")
        lines.append("")
        if args.v2:
            lines.append(f"SimbaV2 / SimBa at the same width, {threads} thread"
                         f"{'s' if threads > 1 else ''}: ratio of the medians above, best "
                         "environment (all measured in the same rounds):")
            lines.append("")
            labels = ["ours"] + (["ours-blas"] if "ours-blas" in builds else []) + ["torch"]
            lines.append("| SimbaV2 item / SimBa item | " + " | ".join(labels) +
                         " | ours SimbaV2 / torch SimbaV2 |")
            lines.append("|" + "---|" * (len(labels) + 2))
            for v2, v1 in V2_PAIRS:
                cells = [f"{v2} / {v1}"]
                for label in labels:
                    a, b = med(f"{label}/best", v2), med(f"{label}/best", v1)
                    cells.append(fmt(a / b if a and b else None, 3))
                a, b = med("ours/best", v2), med("torch/best", v2)
                cells.append(fmt(a / b if a and b else None, 3))
                lines.append("| " + " | ".join(cells) + " |")
            lines.append("")

    if names and 1 in threads_list and 2 in threads_list:
        lines += two_thread_table(names, rounds, builds, ceiling_backends)

    if latency_names:
        rs = [x for x in rounds if x["threads"] == 1]

        def lat(label, name):
            return median([x["runs"][label].get(name, {}).get("ms") for x in rs])

        lines.append("### Batch-1 latency, 1 thread: median us per call, best environment")
        lines.append("")
        lines.append("ours: bench_latency (Sac::act into the caller's vector, Actor::"
                     "infer_deterministic, Critic::infer); torch: simba_torch.py --latency, "
                     "eager without and with inference_mode, TorchScript (freeze(script) and "
                     "freeze(trace), under inference_mode). ours / TorchScript divides by the "
                     "faster TorchScript variant; allocs: heap allocations per call of ours.")
        lines.append("")
        ours_labels = [label for label in latency_builds]
        header = (["item"] + [f"{label} us" for label in ours_labels] +
                  [f"torch {m} us" for m in TORCH_LATENCY_MODES] +
                  [f"{label} / TorchScript" for label in ours_labels] +
                  [f"{ours_labels[0]} / torch eager_inference", "allocs"])
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "---|" * len(header))
        for name in latency_names:
            ours_us = [lat(f"{label}/latency", name) for label in ours_labels]
            ours_us = [v * 1e3 if v is not None else None for v in ours_us]
            torch_us = [lat("torch/latency", f"{name}/{m}") for m in TORCH_LATENCY_MODES]
            torch_us = [v * 1e3 if v is not None else None for v in torch_us]
            scripted = [v for v in torch_us[2:] if v is not None]
            ts = min(scripted) if scripted else None
            allocs = median([x["runs"][f"{ours_labels[0]}/latency"].get(name, {}).get("allocs")
                             for x in rs])
            row = ([name] + [fmt(v, 1) for v in ours_us] + [fmt(v, 1) for v in torch_us] +
                   [fmt(v / ts if v and ts else None, 3) for v in ours_us] +
                   [fmt(ours_us[0] / torch_us[1] if ours_us[0] and torch_us[1] else None, 3),
                    fmt(allocs, 0)])
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")

    text = "\n".join(lines)
    print(text)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(text + "\n")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": machine, "rounds": rounds}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
