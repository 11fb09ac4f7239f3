#!/bin/sh
# `aacher check-plugin` on aubo_bridge.so with an emulator on a free loopback port, found by the plugin through
# AACHER_AUBO_PORT (its `port` setting defaults to 0 = that variable).
# Usage: check_plugin.sh EMULATOR AACHER PLUGIN [TIMEOUT_S] (per descriptor; the sanitizer tree gives more)
set -u
emulator=$1 aacher=$2 plugin=$3 timeout=${4:-120}
dir=$(mktemp -d) || exit 1
# Collisions off: check-plugin's random actions may fold the arm into itself, and a protective stop would then
# (rightly) refuse the next reset; the collision path is covered by the fault tests.
. "$(dirname "$0")/emulator.sh"
start_emulator "$dir" "$emulator" --collisions off
# A generous step time budget: the checks are not about timing, and under ASan on a loaded machine a step's requests
# can take longer than its period.
AACHER_AUBO_PORT=$port "$aacher" check-plugin "$plugin" --set step_budget_s=1 --timeout "$timeout"
