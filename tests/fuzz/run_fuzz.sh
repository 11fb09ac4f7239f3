#!/bin/sh
# usage: run_fuzz.sh FUZZER SEEDS WORK RUNS
# Runs a libFuzzer target over its seed corpus, then RUNS inputs in all (seed 1: the same inputs each time), new
# inputs into WORK (emptied first); a crash leaves its input in WORK.
set -u
fuzzer=$1 seeds=$2 work=$3 runs=$4
export LSAN_OPTIONS="suppressions=$(dirname "$0")/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
rm -rf "$work" && mkdir -p "$work" || exit 1
"$fuzzer" -runs="$runs" -seed=1 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$work/" \
  "$work" "$seeds"
rc=$?
[ $rc = 0 ] || { echo "FAIL: $fuzzer found a crash (exit $rc); its input is in $work"; ls "$work" | grep -E '^(crash|leak|timeout|oom)-'; }
exit $rc
