#!/usr/bin/env bash
# usage: train_and_check.sh AACHER CONFIG MIN_SUCCESS RUN_DIR [--set k=v]...
# Trains, then requires test/success_rate >= MIN_SUCCESS in the last row of progress.csv.
set -euo pipefail
aacher=$1 config=$2 min=$3 dir=$4
shift 4
rm -rf "$dir"
"$aacher" train "$config" --run-dir "$dir" "$@"
csv="$dir/progress.csv"
col=$(head -1 "$csv" | tr ',' '\n' | grep -nx 'test/success_rate' | cut -d: -f1)
last=$(tail -1 "$csv" | cut -d, -f"$col")
echo "final test/success_rate = $last (need >= $min)"
awk -v s="$last" -v m="$min" 'BEGIN { exit !(s >= m) }'
