#!/bin/bash
# Start a single-node Slurm with munge on localhost, by hand (no systemd, no
# cgroups), as root, as .ci/slurm/README.md describes. Idempotent:
# a cluster this script started and that still answers is left running.
# State, spool, pid and log files live in $REPOSE_SLURM_DIR (default
# /tmp/repose-slurm); the configuration is /etc/slurm/slurm.conf (the
# clients' default path), written only if absent or written by this script.
set -euo pipefail
DIR="${REPOSE_SLURM_DIR:-/tmp/repose-slurm}"
CONF=/etc/slurm/slurm.conf
MARK="# written by repose .ci/slurm/start.sh"
HOST="$(hostname -s)"
CPUS="$(nproc)"

if [ -f "$DIR/slurmctld.pid" ] && kill -0 "$(cat "$DIR/slurmctld.pid")" 2>/dev/null \
    && timeout 10 sinfo -h >/dev/null 2>&1; then
    echo "slurm already running (pid $(cat "$DIR/slurmctld.pid"))"
    exit 0
fi
mkdir -p "$DIR/state" "$DIR/spool" /etc/slurm

# ---- munge ----
[ -f /etc/munge/munge.key ] || mungekey --create
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
chmod 755 /run/munge
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged
    for _ in $(seq 50); do
        munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break
        sleep 0.1
    done
fi
munge -n | unmunge | grep -q "STATUS: *Success" || { echo "munge does not work" >&2; exit 1; }

# ---- slurm.conf ----
if [ -f "$CONF" ] && ! grep -qF "$MARK" "$CONF"; then
    echo "$CONF exists and was not written by this script; not touching it" >&2
    exit 1
fi
cat > "$CONF" <<CONF
$MARK
ClusterName=repose
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
ReturnToService=2
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/jobcomp.txt
MinJobAge=300
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=2000 State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF

# ---- daemons (each daemonises and writes its pid file) ----
slurmctld
slurmd
for _ in $(seq 100); do
    if sinfo -h -o "%T" 2>/dev/null | grep -q "idle"; then
        sinfo
        exit 0
    fi
    sleep 0.2
done
echo "slurm did not come up; logs in $DIR" >&2
tail -20 "$DIR/slurmctld.log" "$DIR/slurmd.log" >&2 || true
exit 1
