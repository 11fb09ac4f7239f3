#!/usr/bin/env bash
# usage: out_of_tree.sh BUILD_DIR SOURCE_DIR WORK_DIR [AACHER_BINARY]
set -euo pipefail
build=$1 src=$2 work=$3 aacher=${4:-}
rm -rf "$work" && mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" --component sdk >/dev/null
test -f "$work/prefix/lib/cmake/AacherSDK/AacherSDKConfig.cmake"
test -f "$work/prefix/include/aacher/plugin.h"
# Configure against the installed SDK only: the project's build tree is not visible.
cmake -S "$src/plugins/pointmass" -B "$work/pm" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_LIBRARY_OUTPUT_DIRECTORY="$work/dropin" >/dev/null
cmake --build "$work/pm" >/dev/null
so="$work/dropin/pointmass.so"
test -f "$so"
exported=$(nm -D --defined-only "$so" | awk '{print $3}' | grep -v '^$' | sort | tr '\n' ' ')
[ "$exported" = "aacher_plugin_entry " ] || { echo "exports more than the entry symbol: $exported"; exit 1; }
if [ -z "$aacher" ]; then echo "aacher binary not built: host checks skipped"; exit 0; fi
listing=$(AACHER_PLUGIN_PATH="$work/dropin" "$aacher" plugins --json)
echo "$listing" | grep -q "$so" || { echo "host did not list $so"; echo "$listing"; exit 1; }
"$aacher" check-plugin "$so"
echo "out-of-tree plugin built, discovered and conformant"
