#!/bin/sh
# `aacher check-plugin` on aubo_bridge.so with an emulator on a free loopback port, found by the plugin through
# AACHER_AUBO_PORT (its `port` setting defaults to 0 = that variable). Usage: check_plugin.sh EMULATOR AACHER PLUGIN
set -u
emulator=$1 aacher=$2 plugin=$3
dir=$(mktemp -d) || exit 1
# Collisions off: check-plugin's random actions may fold the arm into itself, and a protective stop would then
# (rightly) refuse the next reset; the collision path is covered by the fault tests.
"$emulator" --port 0 --collisions off >"$dir/out" 2>"$dir/err" &
pid=$!
trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do
  grep -q '^listening on' "$dir/out" 2>/dev/null && break
  sleep 0.1
done
port=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$dir/out")
[ -n "$port" ] || { echo "the emulator did not start:"; cat "$dir/err"; exit 1; }
AACHER_AUBO_PORT=$port "$aacher" check-plugin "$plugin"
