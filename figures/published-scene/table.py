#!/usr/bin/env python3
"""The published scene against the published table.

    table.py TABLE.csv[,TABLE.csv...] STUDY.toml MEASURE.json [STUDY.toml MEASURE.json ...]

TABLE.csv is a recorded campaign (data/spherolac100_table3.csv,
data/inhalac251_table4.csv, data/published_confirmations.csv); each STUDY.toml is a table study whose design
rows are points of that campaign, and MEASURE.json what
`repose measure STUDY --json MEASURE.json` wrote for its store. Each
design row is matched to the campaign's run with the same factor values;
the runs of one campaign row (several seeds, several studies) are
averaged. Prints the markdown table, per response the RMSE (angle,
porosity) or the largest relative error (flow), and the zero/heap check.
"""
import csv
import json
import math
import sys
import tomllib

# repose's response, the campaign's column, how it is judged.
PAIRS = [
    ("aor_side_deg", "aor_deg", "rmse"),
    ("porosity_funnel_pct", "porosity_pct", "rmse"),
    ("mdot_total_g_per_25ms", "mdot_g_per_25ms", "relative"),
    ("na_tke_mj_per_s", "na_tke_mj_per_s", "relative"),
    ("na_tke_total_mj_per_s", "na_tke_mj_per_s", "relative"),
]
# A heap lower than this is "no heap" (the paper's zero).
ZERO_DEG = 5.0


def number(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def main(argv):
    rows = [r for t in argv[1].split(",") for r in csv.DictReader(open(t))]
    runs = {}
    for study_path, measure_path in zip(argv[2::2], argv[3::2]):
        study = tomllib.load(open(study_path, "rb"))
        names = [f["name"] for f in study["factors"]]
        points = study["design"]["points"]
        for m in json.load(open(measure_path)):
            values = dict(zip(names, points[m["point"] - 1]))
            match = [
                r
                for r in rows
                if all(
                    number(r.get(n)) is not None
                    and abs(number(r[n]) - v) < 1e-9
                    for n, v in values.items()
                )
                and (number(r.get("d_um")) or 0) > 600
                and abs((number(r.get("log_y")) or 0) - 7.41) < 1e-9
            ]
            if len(match) != 1:
                sys.exit(f"{study_path} point {m['point']}: {len(match)} campaign runs match {values}")
            runs.setdefault(match[0]["run"], (match[0], []))[1].append(m)
    head = ["run"] + [f"{ours} (paper)" for ours, _, _ in PAIRS] + ["seeds"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    errors = {ours: [] for ours, _, _ in PAIRS}
    zeros = []
    for run, (paper, ms) in sorted(runs.items(), key=lambda kv: int(kv[0])):
        cells = [run]
        for ours, theirs, _ in PAIRS:
            vals = [m[ours] for m in ms if ours in m]
            ref = number(paper.get(theirs))
            if not vals:
                cells.append(f"– ({paper.get(theirs)})")
                continue
            mean = sum(vals) / len(vals)
            sd = (
                math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1))
                if len(vals) > 1
                else None
            )
            text = f"{mean:.4g}" + (f" ± {sd:.2g}" if sd is not None else "")
            cells.append(f"{text} ({paper.get(theirs)})")
            if ref is not None:
                errors[ours].append((mean, ref))
            if ours == "aor_side_deg" and ref is not None:
                zeros.append((run, ref == 0.0, mean < ZERO_DEG))
        cells.append(str(len(ms)))
        print("| " + " | ".join(cells) + " |")
    print()
    for ours, theirs, how in PAIRS:
        e = errors[ours]
        if not e:
            continue
        if how == "rmse":
            rmse = math.sqrt(sum((a - b) ** 2 for a, b in e) / len(e))
            print(f"- {ours} against {theirs}: RMSE {rmse:.2f} over {len(e)} runs")
        else:
            rel = [100 * (a - b) / b for a, b in e if b]
            worst = max(rel, key=abs)
            print(f"- {ours} against {theirs}: worst {worst:+.1f} %, mean {sum(rel)/len(rel):+.1f} % over {len(rel)} runs")
    agree = sum(1 for _, z, ours in zeros if z == ours)
    print(f"- zero where the paper has zero, a heap where it has one (< {ZERO_DEG}° is zero): {agree} of {len(zeros)} runs")


if __name__ == "__main__":
    main(sys.argv)
