#!/bin/sh
# One-process comparison on the shared, loaded machine: LIGGGHTS (1 process)
# and repose (1 thread), alternating, ROUNDS times, both variants; prints
# wall and user-CPU seconds (/usr/bin/time) of each 50 000-step run.
# Usage: benches/compare_cpu.sh [ROUNDS] [STEPS]
set -eu
ROUNDS=${1:-2}
STEPS=${2:-50000}
BIN=${REPOSE_BIN:-$(pwd)/target/release/repose}
W=$(mktemp -d)
HERE=$(cd "$(dirname "$0")" && pwd)
cp "$HERE/liggghts/in.heap_hm" "$HERE/liggghts/in.heap_sjkr" "$W"
cd "$W"
for r in $(seq 1 "$ROUNDS"); do
  for v in hm sjkr; do
    /usr/bin/time -f "%e %U" -o t.txt liggghts -in in.heap_$v -var px 1 -var nsteps "$STEPS" -log log.$v >/dev/null 2>&1
    echo "round $r liggghts heap_$v 1 wall_user $(cat t.txt) loop $(grep -m1 '^Loop time' log.$v | awk '{print $4}')"
    /usr/bin/time -f "%e %U" -o t.txt "$BIN" bench --json --no-bed --scene heap_$v --threads 1 --steps "$STEPS" > r.json
    echo "round $r repose   heap_$v 1 wall_user $(cat t.txt) loop $(python3 -c "import json;print(json.load(open('r.json'))[0]['seconds'])")"
  done
done
