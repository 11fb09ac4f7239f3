# A private single-node Slurm cluster in a folder, for the tests (sourced by bash): munged with its own key and
# socket, slurmctld and slurmd on loopback with a generated slurm.conf. No cgroups (proctrack/linuxproc,
# task/none), no accounting, every daemon as root with its state, spool, pid and log files in the folder.
#
#   cluster_start DIR   starts it and waits until the node is idle; exports SLURM_CONF for the client commands;
#                       a watchdog stops it when the calling shell dies without cluster_stop
#   cluster_stop DIR    cancels every job, stops the daemons (SIGTERM, then SIGKILL after 10 s)

# A TCP port nothing listens on (nor has open) now.
cluster_free_port() {
  local port hex
  for _ in $(seq 100); do
    port=$((20000 + RANDOM % 40000))
    printf -v hex ':%04X ' "$port"
    grep -q "$hex" /proc/net/tcp /proc/net/tcp6 2>/dev/null || { echo "$port"; return 0; }
  done
  echo "no free port found" >&2
  return 1
}

# cluster_daemon DIR NAME ARGS...: starts a daemon (it forks itself away); if it fails, says so with its output
# and stops what was started.
cluster_daemon() {
  local dir=$1 name=$2
  shift
  "$@" </dev/null >>"$dir/log/daemons.out" 2>&1 && return 0
  echo "the test cluster's $name did not start; its output:" >&2
  tail -n 20 "$dir/log/daemons.out" "$dir/log/$name.log" >&2 2>/dev/null
  cluster_stop "$dir"
  return 1
}

cluster_start() {
  local dir=$1 node ctld_port slurmd_port
  node=$(hostname -s)
  ctld_port=$(cluster_free_port)
  slurmd_port=$(cluster_free_port)
  mkdir -p "$dir"/{state,spool,log}
  # munged refuses a key others can read, and a socket below any folder others cannot enter: a build tree under
  # /root or a mktemp -d folder is such a place, so the socket gets its own folder in /tmp ($dir/munge points at it).
  mkdir -m 700 "$dir/munge-key"
  local sock_dir
  sock_dir=$(mktemp -d /tmp/aacher-munge.XXXXXX) && chmod 755 "$sock_dir" && ln -sfn "$sock_dir" "$dir/munge" || return 1
  dd if=/dev/urandom of="$dir/munge-key/munge.key" bs=1024 count=1 status=none
  chmod 400 "$dir/munge-key/munge.key"
  cat > "$dir/slurm.conf" <<CONF
ClusterName=aacher-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$sock_dir/munge.sock
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
ReturnToService=2
KillWait=5
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$dir/slurm.conf
  echo $$ > "$dir/running"  # whose cluster it is: a watchdog left by an earlier test stops only its own
  cluster_daemon "$dir" munged --key-file="$dir/munge-key/munge.key" --socket="$sock_dir/munge.sock" \
    --pid-file="$sock_dir/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$sock_dir/munged.seed" &&
    cluster_daemon "$dir" slurmctld -f "$SLURM_CONF" && cluster_daemon "$dir" slurmd -f "$SLURM_CONF" || return 1
  # The watchdog holds none of the caller's output open (a test runner waits for those to close).
  local caller=$$
  (trap '' INT TERM; while kill -0 "$caller" 2>/dev/null; do sleep 1; done
    [ "$(cat "$dir/running" 2>/dev/null)" = "$caller" ] && cluster_stop "$dir") \
    </dev/null >/dev/null 2>&1 &
  for _ in $(seq 150); do
    [ "$(sinfo --noheader --format=%t 2>/dev/null)" = idle ] && return 0
    sleep 0.2
  done
  echo "the test cluster did not come up in 30 s; its logs:" >&2
  tail -n 20 "$dir"/log/* >&2
  return 1
}

cluster_stop() {
  local dir=$1 pids=() f pid
  [ -f "$dir/running" ] || return 0  # never started, or stopped already
  rm -f "$dir/running"
  SLURM_CONF=$dir/slurm.conf scancel --user="$(id -u)" 2>/dev/null || true
  for _ in $(seq 50); do
    [ -z "$(SLURM_CONF=$dir/slurm.conf squeue --noheader 2>/dev/null)" ] && break
    sleep 0.2
  done
  for f in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    [ -f "$f" ] && pid=$(cat "$f") && kill "$pid" 2>/dev/null && pids+=("$pid")
  done
  local alive=1
  for _ in $(seq 50); do
    alive=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.2
  done
  [ "$alive" = 0 ] || for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  [ -L "$dir/munge" ] && rm -rf "$(readlink "$dir/munge")" "$dir/munge"
  return 0
}
