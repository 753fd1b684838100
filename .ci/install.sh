#!/usr/bin/env bash
# Everything the test suite needs on a fresh machine (Debian, as root).
set -euo pipefail
cd "$(dirname "$0")/.."
export DEBIAN_FRONTEND=noninteractive
# mdbook builds the tutorial in book/.
if ! command -v mdbook >/dev/null 2>&1; then
  cargo install mdbook --locked --quiet
fi
# Headless Chromium: the browser test loads report.html.
if ! command -v chromium >/dev/null 2>&1; then
  apt-get update -qq
  apt-get install -y -qq chromium >/dev/null
fi
# DejaVu Sans: the chart tests measure their text in it.
if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ]; then
  apt-get update -qq
  apt-get install -y -qq fonts-dejavu-core >/dev/null
fi
# LIGGGHTS (the external-simulator test) and a single-node Slurm with munge
# (the job-array test starts the daemons itself through .ci/slurm/start.sh).
bash .ci/install-liggghts.sh
bash .ci/install-slurm.sh
# VTK's own reader for the ParaView time series test (tests/it/vtk_series.rs).
bash .ci/install-vtk.sh
