# Sourced by the bridge test scripts: start_emulator DIR EMULATOR [ARGS...] starts the emulator on a free loopback
# port (its stdout in DIR/out, stderr in DIR/err), kills it and removes DIR on exit, and sets `port`.
start_emulator() {
  _dir=$1 _emulator=$2
  shift 2
  "$_emulator" --port 0 "$@" >"$_dir/out" 2>"$_dir/err" &
  _pid=$!
  trap 'kill $_pid 2>/dev/null; wait $_pid 2>/dev/null; rm -rf "$_dir"' EXIT
  for _ in $(seq 100); do
    grep -q '^listening on' "$_dir/out" 2>/dev/null && break
    sleep 0.1
  done
  port=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$_dir/out")
  [ -n "$port" ] || { echo "the emulator did not start:"; cat "$_dir/err"; exit 1; }
}
# inject_fault PARAMS: sends emulator.injectFault with PARAMS (a JSON object) to the emulator started above, on a
# connection of its own (bash's /dev/tcp), and prints the answer.
inject_fault() {
  bash -c 'exec 3<>"/dev/tcp/127.0.0.1/$0" || exit 1
           printf "%s\n" "{\"jsonrpc\": \"2.0\", \"id\": 1, \"method\": \"emulator.injectFault\", \"params\": $1}" >&3
           read -r answer <&3 && echo "$answer"' "$port" "$1"
}
