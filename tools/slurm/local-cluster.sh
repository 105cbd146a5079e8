#!/usr/bin/env bash
# A one-node Slurm on this machine, for running `convpipe sweep` job arrays for real.
#
#   tools/slurm/local-cluster.sh start    install slurm-wlm and munge if missing (apt-get),
#                                         start munged, slurmctld and slurmd; prints
#                                         `export SLURM_CONF=...` on standard output
#   tools/slurm/local-cluster.sh install  only install the packages (CI)
#   tools/slurm/local-cluster.sh status   exit 0 when all three daemons run
#   tools/slurm/local-cluster.sh env      print the `export SLURM_CONF=...` line
#   tools/slurm/local-cluster.sh stop     cancel the cluster's jobs, stop the daemons
#                                         `start` started (by their pid files), remove the
#                                         state directory
#
# Everything (configuration, munge key and socket, spool, logs, pid files) lives under one
# directory, $CONVPIPE_SLURM_DIR (default /tmp/convpipe-slurm). Every daemon listens on
# 127.0.0.1 only: the node and the controller are `localhost` at 127.0.0.1, and
# `CommunicationParameters=NoCtldInAddrAny,NoInAddrAny` makes them bind that address instead of every
# interface. Ports: $CONVPIPE_SLURM_PORT (default 6817) for slurmctld, the next one for
# slurmd. No cgroups are needed: processes are tracked by parentage
# (proctrack/linuxproc) and tasks bound to their CPUs by affinity (task/affinity).
# No slurmdbd: accounting is off, so `sacct` does not work here.
#
# `start` is idempotent (a running cluster is reported and left alone); `stop` of a
# stopped cluster says so. Failures print one line saying what to do, and exit 1.
set -uo pipefail
PATH=$PATH:/usr/sbin:/sbin

STATE=${CONVPIPE_SLURM_DIR:-/tmp/convpipe-slurm}
PORT=${CONVPIPE_SLURM_PORT:-6817}
CONF=$STATE/slurm.conf
MARK=$STATE/.convpipe-local-cluster
MUNGE_SOCKET=$STATE/munge/munge.socket.2
PARTITION=local
NODE=localhost

say() { echo "local-cluster: $*" >&2; }
fail() {
    say "$*"
    exit 1
}

# The pid in a daemon's pid file when that process is alive and is that daemon.
live_pid() { # NAME PIDFILE
    local pid comm
    [[ -s $2 ]] || return 1
    pid=$(cat "$2" 2>/dev/null) || return 1
    [[ $pid =~ ^[0-9]+$ ]] || return 1
    comm=$(cat "/proc/$pid/comm" 2>/dev/null) || return 1
    [[ $comm == "$1"* ]] || return 1
    # A zombie has exited: its parent has not reaped it yet.
    [[ $(awk '{ print $3 }' "/proc/$pid/stat" 2>/dev/null) != Z ]] || return 1
    echo "$pid"
}

munged_pid() { live_pid munged "$STATE/munge/munged.pid"; }
slurmctld_pid() { live_pid slurmctld "$STATE/run/slurmctld.pid"; }
slurmd_pid() { live_pid slurmd "$STATE/run/slurmd.pid"; }

all_running() { munged_pid >/dev/null && slurmctld_pid >/dev/null && slurmd_pid >/dev/null; }

export_line() { echo "export SLURM_CONF=$CONF"; }

# The last line of a log, to quote in a failure.
last_log() { [[ -s $1 ]] && tail -n 1 "$1" | cut -c1-200; }

install_packages() {
    local missing=()
    command -v munged >/dev/null 2>&1 || missing+=(munge)
    command -v slurmctld >/dev/null 2>&1 && command -v slurmd >/dev/null 2>&1 &&
        command -v sbatch >/dev/null 2>&1 || missing+=(slurm-wlm)
    ((${#missing[@]} == 0)) && return 0
    [[ $(id -u) == 0 ]] || fail "${missing[*]} not installed; install them (apt-get install slurm-wlm munge) or run as root"
    command -v apt-get >/dev/null 2>&1 || fail "${missing[*]} not installed and no apt-get here; install Slurm and munge by hand"
    say "installing ${missing[*]} (apt-get)"
    # The packages' own services (munge, slurmctld, slurmd under /etc) must not start:
    # this script runs its own daemons. policy-rc.d denies starts while apt runs.
    local policy=/usr/sbin/policy-rc.d
    if [[ ! -e $policy ]]; then
        printf '#!/bin/sh\n# local-cluster.sh: no service starts during its apt-get\nexit 101\n' >"$policy" &&
            chmod +x "$policy" && trap 'rm -f "$policy"' EXIT
    fi
    if ! { DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >"$STATE/apt.log" 2>&1 ||
        { apt-get update -qq >>"$STATE/apt.log" 2>&1 &&
            DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
                "${missing[@]}" >>"$STATE/apt.log" 2>&1; }; }; then
        fail "apt-get install ${missing[*]} failed ($(last_log "$STATE/apt.log")); see $STATE/apt.log"
    fi
    rm -f "$STATE/apt.log"
    [[ $(trap -p EXIT) ]] && rm -f "$policy" && trap - EXIT
}

# This machine's CPUs and memory (MB, with a margin for the system).
node_cpus() { nproc; }
node_memory() { awk '/^MemTotal:/ { printf "%d\n", $2 / 1024 * 0.9 }' /proc/meminfo; }

write_config() {
    local user
    user=$(id -un)
    cat >"$CONF.tmp" <<EOF
# Written by tools/slurm/local-cluster.sh: a one-node cluster on 127.0.0.1.
ClusterName=convpipe-local
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE_SOCKET
SlurmUser=$user
SlurmdUser=root
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=$STATE/run/slurmctld.pid
SlurmdPidFile=$STATE/run/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/affinity
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
MpiDefault=none
MailProg=/bin/true
KillWait=5
# Tasks keep the niceness of the sbatch that submitted them (nice -n 10 sweep-array.sh).
PropagatePrioProcess=1
PlugStackConfig=$STATE/plugstack.conf
NodeName=$NODE NodeHostname=$NODE NodeAddr=127.0.0.1 CPUs=$(node_cpus) RealMemory=$(node_memory) State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    : >"$STATE/plugstack.conf"
    mv "$CONF.tmp" "$CONF"
}

start_munged() {
    munged_pid >/dev/null && return 0
    local key=$STATE/munge/munge.key
    if [[ ! -s $key ]]; then
        if command -v mungekey >/dev/null 2>&1; then
            mungekey --create --keyfile="$key" >/dev/null 2>&1
        else
            dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
        fi
        chmod 0600 "$key"
    fi
    munged --key-file="$key" --socket="$MUNGE_SOCKET" \
        --pid-file="$STATE/munge/munged.pid" --log-file="$STATE/munge/munged.log" \
        --seed-file="$STATE/munge/munged.seed" </dev/null >>"$STATE/munge/munged.log" 2>&1 ||
        fail "munged did not start ($(last_log "$STATE/munge/munged.log")); see $STATE/munge/munged.log"
    wait_for munged_pid 10 || fail "munged did not start; see $STATE/munge/munged.log"
}

start_slurmctld() {
    slurmctld_pid >/dev/null && return 0
    SLURM_CONF=$CONF slurmctld -f "$CONF" </dev/null >>"$STATE/log/slurmctld.log" 2>&1 ||
        fail "slurmctld did not start ($(last_log "$STATE/log/slurmctld.log")); see $STATE/log/slurmctld.log"
    wait_for slurmctld_pid 15 ||
        fail "slurmctld did not start ($(last_log "$STATE/log/slurmctld.log")); see $STATE/log/slurmctld.log"
}

start_slurmd() {
    slurmd_pid >/dev/null && return 0
    SLURM_CONF=$CONF slurmd -f "$CONF" -N "$NODE" </dev/null >>"$STATE/log/slurmd.log" 2>&1 ||
        fail "slurmd did not start ($(last_log "$STATE/log/slurmd.log")); see $STATE/log/slurmd.log"
    wait_for slurmd_pid 15 ||
        fail "slurmd did not start ($(last_log "$STATE/log/slurmd.log")); see $STATE/log/slurmd.log"
}

# Retry a check each 0.2 s for up to SECONDS.
wait_for() { # CHECK SECONDS
    local i
    for ((i = 0; i < $2 * 5; i++)); do
        "$1" >/dev/null 2>&1 && return 0
        sleep 0.2
    done
    return 1
}

node_idle() {
    local s
    s=$(SLURM_CONF=$CONF sinfo -h -n "$NODE" -o %T 2>/dev/null) || return 1
    [[ $s == idle* || $s == mixed* || $s == allocated* ]]
}

cmd_start() {
    if [[ -e $STATE && ! -e $MARK ]]; then
        fail "$STATE exists and is not a local-cluster state directory; remove it or set CONVPIPE_SLURM_DIR"
    fi
    if [[ -e $MARK ]] && all_running; then
        say "already running (state in $STATE)"
        export_line
        return 0
    fi
    ((${#MUNGE_SOCKET} < 100)) || fail "state directory path too long for a socket ($STATE); set CONVPIPE_SLURM_DIR to a shorter one"
    mkdir -p "$STATE" || fail "cannot create $STATE; set CONVPIPE_SLURM_DIR to a writable directory"
    chmod 0755 "$STATE"
    : >"$MARK"
    install_packages
    mkdir -p "$STATE/munge" "$STATE/ctld" "$STATE/d" "$STATE/log" "$STATE/run"
    chmod 0755 "$STATE/munge"
    [[ -e $CONF ]] || write_config
    start_munged
    start_slurmctld
    start_slurmd
    if ! wait_for node_idle 30; then
        local why
        why=$(SLURM_CONF=$CONF sinfo -h -R -o '%T %E' 2>/dev/null | head -n 1)
        fail "node $NODE not idle (${why:-no answer from slurmctld}); see $STATE/log/slurmd.log and slurmctld.log, then run stop and start"
    fi
    say "running: $(node_cpus) CPUs, partition $PARTITION, 127.0.0.1:$PORT (state in $STATE)"
    export_line
}

# Send TERM, then KILL after 10 s, to a daemon found by its pid file.
stop_daemon() { # NAME PIDFN
    local pid i
    pid=$("$2") || return 0
    kill -TERM "$pid" 2>/dev/null
    for ((i = 0; i < 50; i++)); do
        "$2" >/dev/null || return 0
        sleep 0.2
    done
    kill -KILL "$pid" 2>/dev/null
    sleep 0.2
    ! "$2" >/dev/null || fail "$1 (pid $pid) does not stop; kill it by hand, then run stop again"
}

no_jobs() { [[ -z $(SLURM_CONF=$CONF squeue -h -o %i 2>/dev/null) ]]; }
no_steps() { ! compgen -G "$STATE/d/${NODE}_*" >/dev/null; }

cmd_stop() {
    if [[ ! -e $MARK ]]; then
        [[ -e $STATE ]] && fail "$STATE is not a local-cluster state directory; leaving it alone"
        say "not running (no $STATE)"
        return 0
    fi
    if slurmctld_pid >/dev/null; then
        # Jobs first, so that no job step outlives slurmd. (`%i` names an array task
        # JOB_TASK: scancel does not know a task by its own job id.)
        local jobs
        jobs=$(SLURM_CONF=$CONF squeue -h -o %i 2>/dev/null)
        # shellcheck disable=SC2086
        [[ -z $jobs ]] || SLURM_CONF=$CONF scancel $jobs 2>/dev/null
        wait_for no_jobs 20 || say "jobs still queued after scancel: $(SLURM_CONF=$CONF squeue -h -o %i | tr '\n' ' ')"
    fi
    # Each running step has a socket in the spool directory until its slurmstepd exits.
    wait_for no_steps 20 ||
        fail "job steps still running ($(cd "$STATE/d" && echo *_*)); kill their slurmstepd processes, then run stop again"
    stop_daemon slurmd slurmd_pid
    stop_daemon slurmctld slurmctld_pid
    stop_daemon munged munged_pid
    rm -rf "$STATE"
    say "stopped; removed $STATE"
}

cmd_status() {
    if [[ -e $MARK ]] && all_running; then
        say "running (state in $STATE)"
        return 0
    fi
    say "not running"
    return 1
}

cmd_install() {
    local STATE
    STATE=$(mktemp -d) || fail "cannot create a temporary directory"
    install_packages
    rm -rf "$STATE"
}

case ${1:-} in
start) cmd_start ;;
install) cmd_install ;;
stop) cmd_stop ;;
status) cmd_status ;;
env) export_line ;;
*) fail "usage: $0 start|stop|status|env|install" ;;
esac
