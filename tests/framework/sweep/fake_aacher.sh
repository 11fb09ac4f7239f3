#!/bin/bash
# A stand-in for `aacher train` in the sweep tests: it takes the same arguments, writes a run folder the way the
# real loop does (config.yaml, progress.csv one row per epoch, checkpoints/latest after each epoch) and can be told
# to fail (--set fake.fail=1), to hang after its first epoch (seed $FAKE_HANG_SEED while $FAKE_HANG_FILE exists)
# or to ignore SIGINT ($FAKE_IGNORE_INT set).
# Every start and end is appended to $FAKE_LOG: "start|resume DIR PID TIME" and "end DIR PID TIME".
set -eu
[ -z "${FAKE_IGNORE_INT:-}" ] || trap '' INT  # a run that ignores SIGINT: the sweep must escalate
[ "${1:-}" = train ] || { echo "fake aacher: expected 'train', got '${1:-}'" >&2; exit 64; }
shift
echo "fake aacher args: $*"
dir= resume=0 epochs=3 fail=0 seed=0 agent=fake ensemble=
while [ $# -gt 0 ]; do
  case "$1" in
    --set)
      shift
      case "$1" in
        train.epochs=*) epochs=${1#*=} ;;
        fake.fail=*) fail=${1#*=} ;;
        seed=*) seed=${1#*=} ;;
        agent.id=*) agent=${1#*=} ;;
        agent.ensemble=*) ensemble=${1#*=} ;;
      esac ;;
    --run-dir) shift; dir=$1 ;;
    --resume) shift; dir=$1; resume=1 ;;
    -*) echo "fake aacher: unknown option $1" >&2; exit 64 ;;
    *) ;;  # the base config
  esac
  shift
done
[ -n "$dir" ] || { echo "fake aacher: no run folder" >&2; exit 64; }
now() { date +%s.%N; }
start=0
if [ "$resume" = 1 ]; then
  # What the run was started with lives in its config.yaml, as for the real binary.
  epochs=$(sed -n 's/^  epochs: //p' "$dir/config.yaml")
  fail=$(sed -n 's/^  fail: //p' "$dir/config.yaml")
  seed=$(sed -n 's/^seed: //p' "$dir/config.yaml")
  last=$(cat "$dir/checkpoints/latest")
  start=$((10#${last#epoch_} + 1))
  head -n $((start + 1)) "$dir/progress.csv" > "$dir/progress.tmp" && mv "$dir/progress.tmp" "$dir/progress.csv"
  echo "resume $dir $$ $(now)" >> "$FAKE_LOG"
else
  mkdir -p "$dir/checkpoints"
  printf 'seed: %s\nrun_dir: %s\nenv:\n  id: FakeEnv\nagent:\n  id: %s\n  ensemble: %s\n' \
    "$seed" "$dir" "$agent" "$ensemble" > "$dir/config.yaml"
  printf 'train:\n  epochs: %s\nfake:\n  fail: %s\n' "$epochs" "$fail" >> "$dir/config.yaml"
  echo "epoch,test/success_rate,test/mean_Q,test/reward,time/total_s" > "$dir/progress.csv"
  rm -f "$dir/checkpoints/latest"
  echo "start $dir $$ $(now)" >> "$FAKE_LOG"
fi
if [ "$fail" = 1 ]; then
  echo "fake aacher: told to fail" >&2
  exit 3
fi
for ((e = start; e < epochs; ++e)); do
  sleep "${FAKE_SLEEP:-0.05}"
  echo "$e,0.$seed$e,-$e.5,-$seed,$e" >> "$dir/progress.csv"
  # Atomically, as the real loop commits it: a test that sees `latest` must never read it half-written.
  printf 'epoch_%04d\n' "$e" > "$dir/checkpoints/latest.tmp" && mv "$dir/checkpoints/latest.tmp" "$dir/checkpoints/latest"
  if [ "$seed" = "${FAKE_HANG_SEED:-}" ] && [ -e "${FAKE_HANG_FILE:-/nonexistent}" ]; then
    exec sleep 1000  # one process that dies of the signal (a bash loop may survive a SIGINT between commands)
  fi
done
echo "end $dir $$ $(now)" >> "$FAKE_LOG"
