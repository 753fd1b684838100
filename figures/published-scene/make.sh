#!/usr/bin/env bash
# The published scene (its fast version) against the paper's table: the
# runs, their measurement by the code that measures every run, and the
# table beside the paper's. A run is about 7e9 particle-steps, 15-40
# minutes on one core.
#
#   figures/published-scene/make.sh run      # every run, two at a time
#   figures/published-scene/make.sh table    # measure the stores, print the tables
#
# OUT (default out/published-scene) holds the stores; the committed
# records are in figures/published-scene/runs/.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${OUT:-out/published-scene}
repose=${REPOSE:-target/release/repose}
here=figures/published-scene
studies=(published-table3-fast published-validation-fast published-table4-fast)
rows=(10 1 10)
case "${1:-table}" in
run)
    for k in 0 1 2; do
        for ((i = 1; i <= rows[k]; i++)); do
            RAYON_NUM_THREADS=1 "$repose" run-point "studies/${studies[k]}.toml" \
                --out "$out/${studies[k]}" --index "$i" &
            if (( $(jobs -r | wc -l) >= 2 )); then wait -n; fi
        done
    done
    wait
    ;;
table)
    args=()
    for s in "${studies[@]}"; do
        [ -d "$out/$s" ] || continue
        "$repose" measure "studies/$s.toml" --out "$out/$s" --json "$here/$s-measure.json"
    done
    echo "## Table 3, runs 24-31"
    python3 $here/table.py data/spherolac100_table3.csv \
        studies/published-table3-fast.toml $here/published-table3-fast-measure.json
    echo "## Validation"
    for s in published-validation-fast published-table4-fast; do
        [ -f "$here/$s-measure.json" ] && args+=("studies/$s.toml" "$here/$s-measure.json")
    done
    if (( ${#args[@]} )); then
        python3 $here/table.py data/inhalac251_table4.csv,data/published_confirmations.csv "${args[@]}"
    fi
    ;;
esac
