#!/bin/sh
# Run LIGGGHTS (Debian package) and `repose bench` on the same heap scene,
# alternating, ROUNDS times; print wall and user-CPU seconds of each run.
# Usage: benches/compare_liggghts.sh [ROUNDS] [STEPS]   (from the repo root,
# after `cargo build --release`).
set -eu
ROUNDS=${1:-3}
STEPS=${2:-50000}
REPO=$(pwd)
BIN=${REPOSE_BIN:-$REPO/target/release/repose}
W=$(mktemp -d)
HERE=$(cd "$(dirname "$0")" && pwd)
cp "$HERE/liggghts/in.heap_hm" "$HERE/liggghts/in.heap_sjkr" "$W"
cd "$W"
for r in $(seq 1 "$ROUNDS"); do
  for v in hm sjkr; do
    /usr/bin/time -f "%e %U" -o t.txt liggghts -in in.heap_$v -var px 1 -var nsteps "$STEPS" -log log.$v >/dev/null 2>&1
    loop=$(grep -m1 "^Loop time" log.$v | awk '{print $4}')
    echo "round $r liggghts heap_$v np 1 loop_s $loop wall_user $(cat t.txt)"
    /usr/bin/time -f "%e %U" -o t.txt mpirun --allow-run-as-root --oversubscribe -np 2 liggghts -in in.heap_$v -var px 2 -var nsteps "$STEPS" -log log2.$v >/dev/null 2>&1
    loop=$(grep -m1 "^Loop time" log2.$v | awk '{print $4}')
    echo "round $r liggghts heap_$v np 2 loop_s $loop wall_user $(cat t.txt)"
    for t in 1 2; do
      /usr/bin/time -f "%e %U" -o t.txt "$BIN" bench --json --no-bed --scene heap_$v --threads $t --steps "$STEPS" > r.json
      s=$(python3 -c "import json;print(json.load(open('r.json'))[0]['seconds'])")
      echo "round $r repose   heap_$v th $t loop_s $s wall_user $(cat t.txt)"
    done
  done
done
