"""Detection recall and identity switches of the people front end on the
``crowd`` and ``drift`` scenes, with every missed person-frame given a cause
(:func:`hmmgait.evaluation.tracking.diagnose_scene`).  Issue 19's targets:
recall ≥ 95 % of person-frames (≥ 60 px tall, < 50 % occluded), ≤ 1 identity
switch per 1000 person-frames.

    PYTHONPATH=. nice -n 10 python3 experiments/tracking_recall.py \\
        --scenes crowd:0,crowd:1,drift:2 --frames 150 --out docs/results/people/tracking_recall.json
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    p.add_argument("--scenes", default="crowd:0,crowd:1,drift:2",
                   help="comma-separated NAME:SEED (default: %(default)s)")
    p.add_argument("--frames", type=int, default=150, help="frames per scene (30 fps)")
    p.add_argument("--out", default=None, help="JSON file to write (default: print only)")
    p.add_argument("--markdown", default=None, help="also write the by-cause table (markdown)")
    p.add_argument("--seeded-fit", action="store_true",
                   help="opt-in: fit merged blobs with the owning tracks' windows first")
    p.add_argument("--height-quantile", type=float, default=None,
                   help="opt-in: scale the height line to this quantile of its inliers (e.g. 0.25)")
    p.add_argument("--appearance-weight", type=float, default=0.0,
                   help="opt-in: weight of the clothes' colour in the tracker's cost (e.g. 1)")
    a = p.parse_args(argv)
    from hmmgait.evaluation.tracking import diagnose_scene
    from hmmgait.vision.people import PeopleParams

    params = PeopleParams(seeded_fit=a.seeded_fit, height_low_quantile=a.height_quantile,
                          appearance_weight=a.appearance_weight)
    extra = (" --seeded-fit" if a.seeded_fit else "") + (
        f" --height-quantile {a.height_quantile}" if a.height_quantile is not None else "") + (
        f" --appearance-weight {a.appearance_weight}" if a.appearance_weight else "")

    rows = []
    for item in a.scenes.split(","):
        name, seed = item.split(":")
        t0 = time.perf_counter()
        r = diagnose_scene(name, a.frames, int(seed), params=params)
        r["seconds"] = time.perf_counter() - t0
        tr = r["tracking"]
        print(f"{name} seed {seed} ({r['ground']}, {r['mode']}): recall {tr['recall']:.1f} %, "
              f"switches {tr['id_switches_per_1000']:.1f}/1000, precision {tr['precision']:.1f} %,"
              f" causes {r['causes']}, merged by cut {r['merged_by_cut']}" + (f", stab {r['stabilisation_px']}"
                                          if "stabilisation_px" in r else ""), flush=True)
        rows.append(r)
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = ""
    doc = {"command": "PYTHONPATH=. nice -n 10 python3 experiments/tracking_recall.py "
                      f"--scenes {a.scenes} --frames {a.frames}{extra}",
           "commit": commit, "results": rows}
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps(doc, indent=1) + "\n")
    if a.markdown:
        Path(a.markdown).parent.mkdir(parents=True, exist_ok=True)
        Path(a.markdown).write_text(markdown_table(doc) + "\n")
    return 0


def markdown_table(doc: dict) -> str:
    """One row per scene: recall, switches (per 1000 and by kind), precision, missed
    person-frames by cause."""
    from hmmgait.evaluation.tracking import CAUSES

    head = ["scene", "seed", "ground", "person-frames", "recall %", "switches", "per 1000",
            "switch kinds", "precision %", *CAUSES, "merged by cut", "stab. px (median)"]
    lines = [f"`{doc['command']}` (commit {doc['commit']})", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in doc["results"]:
        t = r["tracking"]
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(r.get("switches", {}).items()))
        cut = ", ".join(f"{k} {v}" for k, v in sorted(r["merged_by_cut"].items()))
        stab = r.get("stabilisation_px", {}).get("median")
        cells = [r["scenario"], r["seed"], r["ground"], t["person_frames"], f"{t['recall']:.1f}",
                 t["id_switches"], f"{t['id_switches_per_1000']:.1f}", kinds or "–",
                 f"{t['precision']:.1f}", *(r["causes"][c] for c in CAUSES), cut or "–",
                 "–" if stab is None else f"{stab:.1f}"]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
