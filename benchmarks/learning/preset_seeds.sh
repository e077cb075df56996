#!/usr/bin/env bash
# Runs one simba_sac preset on several seeds and prints its table: the final evaluation return of
# each seed, the mean and the worst, user CPU seconds and the parameter checksum.
#
#   benchmarks/learning/preset_seeds.sh SIMBA_SAC ENV ALGO OUT_DIR [SEEDS [JOBS]]
#
# SIMBA_SAC is the built program (build/examples/simba_sac); ENV and ALGO as its --env and --algo;
# SEEDS a list such as "0 1 2 3 4 5 6 7 8 9" (the default); JOBS how many run at once, one thread
# each (default 1). Writes OUT_DIR/seedS/ (a simba_sac output directory with its time.txt, the
# user CPU seconds from /usr/bin/time) and OUT_DIR/table.md. A seed whose directory already holds
# a summary.json is kept, so an interrupted study continues where it stopped.
set -euo pipefail

(($# >= 4)) || { sed -n '2,11s/^# \{0,1\}//p' "$0" >&2; exit 2; }
simba_sac=$1
env=$2
algo=$3
out=$4
seeds=${5:-0 1 2 3 4 5 6 7 8 9}
jobs=${6:-1}
[[ -x $simba_sac ]] || { echo "preset_seeds.sh: $simba_sac is not an executable" >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "preset_seeds.sh: needs /usr/bin/time (apt-get install time)" >&2; exit 2; }
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "preset_seeds.sh: JOBS must be a positive integer" >&2; exit 2; }
mkdir -p "$out"

run_seed() {
  local seed=$1 dir=$out/seed$1
  [[ -f $dir/summary.json ]] && return 0
  # A run interrupted in an earlier session continues from its checkpoint.
  # PPO saves its agent at the end only and does not resume.
  local where=(--out "$dir" --overwrite)
  [[ $algo != ppo ]] && where+=(--checkpoint-every 10000)
  [[ $algo != ppo && -f $dir/checkpoint.simba ]] && where=(--resume "$dir" --checkpoint-every 10000)
  /usr/bin/time -f '%U' -o "$dir.time" "$simba_sac" --env "$env" --algo "$algo" --seed "$seed" \
    --quiet "${where[@]}" >"$dir.log" 2>&1 ||
    { echo "preset_seeds.sh: seed $seed failed, see $dir.log" >&2; return 1; }
  mv "$dir.time" "$dir/time.txt"
  mv "$dir.log" "$dir/log.txt"
}

running=0
for seed in $seeds; do
  run_seed "$seed" &
  running=$((running + 1))
  if ((running >= jobs)); then
    wait -n
    running=$((running - 1))
  fi
done
wait

value() { sed -n "s/^  \"$2\": \"\{0,1\}\([^\",]*\)\"\{0,1\},\{0,1\}$/\1/p" "$1" | head -1; }
{
  echo "| seed | final eval return | user CPU s | parameter checksum |"
  echo "|---:|---:|---:|---|"
  for seed in $seeds; do
    summary=$out/seed$seed/summary.json
    [[ -f $summary ]] || continue
    printf '| %s | %.1f | %s | %s |\n' "$seed" "$(value "$summary" final_eval_return_mean)" \
      "$(cat "$out/seed$seed/time.txt" 2>/dev/null || echo ?)" \
      "$(value "$summary" parameter_checksum)"
  done
} >"$out/table.md"
awk -F'|' 'NR > 2 { v = $3 + 0; s += v; n++; if (n == 1 || v < w) { w = v; ws = $2 } }
  END { gsub(/ /, "", ws); if (n) printf "\n%d seeds: mean %.1f, worst %.1f (seed %s)\n", n, s / n, w, ws }' \
  "$out/table.md" >"$out/summary.txt"
cat "$out/summary.txt" >>"$out/table.md"
cat "$out/table.md"
