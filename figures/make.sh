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
# The calibration's learning curve on the published tables: one-shot
# D-optimal designs against adaptive refinement (seconds). The model is the
# union of the terms the full tables' selected fits of the two targets keep.
SPHERO="mu_r + mu_s + e + log_y + d_um + mu_r:mu_s + mu_r:e + mu_s:e + mu_r^2 + mu_s^2 + e^2"
INHA="mu_r + mu_s + e + log_y + d_um + c_j_per_m3 + mu_s:log_y + log_y:c_j_per_m3 + mu_r:mu_s + mu_r:e + mu_s:e + d_um:c_j_per_m3 + mu_r^2 + mu_s^2 + e^2 + log_y^2 + c_j_per_m3^2"
./target/release/repose learning-curve studies/spherolac100-paper.toml --terms "$SPHERO" \
  --start 14 --out figures/learning_curve_spherolac100_lab
./target/release/repose learning-curve studies/spherolac100-paper.toml --terms "$SPHERO" \
  --start 14 --targets-at mu_r=0.58,e=0.566 --out figures/learning_curve_spherolac100_paper
./target/release/repose learning-curve studies/inhalac251-paper.toml --terms "$INHA" \
  --start 20 --max 53 --on mu_r,e --out figures/learning_curve_inhalac251_lab
# The scene trade against the 5 g reference, from its committed run records
# (figures/tradeoff-5g/runs; `repose run-point` makes a missing one).
./target/release/repose tradeoff summarise studies/tradeoff-5g.toml \
  --store figures/tradeoff-5g --out figures --presets-dir studies
echo "figures written under figures/"
# Not rerun here (each takes 20 minutes to hours of DEM; their records are
# committed): the quickstart (`repose run --out figures/quickstart`, its
# whole output folder), the calibrations
# (figures/*-calibrate/), the stability corner and the LIGGGHTS cross-check.
