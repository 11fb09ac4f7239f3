#!/bin/sh
# The mixed sim/hardware modes of the experiment loop (the config's `hardware:` section) with Simbody as the sim
# and the bridge on the emulator as the hardware, tiny budgets (this checks the loop, not learning), and the
# sim-to-real path of `aacher eval`. Usage: hardware_modes.sh MODE EMULATOR AACHER CONFIGS_DIR
#   each_epoch      train with hardware test episodes after each epoch: progress.csv has the hardware columns;
#                   then `aacher eval` with the same config reports the hardware episodes too
#   end             the same after the last epoch only: hardware_eval.csv
#   share           a mixed replay (share 0.25 of 4 episodes): the emulator logged exactly the hardware training
#                   steps, every servo target inside the limits and accepted
#   skip_failed     the arm reports ProtectiveStop to the first two hardware resets (share 0.25): those episodes
#                   are skipped with a warning, the run ends normally with two fewer episodes, nothing moved then
#   stop_persists   a protective stop injected during a hardware episode of epoch 2 and left on: that episode
#                   ends with a stop, the resets after it fail, and after hardware.max_failed_episodes (2) of them
#                   the run stops (exit 1) naming its last checkpoint, which is intact; after `clear`, --resume
#                   finishes it
#   mismatch        a hardware env with other spaces (T 40 against 50): a config error naming both, exit 2
#   sim_checkpoint  a checkpoint trained in Simbody is accepted by `aacher eval` on the bridge
#   transfer        (slow) a policy trained in Simbody (with physics, DDPG+HER, polyak 0.95) until it succeeds there
#                   reaches the goal through the bridge: eval success rate >= 0.6
set -u
mode=$1 emulator=$2 aacher=$3 configs=$4
dir=$(mktemp -d) || exit 1
trap 'rm -rf "$dir"' EXIT  # start_emulator replaces it with one that also stops the emulator
. "$(dirname "$0")/emulator.sh"
fail() { echo "FAIL: $*"; exit 1; }

# The value of column $2 in row $3 (1 = first data row) of CSV file $1.
csv_value() {
  awk -F, -v col="$2" -v row="$3" 'NR == 1 { for (k = 1; k <= NF; k++) if ($k == col) c = k; next }
                                    NR == row + 1 { if (c) print $c; else print "missing" }' "$1"
}
# Fails unless $1 is a number in [$2, $3].
in_range() {
  awk -v x="$1" -v lo="$2" -v hi="$3" 'BEGIN { exit !(x ~ /^-?[0-9.e+-]+$/ && x + 0 >= lo && x + 0 <= hi) }'
}
# Servo targets the emulator logged; fails on one outside [-1.7, 1.7] or refused, or when the count is not $1.
check_targets() {
  awk -v want="$1" '$1 == "servo" { n++; for (k = 2; k <= 5; k++) if ($k < -1.7 || $k > 1.7) bad = bad "\n" $0;
                                    if ($6 != 0 || $7 != 0 || $8 != 0) bad = bad "\n" $0 }
       END { if (n != want) { print "FAIL: " n " servo targets logged, expected " want; exit 1 }
             if (bad != "") { print "FAIL: targets outside the limits or refused:" bad; exit 1 }
             print n " servo targets, all inside the limits and accepted" }' "$dir/targets.log"
}

tiny="--set train.epochs=2 --set train.cycles=1 --set train.batches_per_cycle=5 --set train.test_episodes=1"
# 0.05 s control period on both sides: half the wall time of the configs' 0.1 s per hardware step. These tests check
# the loop on a shared, loaded machine: a generous step time budget (step_budget_s; its own test is in
# test_bridge.cpp) keeps a late answer from cutting an episode short and changing the counted targets.
fast="--set hardware.env.control_period=0.05 --set hardware.env.step_budget_s=0.5"

case $mode in
each_epoch)
  start_emulator "$dir" "$emulator" --period 0.05 --log "$dir/targets.log"
  export AACHER_AUBO_PORT=$port
  "$aacher" train "$configs/aubo_sim_train_bridge_eval.yaml" --run-dir "$dir/run" $tiny $fast \
    --set hardware.test_episodes=1 >"$dir/stdout" || { cat "$dir/stdout"; fail "train with hardware tests"; }
  cat "$dir/stdout"
  grep -q '^epoch 2/2 | .* | hardware/success_rate [0-9.]* | hardware/mean_Q -*[0-9.]* | hardware/reward ' "$dir/stdout" ||
    fail "the epoch line has no hardware values"
  for row in 1 2; do
    for col in hardware/success_rate hardware/mean_Q hardware/reward; do
      v=$(csv_value "$dir/run/progress.csv" $col $row)
      echo "row $row $col $v"
      in_range "$v" -1000 1 || fail "progress.csv row $row: $col is '$v'"
    done
  done
  [ "$(csv_value "$dir/run/progress.csv" hardware/train_success_rate 1)" = missing ] ||
    fail "share 0 must not add hardware/train_success_rate"
  # `aacher eval` with the same config: the sim's test episodes, then the hardware's.
  "$aacher" eval "$configs/aubo_sim_train_bridge_eval.yaml" --checkpoint "$dir/run" $fast --set train.test_episodes=1 \
    --set hardware.test_episodes=1 >"$dir/eval" || { cat "$dir/eval"; fail "eval with a hardware section"; }
  cat "$dir/eval"
  grep -q '^test/episodes 1$' "$dir/eval" && grep -q '^hardware/episodes 1$' "$dir/eval" &&
    grep -q '^hardware/success_rate ' "$dir/eval" || fail "eval did not report the hardware episodes"
  check_targets 150  # 2 epochs x 1 hardware test episode + 1 eval episode, x 50 steps; nothing else on the arm
  ;;
end)
  start_emulator "$dir" "$emulator" --period 0.05 --log "$dir/targets.log"
  export AACHER_AUBO_PORT=$port
  "$aacher" train "$configs/aubo_sim_train_bridge_eval.yaml" --run-dir "$dir/run" $tiny $fast \
    --set hardware.evaluate=end --set hardware.test_episodes=2 >"$dir/stdout" ||
    { cat "$dir/stdout"; fail "train with hardware tests at the end"; }
  cat "$dir/stdout" "$dir/run/hardware_eval.csv"
  grep -q '^hardware after epoch 2 | hardware/success_rate ' "$dir/stdout" || fail "no hardware line after training"
  grep -q 'hardware/' "$dir/run/progress.csv" && fail "evaluate: end must not add columns to progress.csv"
  [ "$(csv_value "$dir/run/hardware_eval.csv" hardware/episodes 1)" = 2 ] || fail "hardware_eval.csv: not 2 episodes"
  [ "$(csv_value "$dir/run/hardware_eval.csv" epoch 1)" = 1 ] || fail "hardware_eval.csv: not after epoch index 1"
  in_range "$(csv_value "$dir/run/hardware_eval.csv" hardware/success_rate 1)" 0 1 || fail "hardware_eval.csv: success"
  check_targets 100  # 2 test episodes x 50 steps
  ;;
share)
  start_emulator "$dir" "$emulator" --period 0.05 --log "$dir/targets.log"
  export AACHER_AUBO_PORT=$port
  # 2 epochs x 2 cycles x 1 of 4 episodes on the arm (share 0.25), no hardware tests.
  "$aacher" train "$configs/aubo_sim_to_real_finetune.yaml" --run-dir "$dir/run" --set train.epochs=2 \
    --set train.cycles=2 --set train.batches_per_cycle=5 --set train.test_episodes=1 $fast \
    --set hardware.evaluate=never >"$dir/stdout" || { cat "$dir/stdout"; fail "mixed-replay train"; }
  cat "$dir/stdout"
  [ "$(csv_value "$dir/run/progress.csv" train/episode 2)" = 16 ] || fail "train/episode after 2 epochs is not 16"
  v=$(csv_value "$dir/run/progress.csv" hardware/train_success_rate 2)
  echo "hardware/train_success_rate $v"
  in_range "$v" 0 1 || fail "hardware/train_success_rate is '$v'"
  check_targets 200  # 4 hardware training episodes x 50 steps
  ;;
skip_failed)
  start_emulator "$dir" "$emulator" --period 0.05 --log "$dir/targets.log"
  export AACHER_AUBO_PORT=$port
  inject_fault '{"fault": "result", "method": "rob1.RobotState.getSafetyModeType", "result": "ProtectiveStop", "count": 2}' ||
    fail "cannot inject the fault"
  "$aacher" train "$configs/aubo_sim_to_real_finetune.yaml" --run-dir "$dir/run" --set train.epochs=2 \
    --set train.cycles=2 --set train.batches_per_cycle=5 --set train.test_episodes=1 $fast \
    --set hardware.evaluate=never >"$dir/stdout" 2>"$dir/stderr" || { cat "$dir/stdout" "$dir/stderr"; fail "train"; }
  cat "$dir/stdout" "$dir/stderr"
  for n in 1 2; do
    grep -q "hardware training episode 1 skipped ($n of hardware.max_failed_episodes 3): env 'AuboReachFixed' instance 0: reset failed: reset: the controller is not ready for motion: safety mode ProtectiveStop (5)" "$dir/stderr" ||
      fail "no warning for skipped episode $n"
  done
  [ "$(csv_value "$dir/run/progress.csv" train/episode 2)" = 14 ] || fail "train/episode after 2 epochs is not 16 - 2"
  check_targets 100  # the 2 hardware episodes that ran, x 50 steps; none during the refused resets
  ;;
stop_persists)
  start_emulator "$dir" "$emulator" --period 0.05 --log "$dir/targets.log"
  export AACHER_AUBO_PORT=$port
  run="--set train.epochs=4 --set train.cycles=2 --set train.batches_per_cycle=5 --set train.test_episodes=1 $fast"
  "$aacher" train "$configs/aubo_sim_to_real_finetune.yaml" --run-dir "$dir/run" $run --set hardware.evaluate=never \
    --set hardware.max_failed_episodes=2 >"$dir/stdout" 2>"$dir/stderr" &
  pid=$!
  # Epoch 1's checkpoint, then the first servo target after it: a hardware episode of epoch 2 is under way.
  for _ in $(seq 600); do [ -f "$dir/run/checkpoints/latest" ] && break; sleep 0.1; done
  [ -f "$dir/run/checkpoints/latest" ] || { kill $pid; fail "no checkpoint after 60 s"; }
  before=$(grep -c '^servo' "$dir/targets.log")
  for _ in $(seq 600); do [ "$(grep -c '^servo' "$dir/targets.log")" -gt "$before" ] && break; sleep 0.1; done
  inject_fault '{"fault": "protective_stop"}' || fail "cannot inject the fault"
  sent=$(grep -c '^servo' "$dir/targets.log")
  wait $pid
  rc=$?
  cat "$dir/stdout" "$dir/stderr"
  [ $rc = 1 ] || fail "exit status $rc, expected 1"
  latest=$(cat "$dir/run/checkpoints/latest")
  grep -q "more than hardware.max_failed_episodes 2; the last, .*safety mode ProtectiveStop (5)\. The run stops here; its last checkpoint '$dir/run/checkpoints/$latest' is intact: clear the fault, then \`aacher train --resume $dir/run\`" "$dir/stderr" ||
    fail "no message naming the last checkpoint"
  rows=$(($(wc -l <"$dir/run/progress.csv") - 1))
  [ "epoch_000$((rows - 1))" = "$latest" ] || fail "progress.csv has $rows rows, the checkpoint is $latest"
  # The episode under way was stopped; nothing moved the arm after the stop.
  awk -v sent="$sent" '$1 == "servo" { n++ } $1 == "stop" && n >= sent - 1 { stopped = 1 }
                       END { exit !(stopped && n <= sent + 1) }' "$dir/targets.log" ||
    fail "no stop after the protective stop, or servo targets after it"
  inject_fault '{"fault": "clear"}' || fail "cannot clear the fault"
  # The exploring policy may still drive the arm into a stop of its own (a collision) after the resume: allow any
  # number of skipped episodes there, so only the resume itself is tested.
  "$aacher" train --resume "$dir/run" --set hardware.max_failed_episodes=1000 >"$dir/resumed" 2>&1 ||
    { cat "$dir/resumed"; fail "resume after the fault"; }
  grep -q "resuming '$dir/run' after epoch $rows/4" "$dir/resumed" ||
    { cat "$dir/resumed"; fail "not resumed from $latest"; }
  [ "$(($(wc -l <"$dir/run/progress.csv") - 1))" = 4 ] || fail "the resumed run does not have 4 rows"
  echo "stopped with checkpoint $latest intact; resumed to 4 epochs"
  ;;
mismatch)
  # The bridge env is only created (it connects at reset): no emulator needed.
  sed 's/^    max_u: 1.7$/    max_u: 1.7\n    max_steps: 40/' "$configs/aubo_sim_train_bridge_eval.yaml" >"$dir/bad.yaml"
  grep -q 'max_steps: 40' "$dir/bad.yaml" || fail "could not write the mismatched config"
  "$aacher" train "$dir/bad.yaml" --run-dir "$dir/run" $tiny >"$dir/out" 2>&1
  rc=$?
  cat "$dir/out"
  [ $rc = 2 ] || fail "exit status $rc, expected 2"
  grep -q "hardware.env 'AuboReachFixed' (aubo_bridge) does not have the spaces of env 'AuboReachFixed' (simbody_aubo): max_episode_steps (T) is 40 on hardware.env, 50 on env" "$dir/out" ||
    fail "no message naming both envs and the field"
  ;;
sim_checkpoint)
  # Simbody (tiny), then the bridge config with the same agent section: the same env id, so it is accepted.
  "$aacher" train "$configs/aubo_bridge_sim_train.yaml" --run-dir "$dir/sim" --set train.epochs=1 \
    --set train.cycles=1 --set train.batches_per_cycle=5 --set train.test_episodes=1 >/dev/null || fail "sim train"
  start_emulator "$dir" "$emulator" --log "$dir/targets.log"
  AACHER_AUBO_PORT=$port "$aacher" eval "$configs/aubo_bridge_eval.yaml" --checkpoint "$dir/sim" \
    --set train.test_episodes=1 --set env.step_budget_s=0.5 >"$dir/eval" 2>&1 ||
    { cat "$dir/eval"; fail "eval of a Simbody checkpoint on the bridge"; }
  cat "$dir/eval"
  grep -q '^test/episodes 1$' "$dir/eval" || fail "eval did not report 1 episode"
  check_targets 50
  ;;
transfer)
  # DDPG+HER with physics, polyak 0.95, 10 epochs, then one more at a time until the last epoch's policy succeeds in
  # Simbody (test success >= 0.8; at most 20 epochs): DDPG can lose a good policy for an epoch, and which epoch
  # differs between CPUs (their kernels round differently). Then 3 episodes on the emulator from home (default 0.1 s
  # period, as the Simbody env's).
  epochs=10
  "$aacher" train "$configs/aubo_reach_ddpg_her.yaml" --run-dir "$dir/sim" --set agent.polyak=0.95 \
    --set train.epochs=$epochs --threads 1 >"$dir/train" || { cat "$dir/train"; fail "sim train"; }
  while ! in_range "$(csv_value "$dir/sim/progress.csv" test/success_rate $epochs)" 0.8 1; do
    [ $epochs -lt 20 ] || { cat "$dir/train"; fail "no test success >= 0.8 in Simbody after $epochs epochs"; }
    epochs=$((epochs + 1))
    "$aacher" train --resume "$dir/sim" --set train.epochs=$epochs --threads 1 >>"$dir/train" 2>/dev/null ||
      { cat "$dir/train"; fail "sim train, epoch $epochs"; }
  done
  tail -n 3 "$dir/train"
  cat >"$dir/eval.yaml" <<EOF
seed: 1
env: {id: AuboReachFixed, plugin: aubo_bridge, host: 127.0.0.1, port: 0, start: home, max_u: 1.7, reward_type: dense,
      step_budget_s: 0.5}
agent: {id: ddpg_her, max_u: 1.7, layernorm: false}
train: {episodes_per_cycle: 1, test_episodes: 3}
EOF
  start_emulator "$dir" "$emulator" --log "$dir/targets.log"
  AACHER_AUBO_PORT=$port "$aacher" eval "$dir/eval.yaml" --checkpoint "$dir/sim" >"$dir/eval" 2>&1 ||
    { cat "$dir/eval"; fail "eval on the bridge"; }
  cat "$dir/eval"
  v=$(sed -n 's/^test\/success_rate //p' "$dir/eval")
  in_range "$v" 0.6 1 || fail "success rate on the bridge $v < 0.6"
  check_targets 150
  ;;
*)
  fail "unknown mode '$mode'"
  ;;
esac
