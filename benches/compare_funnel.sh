#!/bin/sh
# The funnel scene in repose and in LIGGGHTS 3.8 (Debian package), the same
# scene through the external simulator (studies/crosscheck/: the quick scene
# at the published centre point C; or studies/crosscheck-5g/ for the fast
# 5 g scene), alternating, ROUNDS times, one run at a time on one core.
# Prints each run's wall time, particle-steps and rate, and its end state as
# repose measures it: LIGGGHTS' dumps are read by the same code that
# measures repose's runs, so a faster run is seen to give the same heap.
# Usage: benches/compare_funnel.sh [ROUNDS] [STUDIES_DIR]   (from the repo
# root, after `cargo build --release`).
set -eu
ROUNDS=${1:-2}
DIR=${2:-studies/crosscheck}
BIN=${REPOSE_BIN:-$(pwd)/target/release/repose}
W=$(mktemp -d)
export RAYON_NUM_THREADS=1
show() {
  python3 - "$1" "$2" "$3" <<'PY'
import json, sys
prog, rnd, path = sys.argv[1:]
r = json.load(open(path))["result"]
v = r["responses"]
ps, wall = r.get("particle_steps") or 0.0, r["wall_s"]
print(f"round {rnd} {prog:8s} wall {wall:7.1f} s  particle-steps {ps:.3e}  rate {ps / wall:.3e}/s  "
      f"flank {v.get('aor_deg', float('nan')):.2f}°  fixed funnel {v.get('aor_cone_deg', float('nan')):.2f}°  "
      f"porosity {v.get('porosity_pct', float('nan')):.2f} %  flow {v.get('mdot_g_per_25ms', float('nan')):.4f} g/25 ms")
PY
}
for r in $(seq 1 "$ROUNDS"); do
  for prog in repose liggghts; do
    out="$W/$prog-$r"
    "$BIN" run-point "$DIR/$prog.toml" --out "$out" --index 1 >/dev/null 2>&1 || true
    show "$prog" "$r" "$out/runs/point-0001.json"
  done
done
rm -rf "$W"
