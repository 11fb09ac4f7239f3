#!/bin/bash
# SIGTERM to `aacher eval` on the bridge mid-episode (as a Slurm cancel or a sweep sends it): the emulator logs a
# `stop` within 0.5 s (times SLACK under the sanitizers), and aacher exits with 128 + 15 on its own; a second signal
# right after the first exits at once; SIGTERM during a reset that waits for a blocked arm (move_timeout_s 30 s)
# also gets the stop and the exit within 0.5 s. Usage: sigterm_on_bridge.sh EMULATOR AACHER CONFIG [SLACK]
set -u
emulator=$1 aacher=$2 config=$3 slack=${4:-1}
dir=$(mktemp -d) || exit 1
. "$(dirname "$0")/emulator.sh"
fail() { echo "FAIL: $*"; exit 1; }
now() { date +%s.%N; }
stops() { grep -c '^stop' "$dir/targets.log"; }
start_emulator "$dir" "$emulator" --log "$dir/targets.log"
export AACHER_AUBO_PORT=$port
"$aacher" train "$config" --set run_dir="$dir/run" --set train.epochs=1 --set train.cycles=1 \
  --set train.batches_per_cycle=5 --set train.test_episodes=1 >"$dir/train" 2>&1 || { cat "$dir/train"; fail "train"; }

# start_eval KIND N [ARGS...]: starts `aacher eval` in the background (pid in $eval_pid) and waits until it has
# sent N targets of KIND (servo, move).
start_eval() {
  kind=$1 count=$2
  shift 2
  before=$(wc -l <"$dir/targets.log")
  "$aacher" eval "$config" --checkpoint "$dir/run" --set train.test_episodes=3 "$@" >"$dir/eval" 2>&1 &
  eval_pid=$!
  for _ in $(seq 600); do
    [ "$(tail -n +$((before + 1)) "$dir/targets.log" | grep -c "^$kind")" -ge "$count" ] && return 0
    sleep 0.05
  done
  cat "$dir/eval"
  fail "eval sent no $kind targets"
}

# sigterm_and_check WHAT: SIGTERM to $eval_pid, then a stop logged and exit 143 within 0.5 s (times SLACK).
sigterm_and_check() {
  n=$(stops)
  t0=$(now)
  kill -TERM $eval_pid
  t1=
  for _ in $(seq 1000); do
    if [ "$(stops)" -gt "$n" ]; then t1=$(now); break; fi
    sleep 0.005
  done
  [ -n "$t1" ] || { cat "$dir/eval"; tail -5 "$dir/targets.log"; fail "$1: no stop logged after SIGTERM"; }
  wait $eval_pid
  rc=$?
  t2=$(now)
  cat "$dir/eval"
  [ $rc = 143 ] || fail "$1: eval exited with $rc after SIGTERM, expected 143 (128 + 15)"
  awk -v a="$t0" -v b="$t1" -v s="$slack" -v w="$1" 'BEGIN { d = b - a; printf "%s: stop logged %.3f s after SIGTERM\n",
                                                  w, d; exit !(d <= 0.5 * s) }' || fail "$1: the stop came too late"
  grep -q 'stopped by SIGTERM (exit status 143)' "$dir/eval" || fail "$1: eval did not say it was stopped"
}

start_eval servo 10
sigterm_and_check "mid-episode"

# A second signal right after the first: exits at once.
start_eval servo 10
kill -TERM $eval_pid
sleep 0.02
t0=$(now)
kill -TERM $eval_pid 2>/dev/null
wait $eval_pid
rc=$?
t1=$(now)
[ $rc = 143 ] || { cat "$dir/eval"; fail "eval exited with $rc after two SIGTERMs, expected 143"; }
awk -v a="$t0" -v b="$t1" -v s="$slack" 'BEGIN { d = b - a; printf "exited %.3f s after the second SIGTERM\n", d;
                                                exit !(d <= 0.5 * s) }' || fail "the second signal did not exit at once"

# A slow reset: the arm is blocked (moveJoint accepted, the arm stays), so the move to a random start waits for
# move_timeout_s (30 s). SIGTERM there interrupts the bridge: the stop and the exit within 0.5 s, not 30.
inject_fault '{"fault": "freeze_arm"}' >/dev/null || fail "inject freeze_arm"
start_eval move 1 --set env.start=random
sleep 0.2
sigterm_and_check "slow reset"
awk -v a="$t0" -v b="$t2" -v s="$slack" 'BEGIN { d = b - a; printf "slow reset: exited %.3f s after SIGTERM\n", d;
                                                exit !(d <= 0.5 * s) }' || fail "slow reset: the exit came too late"
echo "PASS"
