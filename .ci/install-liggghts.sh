#!/bin/bash
# Install LIGGGHTS 3.8 from Debian (binary `liggghts`) for tests/external_liggghts.rs.
set -euo pipefail
if command -v liggghts >/dev/null 2>&1; then
    echo "liggghts already installed: $(command -v liggghts)"
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq liggghts >/dev/null
command -v liggghts
