#!/usr/bin/env bash
# usage: slurm_sweep.sh AACHER WORK_DIR
# `aacher sweep --slurm` on a real single-node Slurm that this test starts and stops (cluster.sh). A PointMass
# sweep (2 settings x 2 seeds, 4 short epochs) runs locally, then through Slurm (both timed), then through Slurm again
# with one task cancelled after its first epoch and the sweep submitted again, which resumes it. `aacher report`
# on each Slurm result must give the local sweep's tables. Skipped (77) without slurm-wlm and munge, or not as root.
set -euo pipefail
aacher=$1 work=$2
here=$(cd "$(dirname "$0")" && pwd)
skip() { echo "SKIPPED: $*"; exit 77; }
for c in munged slurmctld slurmd sbatch squeue scancel sinfo; do
  command -v "$c" > /dev/null || skip "'$c' not found: the Slurm tests need Debian's slurm-wlm and munge (scripts/install-deps.sh installs them)"
done
[ "$(id -u)" = 0 ] || skip "the test cluster's slurmd runs jobs as root only"

rm -rf "$work" && mkdir -p "$work"
work=$(cd "$work" && pwd)
# shellcheck source=cluster.sh
source "$here/cluster.sh"
trap 'cluster_stop "$work/cluster"' EXIT
cluster_start "$work/cluster"
fail() {
  echo "FAILED: $*"
  for f in "$work"/cluster/log/slurm*.log; do echo "== $f"; tail -n 15 "$f"; done
  exit 1
}

cat > "$work/pm.yaml" <<'EOF'
seed: 1
env: {id: PointMass, dim: 2}
agent: {id: ddpg_her, hidden: 32, layers: 2, batch_size: 64, polyak: 0.95}
train: {epochs: 4, cycles: 10, episodes_per_cycle: 2, batches_per_cycle: 100, test_episodes: 4,
        agent_threads: 1, rollout_threads: 1}
EOF
cat > "$work/sweep.yaml" <<'EOF'
name: tiny
bases: [pm.yaml]
settings:
  A2C2: {agent.id: aacher, agent.ensemble: A2C2}
  DDPG+HER: {agent.id: ddpg_her}
seeds: 2
EOF
cd "$work"
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

# Polls --status until no run is running or pending (up to $2 s); the last status is in $1.
wait_sweep() {
  local out=$1 limit=$2
  for _ in $(seq $((limit * 5))); do
    "$aacher" sweep sweep.yaml --out "$out" --status > "$out.status" || fail "--status exited $?"
    head -n 1 "$out.status" | grep -q " 0 running, .* 0 pending" && return 0
    sleep 0.2
  done
  cat "$out.status"
  fail "the Slurm sweep $out did not finish in $limit s"
}

# The job id from the submission's message.
job_of() { sed -n 's/^aacher sweep: submitted Slurm job \([0-9]*\):.*/\1/p' "$1"; }

# The report's tables without the title (the folder's name) and the wall times (they differ between any two sweeps).
tables() { sed '1d; /^## Seeds and mean wall time/,$d' "$1/summary.md"; cat "$1/summary.csv"; }

t0=$(now)
"$aacher" sweep sweep.yaml --out local --jobs 2 > local.log 2>&1 || { cat local.log; fail "the local sweep failed"; }
local_s=$(since "$t0")
"$aacher" report local --no-plots > /dev/null

# --dry-run prints the batch script and submits nothing.
"$aacher" sweep sweep.yaml --out slurm --slurm --time 10:00 --sbatch-arg=--comment=tiny --dry-run > dry.sh 2> dry.log
grep -qx '#SBATCH --array=0-3' dry.sh || fail "dry run: no '#SBATCH --array=0-3' in $(cat dry.sh)"
grep -qx '#SBATCH --time="10:00"' dry.sh && grep -qx '#SBATCH --comment="tiny"' dry.sh || fail "dry run: options missing"
bash -n dry.sh || fail "the batch script is not valid bash"
[ ! -e slurm ] && [ -z "$(squeue --noheader)" ] || fail "the dry run wrote or submitted something"

# An uninterrupted sweep through Slurm, timed from the submission to the last task's end.
t0=$(now)
"$aacher" sweep sweep.yaml --out slurm --slurm --jobs 2 > submit.log 2>&1 || { cat submit.log; fail "submission failed"; }
wait_sweep slurm 120
slurm_s=$(since "$t0")
grep -q "^tiny: 4 runs in slurm: 4 done, 0 running, 0 failed, 0 pending" slurm.status || fail "$(cat slurm.status)"
"$aacher" report slurm --no-plots > /dev/null
diff <(tables local) <(tables slurm) || fail "the Slurm sweep's report differs from the local one's"
# Submitted again, a finished sweep submits nothing.
"$aacher" sweep sweep.yaml --out slurm --slurm > again.log 2>&1
grep -q "nothing to submit" again.log || fail "a finished sweep was submitted again: $(cat again.log)"

# Task 0 cancelled after its first epoch; the others finish; the sweep submitted again resumes task 0 only.
"$aacher" sweep sweep.yaml --out cancel --slurm > submit1.log 2>&1 || { cat submit1.log; fail "submission failed"; }
job=$(job_of submit1.log)
run0=cancel/pm/A2C2/seed_1  # the slower setting: its last 3 epochs leave time to cancel it
for _ in $(seq 1500); do
  [ -f "$run0/checkpoints/latest" ] && break
  sleep 0.02
done
[ -f "$run0/checkpoints/latest" ] || fail "run 0 wrote no checkpoint in 30 s"
scancel "${job}_0"
rows=$(($(wc -l < "$run0/progress.csv") - 1))
[ "$rows" -lt 4 ] || fail "run 0 finished before it was cancelled"
echo "cancelled task ${job}_0 after $rows epochs"
for _ in $(seq 600); do
  [ -z "$(squeue --noheader)" ] && break
  sleep 0.2
done
# The epochs its last committed checkpoint holds: the kill can land after an epoch's row and before its checkpoint.
latest=$(cat "$run0/checkpoints/latest")
saved=$((10#${latest#epoch_} + 1))
"$aacher" sweep sweep.yaml --out cancel --status > cancel.status
cat cancel.status
grep -q "^tiny: 4 runs in cancel: 3 done, 0 running, 1 failed, 0 pending" cancel.status || fail "status after the cancel"
grep -q "^failed   pm/A2C2/seed_1 .*Slurm job ${job}_0 is no longer queued" cancel.status || fail "run 0's status line"
"$aacher" sweep sweep.yaml --out cancel --slurm > submit2.log 2>&1 || { cat submit2.log; fail "re-submission failed"; }
grep -q "3 already done, 0 still queued or running, 1 to resume, 0 to start" submit2.log || fail "$(cat submit2.log)"
job2=$(job_of submit2.log)
grep -q "array tasks 0," submit2.log || fail "the re-submission is not task 0 alone: $(cat submit2.log)"
wait_sweep cancel 120
grep -q "^tiny: 4 runs in cancel: 4 done" cancel.status || fail "$(cat cancel.status)"
grep -q "Slurm job ${job2}_0 on .*train --resume cancel/pm/A2C2/seed_1" "$run0/stdout.log" ||
  fail "run 0 was not resumed by job $job2: $(cat "$run0/stdout.log")"
grep -q "resuming '.*' after epoch $saved/4" "$run0/log.txt" || fail "run 0 did not continue from its checkpoint"
"$aacher" report cancel --no-plots > /dev/null
diff <(tables local) <(tables cancel) || fail "the cancelled and resumed sweep's report differs from the local one's"

echo "tiny sweep (4 PointMass runs of 4 epochs, $(nproc) cores): local --jobs 2 ${local_s} s, Slurm ${slurm_s} s"
echo "PASSED"
