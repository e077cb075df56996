#!/usr/bin/env bash
# The compile cost of including simba, as a multiple of a plain Eigen file with the same products
# and loop (compile_cost/yardstick.cpp), all compiled in the same run:
#   yardstick            plain Eigen
#   nn, header-only      compile_cost/nn_user.cpp through simba/nn.hpp
#   nn, compiled mode    the same with -DSIMBA_COMPILED_LIBRARY (what linking simba::compiled adds)
#   simba.hpp, header-only / compiled mode   the same file through the umbrella of everything
# Each figure is the user CPU seconds of one `$CXX -std=c++17 -O2 -c` (no -march, the compiler's
# defaults otherwise), the median of --runs runs, the items interleaved in each round so that load
# on a shared machine affects them alike.
#
#   benchmarks/compile_cost.sh [--runs N] [--cxx COMPILER] [--eigen INCLUDE_DIR] [--markdown FILE]
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/.." && pwd)
runs=5
cxx=${CXX:-g++}
eigen=/usr/include/eigen3
markdown=""
while (($#)); do
  case $1 in
    --runs) runs=${2:?--runs needs a value}; shift 2 ;;
    --cxx) cxx=${2:?--cxx needs a value}; shift 2 ;;
    --eigen) eigen=${2:?--eigen needs a value}; shift 2 ;;
    --markdown) markdown=${2:?--markdown needs a value}; shift 2 ;;
    -h|--help) sed -n '2,13p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "compile_cost.sh: unknown flag '$1' (try --help)" >&2; exit 2 ;;
  esac
done
if ! [[ $runs =~ ^[1-9][0-9]{0,2}$ ]]; then
  echo "compile_cost.sh: --runs must be an integer in [1, 999], got '$runs'" >&2
  exit 2
fi
if [[ ! -f $eigen/Eigen/Core ]]; then
  echo "compile_cost.sh: no Eigen/Core under $eigen (apt-get install libeigen3-dev, or --eigen)" >&2
  exit 2
fi

names=("yardstick (plain Eigen)" "simba/nn.hpp, header-only" "simba/nn.hpp, compiled mode"
       "simba/simba.hpp, header-only" "simba/simba.hpp, compiled mode")
commands=(
  "$cxx -std=c++17 -O2 -I$eigen -c $here/compile_cost/yardstick.cpp -o /dev/null"
  "$cxx -std=c++17 -O2 -I$eigen -I$root/include -DSIMBA_COMPILE_COST_HEADER=<simba/nn.hpp> -c $here/compile_cost/nn_user.cpp -o /dev/null"
  "$cxx -std=c++17 -O2 -I$eigen -I$root/include -DSIMBA_COMPILE_COST_HEADER=<simba/nn.hpp> -DSIMBA_COMPILED_LIBRARY -c $here/compile_cost/nn_user.cpp -o /dev/null"
  "$cxx -std=c++17 -O2 -I$eigen -I$root/include -DSIMBA_COMPILE_COST_HEADER=<simba/simba.hpp> -c $here/compile_cost/nn_user.cpp -o /dev/null"
  "$cxx -std=c++17 -O2 -I$eigen -I$root/include -DSIMBA_COMPILE_COST_HEADER=<simba/simba.hpp> -DSIMBA_COMPILED_LIBRARY -c $here/compile_cost/nn_user.cpp -o /dev/null"
)

log=$(mktemp)
trap 'rm -f "$log"' EXIT
declare -A samples
# user_seconds <command>: the user CPU seconds of the command (bash's `time`, no other tool needed).
user_seconds() {
  local TIMEFORMAT=%U
  { time $1 2>"$log" >/dev/null; } 2>&1 || { cat "$log" >&2; return 1; }
}
for ((round = 1; round <= runs; ++round)); do
  for i in "${!commands[@]}"; do
    if ! t=$(user_seconds "${commands[$i]}"); then
      echo "compile_cost.sh: '${names[$i]}' failed to compile: ${commands[$i]}" >&2
      exit 1
    fi
    samples[$i]+="$t "
  done
  echo "round $round/$runs done" >&2
done

median() { tr ' ' '\n' | sed '/^$/d' | sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
yard=$(echo "${samples[0]}" | median)
{
  echo "Compile cost, \`$($cxx --version | head -1)\`, -O2, user CPU s, median of $runs runs;"
  echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
  echo
  echo "| file | median s | runs (s) | x yardstick |"
  echo "|---|---:|---|---:|"
  for i in "${!commands[@]}"; do
    m=$(echo "${samples[$i]}" | median)
    printf '| %s | %.2f | %s| %.2f |\n' "${names[$i]}" "$m" "${samples[$i]}" "$(awk -v a="$m" -v b="$yard" 'BEGIN {print a / b}')"
  done
} | tee ${markdown:+"$markdown"}
