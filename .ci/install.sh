#!/usr/bin/env bash
# Everything the test suite needs on a fresh machine (Debian, as root).
set -euo pipefail
cd "$(dirname "$0")/.."
export DEBIAN_FRONTEND=noninteractive
# mdbook builds the tutorial in book/.
if ! command -v mdbook >/dev/null 2>&1; then
  cargo install mdbook --locked --quiet
fi
