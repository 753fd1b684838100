#!/bin/bash
# Stop the daemons .ci/slurm/start.sh started, by the pids in their pid files.
set -uo pipefail
DIR="${REPOSE_SLURM_DIR:-/tmp/repose-slurm}"
for d in slurmd slurmctld; do
    f="$DIR/$d.pid"
    if [ -f "$f" ]; then
        kill "$(cat "$f")" 2>/dev/null && echo "stopped $d"
    fi
done
# munged's pid file (Debian's default path); it takes a few seconds to exit.
if [ -f /run/munge/munged.pid ]; then
    pid="$(cat /run/munge/munged.pid)"
    kill "$pid" 2>/dev/null && echo "stopping munged"
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
fi
exit 0
