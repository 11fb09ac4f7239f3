#!/usr/bin/env bash
# usage: progress_line.sh AACHER WORK_DIR
# `aacher train` with stdout on a terminal (a pty made by util-linux's `script`) redraws one progress line in place
# within each epoch (cycle k/n, episodes, updates/s, ETA of the epoch and of the run); with stdout in a file it
# prints one line per epoch and nothing else.
set -euo pipefail
aacher=$1 work=$2
command -v script > /dev/null || { echo "SKIPPED: util-linux's 'script' (Debian's bsdutils) is not installed"; exit 77; }
rm -rf "$work" && mkdir -p "$work"
cat > "$work/pm.yaml" <<'YAML'
seed: 1
env: {id: PointMass, dim: 2}
agent: {id: ddpg_her, hidden: 32, layers: 2, batch_size: 64}
train: {epochs: 2, cycles: 5, episodes_per_cycle: 2, batches_per_cycle: 10, test_episodes: 4}
YAML
fail() { echo "FAILED: $*"; exit 1; }

"$aacher" train "$work/pm.yaml" --run-dir "$work/file" > "$work/file.out" 2> "$work/file.err"
[ "$(wc -l < "$work/file.out")" = 2 ] || fail "a log file got other lines than one per epoch: $(cat -A "$work/file.out")"
grep -q '^epoch 1/2 | test/success_rate' "$work/file.out" && grep -q '^epoch 2/2 | test/success_rate' "$work/file.out" ||
  fail "the epoch lines are missing: $(cat "$work/file.out")"
! grep -q $'[\r\033]' "$work/file.out" || fail "a log file got terminal control characters: $(cat -A "$work/file.out")"

# `script` gives the run a pty for stdout; its own stdout (a file here) gets a copy of what the terminal showed.
script -qec "'$aacher' train '$work/pm.yaml' --run-dir '$work/tty' 2> '$work/tty.err'" /dev/null > "$work/tty.out" ||
  fail "train on a pty failed: $(cat "$work/tty.err")"
lines=$(tr '\r' '\n' < "$work/tty.out" | sed 's/\x1b\[K//g')
grep -q $'\r\033\[K' "$work/tty.out" || fail "no line redrawn in place: $(cat -A "$work/tty.out")"
for want in 'epoch 1/2 | cycle 1/5 | episodes 0 | ? updates/s | ETA epoch ?, run ?' \
            'epoch 1/2 | cycle 3/5 | episodes 4 | [0-9.]* updates/s | ETA epoch [0-9]*s, run [0-9]*s' \
            'epoch 2/2 | cycle 1/5 | episodes 10 | ? updates/s | ETA epoch [0-9]*s, run [0-9]*s' \
            'epoch 2/2 | test batch 1/[0-9] | episodes 20 | [0-9.]* updates/s | ETA epoch [0-9]*s, run [0-9]*s'; do
  grep -qx -- "$want" <<< "$lines" || fail "no progress line '$want' in: $lines"
done
[ "$(grep -c '^epoch [12]/2 | test/success_rate' <<< "$lines")" = 2 ] || fail "not one line per epoch: $lines"
echo "PASSED"
