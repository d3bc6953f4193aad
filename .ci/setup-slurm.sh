#!/usr/bin/env bash
# A single-node Slurm on localhost for the batch-submission test (tests/test_study_slurm.py).
#
#   bash .ci/setup-slurm.sh      (as root; idempotent: does nothing when the node is already idle)
#
# Installs Debian's slurm-wlm and munge, writes /etc/slurm/slurm.conf for one node "localhost"
# with this machine's CPU count and memory (no cgroups: proctrack/linuxproc, task/none), starts
# munged, slurmctld and slurmd, and waits until `sinfo` shows the node idle. Exits non-zero when
# any step fails; the Slurm test then skips with the reason (it checks `sinfo` itself).
set -euo pipefail

CONF_DIR=/etc/slurm
LOG_DIR=/var/log/slurm
PARTITION=${SLURM_CI_PARTITION:-debug}
WAIT_SECONDS=${SLURM_CI_WAIT:-60}

node_idle() {
  command -v sinfo >/dev/null 2>&1 &&
    sinfo --noheader --nodes=localhost --format=%t 2>/dev/null | grep -Eq '^(idle|mix|alloc)'
}

if node_idle; then
  echo "slurm: node localhost already up"; exit 0
fi

if [ "$(id -u)" != 0 ]; then
  echo "slurm: setup needs root (apt-get, daemons)" >&2; exit 1
fi

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  echo "slurm: installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  # no init system here: the packages' own service start is expected to fail quietly
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

# ---- munge: a key shared by the daemons and the clients (the package makes one; make sure) ----
install -d -o munge -g munge -m 0700 /etc/munge /var/lib/munge /var/log/munge
install -d -o munge -g munge -m 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 0400 /etc/munge/munge.key
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  runuser -u munge -- /usr/sbin/munged
  for _ in $(seq 20); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.25; done
fi
munge -n | unmunge >/dev/null

# ---- slurm.conf: one node, this machine's real size ----
cpus=$(nproc)
mem_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)  # slurmd drains a node that reports less
install -d "$CONF_DIR" "$LOG_DIR" /var/spool/slurmctld /var/spool/slurmd
cat > "$CONF_DIR/slurm.conf" <<CONF
# written by tribodem .ci/setup-slurm.sh: single-node Slurm on localhost for tests
ClusterName=tribodem-ci
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOG_DIR/slurmctld.log
SlurmdLogFile=$LOG_DIR/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
Waittime=0
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=$PARTITION Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
# the Debian package reads /etc/slurm; older layouts read /etc/slurm-llnl
[ -d /etc/slurm-llnl ] && ln -sf "$CONF_DIR/slurm.conf" /etc/slurm-llnl/slurm.conf

running() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }
running /run/slurmctld.pid || slurmctld
running /run/slurmd.pid || slurmd -N localhost

for _ in $(seq "$WAIT_SECONDS"); do
  if node_idle; then sinfo; echo "slurm: node localhost idle"; exit 0; fi
  # a node left DOWN by an earlier start (e.g. a reboot) comes back on request
  scontrol update nodename=localhost state=resume >/dev/null 2>&1 || true
  sleep 1
done
echo "slurm: node localhost not idle after ${WAIT_SECONDS}s" >&2
sinfo >&2 || true
tail -n 20 "$LOG_DIR/slurmctld.log" "$LOG_DIR/slurmd.log" >&2 || true
exit 1
