#!/bin/sh
# What a ParaView time series costs a run: one design point of a study run
# with and without `[scene.output] frames_every_ms = EVERY`, alternating,
# ROUNDS times, one run at a time on one thread. Prints each run's wall
# time (the record's), and for the run with frames the number of frames,
# the series' size on disk and its added time against the mean of the
# runs without. The frames change no number: both runs' responses are
# printed side by side to show it. The run with frames also notes the time
# its writing took of its own wall time, a share that holds on a machine
# busy with other work, where the paired wall times do not.
# Usage: benches/frames_overhead.sh [ROUNDS] [STUDY] [INDEX] [EVERY]
#   (from the repo root, after `cargo build --release`; defaults 3,
#   studies/quickstart.toml, 1, 10; FRAMES_ZLIB=1 deflates the frames).
set -eu
ROUNDS=${1:-3}
STUDY=${2:-studies/quickstart.toml}
INDEX=${3:-1}
EVERY=${4:-10}
BIN=${REPOSE_BIN:-$(pwd)/target/release/repose}
DIR=$(dirname "$STUDY")
W=$(mktemp -d)
# The variants are written beside the original so that its paths (the
# scene preset) resolve as they do there.
PLAIN="$DIR/.bench-frames-off.toml"
FRAMES="$DIR/.bench-frames-on.toml"
cleanup() { rm -rf "$W" "$PLAIN" "$FRAMES"; }
trap cleanup EXIT INT TERM
sed "s/^threads = .*/threads = 1/" "$STUDY" >"$PLAIN"
cp "$PLAIN" "$FRAMES"
{
  printf '\n[scene.output]\nframes_every_ms = %s\n' "$EVERY"
  [ "${FRAMES_ZLIB:-0}" = 1 ] && printf 'frames_zlib = true\n'
} >>"$FRAMES"
for r in $(seq 1 "$ROUNDS"); do
  for v in off on; do
    f="$PLAIN"
    [ "$v" = on ] && f="$FRAMES"
    RAYON_NUM_THREADS=1 "$BIN" run-point "$f" --out "$W/$v-$r" --index "$INDEX" >/dev/null 2>&1 || true
  done
done
python3 - "$W" "$ROUNDS" "$INDEX" <<'PY'
import glob, json, os, statistics, sys
w, rounds, index = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
def record(v, r):
    return json.load(open(f"{w}/{v}-{r}/runs/point-{index:04d}.json"))["result"]
off = [record("off", r) for r in range(1, rounds + 1)]
on = [record("on", r) for r in range(1, rounds + 1)]
for runs in (off, on):
    for x in runs:
        if x.get("status") != "done":
            sys.exit(f"a run failed: {x.get('failure')}")
base = statistics.mean(x["wall_s"] for x in off)
for r in range(1, rounds + 1):
    frames = os.path.join(w, f"on-{r}", "runs", f"point-{index:04d}", "frames")
    vtp = glob.glob(os.path.join(frames, "particles_*.vtp"))
    size = sum(os.path.getsize(p) for p in glob.glob(os.path.join(frames, "*")))
    a, b = off[r - 1], on[r - 1]
    print(f"round {r}: without {a['wall_s']:7.1f} s  with {b['wall_s']:7.1f} s  "
          f"({len(vtp)} frames, {size / 2**20:.1f} MiB)")
    note = next((n for n in b.get("notes", []) if n.startswith("time series:")), None)
    if note:
        print(f"  {note}")
    same = a["responses"] == b["responses"]
    print(f"  responses {'the same' if same else 'DIFFER'}: {a['responses']}")
mean_on = statistics.mean(x["wall_s"] for x in on)
print(f"mean: without {base:.1f} s, with {mean_on:.1f} s: frames add {100 * (mean_on / base - 1):+.1f} %")
PY
