#!/usr/bin/env bash
# Starts a one-node Slurm cluster on this machine, as root, so that `stance slurm` and
# tests/slurm.rs can submit real job arrays. Idempotent: a cluster that already answers is left
# alone. Installs slurm-wlm and munge with apt-get when they are missing (Debian/Ubuntu).
#
# The node is this machine ($(hostname)) with all its cores; one default partition `debug`.
# Fails loudly when Slurm cannot be started: CI must not be a place where the Slurm test skips.
set -euo pipefail

log() { echo "slurm-local: $*" >&2; }

if [ "$(id -u)" != 0 ]; then
    log "must run as root (it installs packages and starts slurmctld, slurmd and munged)"
    exit 1
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    log "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y slurm-wlm munge >/dev/null 2>&1 || {
        apt-get update >/dev/null && apt-get install -y slurm-wlm munge >/dev/null
    }
fi

# Already running and answering: nothing to do.
if sinfo -h >/dev/null 2>&1 && [ -n "$(sinfo -h -o %T 2>/dev/null | grep -E 'idle|mix|alloc')" ]; then
    log "a cluster is already up: $(sinfo -h -o '%P %D %T' | head -1)"
    exit 0
fi

host=$(hostname)
cpus=$(nproc)
# RealMemory in MB, a little under what the machine has so slurmd never marks it invalid.
mem=$(awk '/MemTotal/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)

# munge: one key shared by the (single) node and the controller.
mkdir -p /etc/munge /var/log/munge /var/lib/munge /run/munge
if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown -R munge:munge /etc/munge /var/log/munge /var/lib/munge /run/munge 2>/dev/null || true
chmod 0700 /etc/munge
chmod 0400 /etc/munge/munge.key
if ! pgrep -x munged >/dev/null; then
    if ! su -s /bin/sh munge -c munged 2>/dev/null; then
        munged --force
    fi
fi

conf_dir=/etc/slurm
mkdir -p "$conf_dir" /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
# What was tried on this machine and works (issue 14): proctrack/linuxproc and task/none need
# no cgroups, which containers often lack; cons_tres lets array tasks share the node's cores.
cat >"$conf_dir/slurm.conf" <<EOF
# Written by tools/slurm-local.sh: a one-node cluster for testing stance slurm.
ClusterName=stance-local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
# Schedule as soon as a job ends: a study's stages are chained, so each hand-over counts.
SchedulerParameters=sched_min_interval=0
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
# Keep finished jobs visible to scontrol for 10 minutes (tests read their final state).
MinJobAge=600
# Array tasks whose dependency failed are cancelled instead of pending forever.
DependencyParameters=kill_invalid_depend
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
# Array tasks may share a core (up to 4 per core): on a real cluster a stage's tasks run on
# several nodes at once; on this one node they would otherwise queue in waves of nproc.
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE:4
EOF

pgrep -x slurmctld >/dev/null || slurmctld
pgrep -x slurmd >/dev/null || slurmd

for _ in $(seq 1 30); do
    if sinfo -h -o %T 2>/dev/null | grep -qE 'idle|mix|alloc'; then
        log "up: $(sinfo -h -o 'partition %P, %D node(s), %T, %c cpus')"
        exit 0
    fi
    # A node that came back after a restart may be down; bring it back.
    scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
    sleep 1
done
log "Slurm did not come up; last lines of its logs:"
tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
exit 1
