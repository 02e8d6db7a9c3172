#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for tests and trying out array jobs
# (docs/cluster.md). Debian 12's slurm-wlm and munge, on localhost, as root, no systemd:
# the script starts munged, slurmctld and slurmd itself, with their configuration, state,
# spool, sockets and logs in one temporary folder.
#
#   scripts/slurm-local.sh start    start what is not running (idempotent); prints
#                                   `export SLURM_CONF=...` on stdout for the clients
#   scripts/slurm-local.sh status   each daemon and the node; exit 0 up, 3 down, 1 partly up
#   scripts/slurm-local.sh stop     cancel its jobs, stop the daemons it started, and
#                                   remove the folder (idempotent)
#   scripts/slurm-local.sh env      prints `export SLURM_CONF=...`
#
# Environment: STEPOVER_SLURM_DIR (default ${TMPDIR:-/tmp}/stepover-slurm) the folder;
# STEPOVER_SLURM_PORT slurmctld's port, slurmd uses the next one (default: the first free
# pair from 16817), so that several such clusters can run side by side.
# Install the packages with `apt-get install -y --no-install-recommends slurm-wlm munge`.
set -euo pipefail

cmd=${1:-}
dir=${STEPOVER_SLURM_DIR:-${TMPDIR:-/tmp}/stepover-slurm}
conf=$dir/etc/slurm.conf
socket=$dir/munge/munge.socket
node=$(hostname -s)

log() { echo "slurm-local: $*" >&2; }
die() { log "$*"; exit 2; }

usage() {
  echo "usage: $0 start|stop|status|env" >&2
  exit 2
}

# PID runs (a zombie, dead but not yet reaped by its parent, does not).
alive() {
  local stat rest
  read -r stat 2>/dev/null <"/proc/$1/stat" || return 1
  rest=${stat##*) }  # the fields after "pid (comm) ": state ppid ...
  [ "${rest%% *}" != Z ]
}

# The pid in the file when that process is alive and runs the expected program.
live_pid() {  # FILE PROGRAM
  local pid comm
  [ -f "$1" ] || return 1
  read -r pid 2>/dev/null <"$1" || return 1
  [[ $pid =~ ^[0-9]+$ ]] || return 1
  read -r comm 2>/dev/null <"/proc/$pid/comm" || return 1
  [ "$comm" = "$2" ] && alive "$pid" || return 1
  echo "$pid"
}

conf_port() { sed -n 's/^SlurmctldPort=//p' "$conf"; }

munged_pid() { live_pid "$dir/munge/munged.pid" munged; }
slurmctld_pid() { live_pid "$dir/run/slurmctld.pid" slurmctld; }
slurmd_pid() { live_pid "$dir/run/slurmd.pid" slurmd; }

# Job step daemons launched by our slurmd (they outlive it): their environment
# carries our SLURM_CONF.
our_stepds() {
  local p comm
  for p in /proc/[0-9]*; do
    comm=
    read -r comm 2>/dev/null <"$p/comm" || continue
    [ "$comm" = slurmstepd ] || continue
    tr '\0' '\n' <"$p/environ" 2>/dev/null | grep -qx "SLURM_CONF=$conf" && echo "${p#/proc/}"
  done
  return 0
}

# Every process below PID (children, their children, ...).
descendants() {
  local p stat rest ppid
  for p in /proc/[0-9]*; do
    read -r stat 2>/dev/null <"$p/stat" || continue
    rest=${stat##*) }
    ppid=${rest#* }
    ppid=${ppid%% *}
    if [ "$ppid" = "$1" ]; then
      echo "${p#/proc/}"
      descendants "${p#/proc/}"
    fi
  done
}

check_prerequisites() {
  [ "$(id -u)" -eq 0 ] || die "must run as root (the daemons run as root here; try: sudo $0 $cmd)"
  local missing=()
  for b in munged mungekey slurmctld slurmd sbatch; do
    command -v "$b" >/dev/null || missing+=("$b")
  done
  [ ${#missing[@]} -eq 0 ] ||
    die "${missing[*]} not found; install with: apt-get install -y --no-install-recommends slurm-wlm munge"
}

# Something listens on 127.0.0.1:PORT.
port_busy() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

write_config() {
  local hw port=${STEPOVER_SLURM_PORT:-}
  if [ -z "$port" ]; then
    port=16817
    while port_busy "$port" || port_busy $((port + 1)); do
      port=$((port + 2))
      [ "$port" -lt 16917 ] || die "no free port pair in 16817-16916; set STEPOVER_SLURM_PORT"
    done
  fi
  # The node as slurmd sees it (CPUs, sockets, cores, threads, memory).
  hw=$(slurmd -C | head -n 1 | sed 's/^NodeName=[^ ]* //')
  cat >"$conf" <<EOF
# Written by scripts/slurm-local.sh: a one-node cluster on localhost.
ClusterName=stepover-local
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=$dir/etc/plugstack.conf
# No cgroups, no task binding: this works in containers and VMs without systemd.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
KillWait=5
# sbatch --wait polls every 2 s only when MinJobAge < 8 (else 2, 8, then 32 s).
MinJobAge=5
InactiveLimit=0
MailProg=/bin/true
NodeName=$node NodeAddr=127.0.0.1 $hw State=UNKNOWN
# Jobs that ask (sbatch --oversubscribe) may share a CPU, up to 4 per CPU.
PartitionName=local Nodes=$node Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES:4
EOF
  # Slurm 22.05 reads cgroup.conf beside slurm.conf even without cgroup plugins; v1
  # with nothing constrained is the one that starts here (there is no "disabled").
  cat >"$dir/etc/cgroup.conf" <<EOF
CgroupPlugin=cgroup/v1
ConstrainCores=no
ConstrainDevices=no
ConstrainRAMSpace=no
ConstrainSwapSpace=no
EOF
  : >"$dir/etc/plugstack.conf"
}

start_munged() {
  munged_pid >/dev/null && return 0
  rm -f "$socket" "$socket.lock" "$dir/munge/munged.pid"
  [ -f "$dir/munge/munge.key" ] || mungekey --create --keyfile="$dir/munge/munge.key"
  chmod 600 "$dir/munge/munge.key"
  munged --key-file="$dir/munge/munge.key" --socket="$socket" --pid-file="$dir/munge/munged.pid" \
    --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munged.seed" ||
    { tail -n 20 "$dir/log/munged.log" >&2 || true; die "munged did not start"; }
  log "munged started (pid $(munged_pid || echo '?'))"
}

wait_for() {  # SECONDS DESCRIPTION COMMAND...
  local deadline=$((SECONDS + $1)) what=$2
  shift 2
  until "$@" >/dev/null 2>&1; do
    if [ $SECONDS -ge $deadline ]; then
      log "timed out waiting for $what (\`$0 stop\` cleans up); the logs:"
      tail -n 20 "$dir"/log/*.log >&2 || true
      exit 1
    fi
    sleep 0.2
  done
}

node_ready() {
  local state
  state=$(sinfo -h -n "$node" -o %T 2>/dev/null) || return 1
  [[ $state =~ ^(idle|mixed|allocated|completing)$ ]]  # "idle*": not responding
}

start() {
  check_prerequisites
  if munged_pid >/dev/null && slurmctld_pid >/dev/null && slurmd_pid >/dev/null; then
    log "already running in $dir"
    echo "export SLURM_CONF=$conf"
    return 0
  fi
  local t0=$SECONDS
  # Unix socket paths must stay under 108 bytes; the longest is a job step's in the spool.
  local longest="$dir/spool/${node}_4294967295.4294967295"
  [ ${#longest} -lt 108 ] || die "STEPOVER_SLURM_DIR is too long for Unix socket paths: $dir"
  mkdir -p "$dir"
  chmod 755 "$dir"
  mkdir -p "$dir"/{etc,munge,state,spool,run,log}
  chmod 755 "$dir/munge"  # munged: the socket folder must be searchable by all
  export SLURM_CONF=$conf
  # The configuration is rewritten only while no Slurm daemon reads it.
  slurmctld_pid >/dev/null || slurmd_pid >/dev/null || write_config
  start_munged
  if ! slurmctld_pid >/dev/null; then
    # -c: a fresh cluster, no jobs recovered from an earlier run.
    slurmctld -c -f "$conf" || die "slurmctld did not start; see $dir/log/slurmctld.log"
    wait_for 30 "slurmctld" scontrol ping
    log "slurmctld started (pid $(slurmctld_pid || echo '?'), port $(conf_port))"
  fi
  if ! slurmd_pid >/dev/null; then
    slurmd -f "$conf" -N "$node" || die "slurmd did not start; see $dir/log/slurmd.log"
    log "slurmd started (port $(($(conf_port) + 1)))"
  fi
  wait_for 30 "node $node to be ready" node_ready
  log "node $node up in $((SECONDS - t0)) s; clients need: export SLURM_CONF=$conf"
  echo "export SLURM_CONF=$conf"
}

# SIGTERM to each NAME=PID, then wait for all (SIGKILL after 10 s).
stop_pids() {
  local np i left
  for np in "$@"; do kill -TERM "${np#*=}" 2>/dev/null || true; done
  for i in $(seq 100); do
    left=()
    for np in "$@"; do
      if alive "${np#*=}"; then left+=("$np"); else log "${np%=*} stopped"; fi
    done
    [ ${#left[@]} -gt 0 ] || return 0
    set -- "${left[@]}"
    [ "$i" -lt 100 ] && sleep 0.1
  done
  for np in "$@"; do
    log "${np%=*} (pid ${np#*=}) did not stop in 10 s; killing it"
    kill -KILL "${np#*=}" 2>/dev/null || true
  done
}

stop() {
  export SLURM_CONF=$conf
  local pid jobs i
  if slurmctld_pid >/dev/null; then
    jobs=$(squeue -h -o %A 2>/dev/null | sort -u | tr '\n' ' ') || jobs=""
    if [ -n "${jobs// /}" ]; then
      log "cancelling jobs $jobs"
      # shellcheck disable=SC2086
      scancel $jobs 2>/dev/null || true
      for i in $(seq 50); do
        [ -z "$(squeue -h -o %A 2>/dev/null || true)" ] && break
        sleep 0.2
      done
    fi
  fi
  local daemons=()
  pid=$(slurmd_pid) && daemons+=("slurmd=$pid")
  pid=$(slurmctld_pid) && daemons+=("slurmctld=$pid")
  [ ${#daemons[@]} -eq 0 ] || stop_pids "${daemons[@]}"
  # Left only when slurmd died before it could end them: kill each with its job's processes.
  for pid in $(our_stepds); do
    log "killing job step daemon $pid and its processes"
    # shellcheck disable=SC2046
    kill -KILL "$pid" $(descendants "$pid") 2>/dev/null || true
  done
  # munged last: slurmctld and slurmd authenticate through it while they shut down.
  pid=$(munged_pid) && stop_pids "munged=$pid"
  # Only the folder this script made (it holds the configuration it wrote).
  if [ -f "$conf" ] && grep -q '^# Written by scripts/slurm-local.sh' "$conf"; then
    rm -rf "$dir"
  fi
  log "stopped"
}

status() {
  export SLURM_CONF=$conf
  local up=0 pid name
  for name in munged slurmctld slurmd; do
    if pid=$("${name}_pid"); then
      echo "$name: running (pid $pid)"
      up=$((up + 1))
    else
      echo "$name: not running"
    fi
  done
  if [ $up -eq 3 ]; then
    echo "node $node: $(sinfo -h -n "$node" -o %T 2>/dev/null || echo unknown)"
    echo "export SLURM_CONF=$conf"
    return 0
  fi
  [ $up -eq 0 ] && return 3
  return 1
}

case "$cmd" in
  start) start ;;
  stop) stop ;;
  status) status ;;
  env) echo "export SLURM_CONF=$conf" ;;
  *) usage ;;
esac
