#!/usr/bin/env bash
# Side-by-side speed of two convpipe binaries on one render, interleaved so that both
# see the same minutes of a machine whose speed drifts: each round runs A then B (then
# B then A), one thread, and reports user CPU seconds per run, the medians and B/A.
#
#   tools/bench-pair.sh A B ROUNDS -- render ARGS...
#   tools/bench-pair.sh target-old/convpipe target/release/convpipe 5 -- \
#       render scenes/fig8.toml --width 256 --height 256 --model hw -o /tmp/x.png
set -euo pipefail
a=$1 b=$2 rounds=$3
shift 3
[ "${1:-}" = "--" ] && shift
run() {
    /usr/bin/time -f %U env RAYON_NUM_THREADS=1 "$1" "${@:2}" 2>&1 >/dev/null | tail -n 1
}
ta=() tb=()
for ((i = 0; i < rounds; i++)); do
    if ((i % 2 == 0)); then
        ta+=("$(run "$a" "$@")")
        tb+=("$(run "$b" "$@")")
    else
        tb+=("$(run "$b" "$@")")
        ta+=("$(run "$a" "$@")")
    fi
done
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}'; }
ma=$(median "${ta[@]}") mb=$(median "${tb[@]}")
echo "A ${ta[*]}  median $ma s"
echo "B ${tb[*]}  median $mb s"
awk -v a="$ma" -v b="$mb" 'BEGIN {printf "B/A %.3f\n", b / a}'
