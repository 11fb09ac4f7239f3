#!/bin/sh
# `aacher train` then `aacher eval` with configs/aubo_bridge_eval.yaml on the emulator (a tiny budget: this checks
# the host-bridge-emulator path, not learning), then that every motion target the emulator logged is inside the
# configured limits with the held wrist joints at 0. Usage: eval_on_bridge.sh EMULATOR AACHER CONFIG
set -u
emulator=$1 aacher=$2 config=$3
dir=$(mktemp -d) || exit 1
. "$(dirname "$0")/emulator.sh"
start_emulator "$dir" "$emulator" --log "$dir/targets.log"
export AACHER_AUBO_PORT=$port
# A generous step time budget: this checks the path on a shared, loaded machine, not timing (test_bridge.cpp does).
budget="--set env.step_budget_s=0.5"
"$aacher" train "$config" --set run_dir="$dir/run" --set train.epochs=1 --set train.cycles=1 $budget \
  --set train.batches_per_cycle=5 --set train.test_episodes=1 || { echo "train on the bridge failed"; exit 1; }
"$aacher" eval "$config" --checkpoint "$dir/run" --set train.test_episodes=2 $budget >"$dir/eval" ||
  { echo "eval on the bridge failed"; cat "$dir/eval"; exit 1; }
cat "$dir/eval"
grep -q '^test/episodes 2$' "$dir/eval" || { echo "eval did not report 2 episodes"; exit 1; }
grep -q '^test/success_rate ' "$dir/eval" || { echo "eval reported no success rate"; exit 1; }
# 50 steps x (1 train + 1 test + 2 eval episodes) servo targets, each inside [-1.7, 1.7] and accepted (code 0).
awk '$1 == "servo" { n++; for (k = 2; k <= 5; k++) if ($k < -1.7 || $k > 1.7) bad = bad "\n" $0;
                     if ($6 != 0 || $7 != 0 || $8 != 0) bad = bad "\n" $0 }
     END { if (n < 200) { print "only " n " servo targets logged"; exit 1 }
           if (bad != "") { print "targets outside the limits or refused:" bad; exit 1 }
           print n " servo targets, all inside the limits and accepted" }' "$dir/targets.log"
