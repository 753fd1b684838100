#!/usr/bin/env bash
# The published scene against Table 3 (and its validation runs): the runs,
# then their measurement by the code that measures every run, then the
# table beside the paper's. Each run is about 7e9 particle-steps, 15-40
# minutes on one core; run the points on as many cores as you have.
#
#   figures/published-scene/make.sh run      # the runs, two at a time
#   figures/published-scene/make.sh table    # measure the stores, print the table
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${OUT:-out/published-scene}
repose=${REPOSE:-target/release/repose}
case "${1:-table}" in
run)
    run() { RAYON_NUM_THREADS=1 "$repose" run-point "$1" --out "$2" --index "$3"; }
    for i in 1 2 3 4 5 6 7 8 9 10; do
        run studies/published-table3-fast.toml "$out/table3" "$i" &
        if (( i % 2 == 0 )); then wait; fi
    done
    wait
    run studies/published-validation-fast.toml "$out/validation" 1
    for i in 1 2 3 4 5 6 7 8 9 10; do
        run studies/published-table4-fast.toml "$out/table4" "$i" || true
    done
    ;;
table)
    for s in table3 validation table4; do
        study=studies/published-$s-fast.toml
        [ $s = validation ] && study=studies/published-validation-fast.toml
        [ -d "$out/$s" ] || continue
        "$repose" measure "$study" --out "$out/$s" --json "figures/published-scene/$s-measure.json"
    done
    python3 figures/published-scene/table.py data/spherolac100_table3.csv \
        studies/published-table3-fast.toml figures/published-scene/table3-measure.json
    ;;
esac
