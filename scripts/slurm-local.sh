#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for `photonmap farm slurm` and its CI test.
#
#   eval "$(scripts/slurm-local.sh up)"   # installs slurm-wlm and munge if missing, writes
#                                         # a slurm.conf for this host, starts munged,
#                                         # slurmctld and slurmd; prints `export SLURM_CONF=…`
#   scripts/slurm-local.sh down           # stops the daemons it started (by their pid files)
#
# Everything lives in $SLURM_LOCAL_DIR (default /tmp/photonmap-slurm): the config, the munge
# key and socket, state, spool, logs and pid files. It never touches a daemon it did not
# start: `up` refuses if its own pid files name live processes, `down` signals only the
# pids in its own pid files. Runs as root (the daemons need it); jobs run as root too.
#
# Retries: RequeueExit=137,143 requeues a task killed by SIGKILL or SIGTERM (the batch
# scripts of `photonmap farm slurm` return the renderer's status; they stop asking for a
# retry after their own limit, see the farm's --retries).
set -euo pipefail

dir=${SLURM_LOCAL_DIR:-/tmp/photonmap-slurm}
log() { echo "slurm-local: $*" >&2; }

alive() { [ -f "$1" ] && kill -0 "$(cat "$1" 2>/dev/null)" 2>/dev/null; }

up() {
    if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
        log "installing slurm-wlm and munge (apt-get)"
        export DEBIAN_FRONTEND=noninteractive
        apt-get install -y -q slurm-wlm munge >&2 || { apt-get update -q >&2 && apt-get install -y -q slurm-wlm munge >&2; }
    fi
    for p in munged slurmctld slurmd; do
        if alive "$dir/run/$p.pid"; then
            log "$p is already running from $dir (pid $(cat "$dir/run/$p.pid")): run '$0 down' first"
            exit 1
        fi
    done
    mkdir -p "$dir"/{run,log,state,spool,munge}
    chmod 700 "$dir/munge"
    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    # RealMemory in MB, 1 GiB left to the system.
    mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
    if [ ! -f "$dir/munge/munge.key" ]; then
        dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
        chmod 400 "$dir/munge/munge.key"
    fi
    cat > "$dir/slurm.conf" <<EOF
# Written by scripts/slurm-local.sh for a one-node cluster on $host.
ClusterName=photonmap
SlurmctldHost=$host
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket,cred_expire=10
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobRequeue=1
RequeueExit=137,143
MinJobAge=600
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF=$dir/slurm.conf
    munged --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
        --pid-file="$dir/run/munged.pid" --log-file="$dir/log/munged.log" \
        --seed-file="$dir/munge/munge.seed" --force
    slurmctld -f "$SLURM_CONF"
    slurmd -f "$SLURM_CONF"
    # Up when the node answers and is idle.
    for _ in $(seq 1 60); do
        if sinfo -h -o %t 2>/dev/null | grep -q idle; then
            log "one-node cluster up on $host ($cpus CPUs, $mem MB): export SLURM_CONF=$SLURM_CONF"
            echo "export SLURM_CONF=$SLURM_CONF"
            return 0
        fi
        sleep 1
    done
    log "the node did not come up; logs in $dir/log"
    sinfo >&2 || true
    tail -n 20 "$dir"/log/*.log >&2 || true
    exit 1
}

down() {
    for p in slurmd slurmctld munged; do
        local f=$dir/run/$p.pid
        if alive "$f"; then
            kill "$(cat "$f")"
            for _ in $(seq 1 30); do alive "$f" || break; sleep 0.2; done
            log "stopped $p"
        fi
        rm -f "$f"
    done
}

case ${1:-} in
    up) up ;;
    down) down ;;
    *) echo "usage: $0 up|down" >&2; exit 2 ;;
esac
