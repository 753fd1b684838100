#!/bin/sh
# The funnel scene in repose and in LIGGGHTS 3.8 (Debian package), the same
# scene through the external simulator (studies/crosscheck/: the quick scene
# at the published centre point C; or studies/crosscheck-5g/ for the fast
# 5 g scene), alternating, ROUNDS times, one run at a time:
#   repose on 1 and 2 threads (`[simulator] threads`),
#   LIGGGHTS on 1 and 2 MPI processes (`mpirun -np 2`).
# Prints each run's wall time, particle-steps and rate, and its end state as
# repose measures it: LIGGGHTS' dumps are read by the same code that
# measures repose's runs, so a faster run is seen to give the same heap.
# repose's end state is the same for any thread count; LIGGGHTS' is not
# (each process draws its own part of the poured cloud), so its 2-process
# run is another sample of the same scene.
# Usage: benches/compare_funnel.sh [ROUNDS] [STUDIES_DIR] [WIDTHS]
#   (from the repo root, after `cargo build --release`; WIDTHS, default
#   "1 2", the thread and process counts to run).
set -eu
ROUNDS=${1:-2}
DIR=${2:-studies/crosscheck}
WIDTHS=${3:-1 2}
BIN=${REPOSE_BIN:-$(pwd)/target/release/repose}
W=$(mktemp -d)
# The variants are written beside the originals, so that the paths inside
# them (scene preset, template, design table) resolve as they do there.
cleanup() { rm -rf "$W" "$DIR"/.bench-*.toml; }
trap cleanup EXIT INT TERM
MPI_ROOT=""
[ "$(id -u)" = 0 ] && MPI_ROOT="--allow-run-as-root"
variant() { # program width -> study file
  f="$DIR/.bench-$1-$2.toml"
  if [ "$1" = repose ]; then
    sed "s/^threads = .*/threads = $2/" "$DIR/repose.toml" >"$f"
  elif [ "$2" = 1 ]; then
    cp "$DIR/liggghts.toml" "$f"
  else
    sed "s/^command = \[\"liggghts\"/command = [\"mpirun\", $(printf '"%s", ' $MPI_ROOT)\"-np\", \"$2\", \"liggghts\"/" \
      "$DIR/liggghts.toml" >"$f"
  fi
  echo "$f"
}
show() {
  python3 - "$1" "$2" "$3" "$4" <<'PY'
import json, sys
prog, width, rnd, path = sys.argv[1:]
rec = json.load(open(path))
r = rec["result"]
if r.get("status") != "done":
    print(f"round {rnd} {prog:8s} x{width}  failed: {r.get('failure')}")
    sys.exit(0)
v = r["responses"]
ps, wall = r.get("particle_steps") or 0.0, r["wall_s"]
print(f"round {rnd} {prog:8s} x{width}  wall {wall:7.1f} s  particle-steps {ps:.3e}  rate {ps / wall:.3e}/s  "
      f"flank {v.get('aor_deg', float('nan')):.2f}°  fixed funnel {v.get('aor_cone_deg', float('nan')):.2f}°  "
      f"porosity {v.get('porosity_pct', float('nan')):.2f} %  flow {v.get('mdot_g_per_25ms', float('nan')):.4f} g/25 ms")
PY
}
for r in $(seq 1 "$ROUNDS"); do
  for prog in repose liggghts; do
    for n in $WIDTHS; do
      study=$(variant "$prog" "$n")
      out="$W/$prog-$n-$r"
      RAYON_NUM_THREADS=$n "$BIN" run-point "$study" --out "$out" --index 1 >/dev/null 2>&1 || true
      show "$prog" "$n" "$r" "$out/runs/point-0001.json"
    done
  done
done
