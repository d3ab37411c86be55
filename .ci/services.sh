#!/usr/bin/env bash
# A one-node Slurm (munged, slurmctld, slurmd on localhost) and a PostgreSQL server with a throw-away
# database, for .ci/cluster.sh and for trying docs/cluster.md by hand:
#   bash .ci/services.sh start     # prints the storage URL and the partition
#   bash .ci/services.sh stop
# Needs root (CI and the sessions' VMs are). Installs slurm-wlm (Debian) if it is missing.
set -euo pipefail

PARTITION=ci
DB=impc_ci
STATE=/var/tmp/impc-ci-slurm

start() {
    if ! command -v slurmctld >/dev/null || ! command -v sbatch >/dev/null; then
        echo "services: installing slurm-wlm (about a minute)"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm >/dev/null
    fi
    if ! command -v pg_ctlcluster >/dev/null; then
        echo "services: installing postgresql"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null
    fi
    mkdir -p "$STATE"/{spool,ctld,log} /run/munge /etc/slurm
    chown munge:munge /run/munge
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
        chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
    fi
    pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged
    local cpus mem
    cpus=$(( 2 * $(nproc) ))  # twice the cores (config_overrides): three array tasks run at once on a 2-core VM
    mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))
    cat > /etc/slurm/slurm.conf <<EOF
ClusterName=impcci
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmdSpoolDir=$STATE/spool
StateSaveLocation=$STATE/ctld
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
SlurmdParameters=config_overrides
NodeName=localhost CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=$PARTITION Nodes=localhost Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
    pgrep -x slurmctld >/dev/null || slurmctld -c -i
    pgrep -x slurmd >/dev/null || slurmd -N localhost
    for _ in $(seq 1 60); do
        if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then break; fi
        sleep 0.5
    done
    scontrol update nodename=localhost state=resume >/dev/null 2>&1 || true
    sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)' \
        || { echo "services: slurm did not come up; see $STATE/log/" >&2; exit 1; }
    sinfo -h -o "%P %T %c" | sed 's/^/services: slurm partition, state, cpus: /'
    pg_ctlcluster 15 main start 2>/dev/null || pg_ctlcluster 15 main status >/dev/null
    for _ in $(seq 1 40); do runuser -u postgres -- pg_isready -q && break; sleep 0.25; done
    runuser -u postgres -- psql -q -c "DROP DATABASE IF EXISTS $DB" >/dev/null
    runuser -u postgres -- psql -q -c "DO \$\$BEGIN IF NOT EXISTS (SELECT FROM pg_roles WHERE rolname='impc')
        THEN CREATE ROLE impc LOGIN PASSWORD 'impc'; END IF; END\$\$" >/dev/null
    runuser -u postgres -- psql -q -c "CREATE DATABASE $DB OWNER impc" >/dev/null
    echo "services: storage postgresql://impc:impc@localhost/$DB"
}

stop() {
    scancel --user="$(id -un)" 2>/dev/null || true
    pkill -x slurmd 2>/dev/null || true
    pkill -x slurmctld 2>/dev/null || true
    for _ in $(seq 1 40); do  # gone before a next start looks for them
        pgrep -x slurmd >/dev/null || pgrep -x slurmctld >/dev/null || break
        sleep 0.25
    done
    runuser -u postgres -- psql -q -c "DROP DATABASE IF EXISTS $DB" >/dev/null 2>&1 || true
    pg_ctlcluster 15 main stop 2>/dev/null || true
    pkill -x munged 2>/dev/null || true
    rm -rf "$STATE"
    echo "services: stopped"
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
