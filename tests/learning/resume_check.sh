#!/usr/bin/env bash
# usage: resume_check.sh AACHER CONFIG WORK_DIR [--set k=v]...
# Runs CONFIG once uninterrupted; runs it again, SIGKILLs it during its third epoch, resumes it; the two
# progress.csv files must agree on every column but the timing ones (time/*, *_per_s).
set -euo pipefail
aacher=$1 config=$2 work=$3
shift 3
rm -rf "$work" && mkdir -p "$work"
"$aacher" train "$config" "$@" --run-dir "$work/full" > "$work/full.log" 2>&1

"$aacher" train "$config" "$@" --run-dir "$work/killed" > "$work/killed.log" 2>&1 &
pid=$!
csv="$work/killed/progress.csv"
for _ in $(seq 1 6000); do  # up to 60 s for two epochs
  [ -f "$csv" ] && [ "$(wc -l < "$csv")" -ge 3 ] && break
  sleep 0.01
done
sleep 0.05  # into the third epoch
kill -9 "$pid" 2>/dev/null || { echo "the run ended before it could be killed"; exit 1; }
wait "$pid" 2>/dev/null || true
rows=$(($(wc -l < "$csv") - 1))
echo "killed after $rows complete epochs (checkpoint $(cat "$work/killed/checkpoints/latest"))"
"$aacher" train --resume "$work/killed" >> "$work/killed.log" 2>&1

strip() {  # drop the timing columns
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) keep[i] = ($i !~ /^time\// && $i !~ /_per_s$/) }
           { line = ""; for (i = 1; i <= NF; i++) if (keep[i]) line = line $i ","; print line }' "$1"
}
if diff <(strip "$work/full/progress.csv") <(strip "$csv") > "$work/diff.txt"; then
  echo "resumed run matches the uninterrupted one ($(($(wc -l < "$csv") - 1)) epochs)"
else
  echo "resumed run differs from the uninterrupted one:"; cat "$work/diff.txt"; exit 1
fi
