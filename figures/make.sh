#!/usr/bin/env bash
# Regenerate the committed figures of the published studies:
#   bash figures/make.sh
# Runs both replayed studies (seconds each) and copies their charts here.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
for s in spherolac100-paper inhalac251-paper; do
  ./target/release/repose run "studies/$s.toml" --out "out/$s" --quiet
  mkdir -p "figures/$s"
  cp out/"$s"/charts/*.svg "figures/$s/"
done
echo "figures written under figures/"
