#!/bin/bash
# Install Slurm (slurm-wlm 22.05) and munge from Debian for tests/slurm_array.rs.
# Post-install scripts cannot start services here: .ci/slurm/start.sh does.
set -euo pipefail
if command -v sbatch >/dev/null 2>&1 && command -v slurmctld >/dev/null 2>&1 \
    && command -v munged >/dev/null 2>&1; then
    echo "slurm already installed: $(command -v sbatch)"
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
command -v sbatch slurmctld slurmd munged
