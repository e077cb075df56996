#!/usr/bin/env bash
# SimBa against MLP networks of about equal parameter count on one of the high-dimensional tasks,
# several seeds, then one learning-curve chart.
#
#   benchmarks/learning/simba_vs_mlp.sh SIMBA_SAC ENV OUT_DIR [STEPS [SEEDS [JOBS]]]
#
# SIMBA_SAC is the built program (build/examples/simba_sac); ENV pendulum16 or reacher16; STEPS
# defaults to the preset's; SEEDS is a list such as "0 1 2" (the default); JOBS runs that many
# at once, one thread each (default 2, one per core). Writes OUT_DIR/{simba,mlp}_seedS/ (each a
# simba_sac output directory with its log.txt), OUT_DIR/commands.txt and
# OUT_DIR/learning_curves.png, and prints a table. Runs that already have a summary.json are
# kept, so an interrupted study continues where it stopped.
#
# SimBa is the preset (actor SimBa h=64, 1 block; critic SimBa h=128, 1 block). The MLP baseline
# has 2 ReLU hidden layers of widths chosen for the same parameter count (summary.json reports both
# counts): actor 160, critic 343 (within 1 percent on both tasks).
set -euo pipefail

(($# >= 3)) || { sed -n '2,17s/^# \{0,1\}//p' "$0" >&2; exit 2; }
simba_sac=$1
env=$2
out=$3
steps=${4:-}
seeds=${5:-0 1 2}
jobs=${6:-2}
[[ -x $simba_sac ]] || { echo "simba_vs_mlp.sh: $simba_sac is not an executable" >&2; exit 2; }
[[ $env == pendulum16 || $env == reacher16 ]] || {
  echo "simba_vs_mlp.sh: ENV must be pendulum16 or reacher16, got '$env'" >&2
  exit 2
}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
mkdir -p "$out"

readonly MLP_FLAGS="--actor-arch mlp --actor-hidden 160 --actor-blocks 2 \
--critic-arch mlp --critic-hidden 343 --critic-blocks 2"

commands=()
for seed in $seeds; do
  for arch in simba mlp; do
    flags="--env $env --seed $seed --threads 1 --quiet --out $out/${arch}_seed$seed"
    [[ -n $steps ]] && flags+=" --steps $steps"
    [[ $arch == mlp ]] && flags+=" $MLP_FLAGS"
    # A finished run is kept (delete its directory to redo it).
    [[ -f $out/${arch}_seed$seed/summary.json ]] && continue
    commands+=("$simba_sac $flags")
  done
done
((${#commands[@]} == 0)) || printf '%s\n' "${commands[@]}" >>"$out/commands.txt"
# Each command's output goes to its run directory's log.txt, ending with its user, system and wall
# seconds (bash's time).
((${#commands[@]} == 0)) || printf '%s\n' "${commands[@]}" |
  xargs -P "$jobs" -I{} bash -c 'cmd="{}"; dir=${cmd##*--out }; dir=${dir%% *}; mkdir -p "$dir";
    TIMEFORMAT="user_s %U sys_s %S wall_s %R"
    { time $cmd; } >"$dir/log.txt" 2>&1 || { echo "failed: $cmd (see $dir/log.txt)" >&2; exit 255; }'

"$here/../../examples/plot_learning_curves.sh" --title "$env: SimBa vs MLP (equal parameters)" \
  "$out/learning_curves.png" "$out"/simba_seed* "$out"/mlp_seed*

printf '%-16s %12s %12s %10s %12s %10s\n' run final_return normalized wall_s env_steps/s updates/s
for dir in "$out"/simba_seed* "$out"/mlp_seed*; do
  summary=$dir/summary.json
  value() { sed -n "s/^  \"$1\": \([^,]*\),*$/\1/p" "$summary"; }
  printf '%-16s %12.1f %12.3f %10.1f %12.1f %10.1f\n' "$(basename "$dir")" \
    "$(value final_eval_return_mean)" "$(value normalized_score)" "$(value wall_seconds)" \
    "$(value env_steps_per_s)" "$(value updates_per_s)"
done
