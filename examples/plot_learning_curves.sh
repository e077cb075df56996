#!/usr/bin/env bash
# Plots learning curves (evaluation return against environment steps) from simba_sac runs.
#
#   examples/plot_learning_curves.sh [--band minmax|std] [--title TEXT] [--ymin Y] OUT.png RUN_DIR...
#
# Each RUN_DIR holds a progress.csv written by simba_sac. Runs whose directory names differ only by
# a trailing _seedN (pendulum_seed0, pendulum_seed1, ...) share a label: the chart shows their mean
# at every evaluation step with a band from the minimum to the maximum (--band minmax, default) or
# of one standard deviation (--band std) over the runs that reached that step. --ymin cuts the
# return axis at Y (for tasks whose first evaluations are orders of magnitude below the rest).
# Needs gnuplot (Debian: gnuplot-nox) and awk.
set -euo pipefail

usage() {
  sed -n '2,12s/^# \{0,1\}//p' "$0" >&2
  exit 2
}

band=minmax
title="Learning curves"
ymin="*"
while (($# > 0)); do
  case $1 in
    --band)
      (($# >= 2)) || usage
      band=$2
      [[ $band == minmax || $band == std ]] || usage
      shift 2
      ;;
    --title)
      (($# >= 2)) || usage
      title=$2
      shift 2
      ;;
    --ymin)
      (($# >= 2)) || usage
      ymin=$2
      [[ $ymin =~ ^-?[0-9]+([.][0-9]+)?([eE][-+]?[0-9]+)?$ ]] ||
        { echo "plot_learning_curves.sh: --ymin expects a number, got '$ymin'" >&2; usage; }
      shift 2
      ;;
    -h | --help) usage ;;
    --*) echo "plot_learning_curves.sh: unknown option '$1'" >&2; usage ;;
    *) break ;;
  esac
done
(($# >= 2)) || usage
out=$1
shift
command -v gnuplot >/dev/null || { echo "plot_learning_curves.sh: gnuplot not found" >&2; exit 1; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Group the runs by label, keeping the order in which labels first appear.
labels=()
declare -A files=()
declare -A counts=()
for dir in "$@"; do
  csv="${dir%/}/progress.csv"
  [[ -f $csv ]] || { echo "plot_learning_curves.sh: no progress.csv in '$dir'" >&2; exit 1; }
  head -n 1 "$csv" | grep -q '^env_step,wall_s,eval_return_mean,' ||
    { echo "plot_learning_curves.sh: '$csv' is not a simba_sac progress file" >&2; exit 1; }
  label=$(basename "${dir%/}")
  if [[ $label =~ ^(.+)_seed[0-9]+$ ]]; then label=${BASH_REMATCH[1]}; fi
  if [[ -z ${files[$label]+set} ]]; then
    labels+=("$label")
    files[$label]=""
    counts[$label]=0
  fi
  files[$label]+="$csv"$'\n'
  counts[$label]=$((counts[$label] + 1))
done

# Per label: step, mean, band low, band high, number of runs at that step (sorted by step).
plot=""
index=0
for label in "${labels[@]}"; do
  index=$((index + 1))
  data="$tmp/$index.dat"
  mapfile -t members < <(printf '%s' "${files[$label]}")
  awk -F, -v band="$band" '
    FNR == 1 { next }                         # header
    $3 == "nan" || $3 == "" { next }
    {
      step = $1 + 0; v = $3 + 0
      n[step]++; sum[step] += v; sq[step] += v * v
      if (!(step in lo) || v < lo[step]) lo[step] = v
      if (!(step in hi) || v > hi[step]) hi[step] = v
    }
    END {
      for (s in n) {
        mean = sum[s] / n[s]
        if (band == "std") {
          var = sq[s] / n[s] - mean * mean; if (var < 0) var = 0
          low = mean - sqrt(var); high = mean + sqrt(var)
        } else { low = lo[s]; high = hi[s] }
        printf "%d %.10g %.10g %.10g %d\n", s, mean, low, high, n[s]
      }
    }' "${members[@]}" | sort -n -k1,1 >"$data"
  [[ -s $data ]] || { echo "plot_learning_curves.sh: no evaluations for '$label'" >&2; exit 1; }
  runs=${counts[$label]}
  name=${label//\'/\'\'}
  if ((runs > 1)); then
    plot+="'$data' using 1:3:4 with filledcurves lc $index notitle, "
    name+=" (mean of $runs, $band band)"
  fi
  plot+="'$data' using 1:2 with linespoints lw 2 pt 7 ps 0.6 lc $index title '$name', "
done

gnuplot <<EOF
set terminal pngcairo size 1100,650 noenhanced font ",11"
set output '${out//\'/\'\'}'
set title '${title//\'/\'\'}'
set xlabel 'environment steps'
set ylabel 'evaluation return (deterministic policy)'
set grid
set key bottom right
set style fill transparent solid 0.2 noborder
set format x "%.0s%c"
set yrange [$ymin:*]
plot ${plot%, }
EOF
echo "wrote $out"
