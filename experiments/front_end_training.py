"""Does a bank trained on the people front end's masks decode front-end tracks
better than the default bank trained on clean masks, and what does it cost
on the clean test scenes?

Issue 19: "Training that sees what the front end sees".  Banks (HOG, seed 0):

- **A, clean** — today's default bank: the clean rendered silhouettes of
  the ``train`` preset (``hmmgait.run.workflow.default_bank``).
- **B, front-end** — ``hmmgait train --masks front-end``: RGB training
  scenes (``synth.crowd.make_training_scene``: 1–4 people on tiles, grass or
  asphalt, light/dark/coloured clothes, shadows, people crossing and
  occluding, a third with a drifting, shaking camera, blur, JPEG) cut by the
  same people front end as ``hmmgait decode`` (``run/front_end_data.py``),
  each silhouette with the label of the rendered person its box matches.
- **C, both** — ``hmmgait train --masks both --data <train preset folder>``:
  A's silhouettes and B's together (when given).

Tests, decoders c64, dcs, cadence-smooth, pf-heading-lag:

1. the clean test scenes s2 and s3 (h = 10 m, seed 0, their full lengths),
   scored as ``hmmgait evaluate --models`` scores them;
2. front-end scenes: ``crowd`` and ``drift`` seeds through the people front
   end, per track (:func:`hmmgait.evaluation.tracking.scene_track_errors`:
   each track assigned to the person it overlaps on most rows, errors over
   its observed, matched, walking rows, weighted by rows), next to the same
   walkers' clean masks on the same frames (``clean_*``).  The front end runs
   once per scene; its observations are scored by each bank.

Answer (docs/results/experiments/front_end_training.md; s2/s3 seed 0, crowd 0/1 +
drift 2, 2744 front-end rows): B alone is no better through the front end
(pf-heading-lag 32.3/30.0 → 32.5/28.6) and twice as wrong on s2/s3; C lowers
the front-end view error (30.0 → 17.6; cadence-smooth 21.9 → 13.6) for about a
point on s2/s3 (cadence-smooth s2 5.9/4.2 → 7.1/4.6).

    PYTHONPATH=. nice -n 10 python3 -m hmmgait train --masks front-end --front-end-scenes 48 \\
        --front-end-samples fe.npz --seed 0 --out B
    PYTHONPATH=. nice -n 10 python3 -m hmmgait synth --scenario train --no-rgb --out clean
    PYTHONPATH=. nice -n 10 python3 -m hmmgait train --masks both --data clean \\
        --front-end-scenes 48 --front-end-samples fe.npz --seed 0 --out C
    PYTHONPATH=. nice -n 10 python3 experiments/front_end_training.py \\
        --banks A=~/.cache/hmmgait/bank-hog-seed0-b2056195b3,B=B,C=C \\
        --out docs/results/experiments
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

DECODERS = ("c64", "dcs", "cadence-smooth", "pf-heading-lag")
FIGURES = ("e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te")


def _pairs(text: str) -> list:
    out = []
    for item in filter(None, text.split(",")):
        if ":" not in item:
            raise SystemExit(f"expected NAME:SEED, got {item!r}")
        name, seed = item.split(":")
        out.append((name, int(seed)))
    return out


def clean_records(banks: dict, scenes, decoders, log=print) -> list:
    """Report records (DESIGN.md) of every bank on the clean test scenes: each
    scene rendered once into a temporary folder, then streamed and scored by
    each bank as ``hmmgait evaluate --models`` does (perspective off)."""
    import tempfile

    from hmmgait.evaluation.scenarios import PreparedScenario, decode_and_score
    from hmmgait.run.scorefile import bank_fingerprint
    from hmmgait.run.streaming import score_frames
    from hmmgait.synth.scenarios import generate
    from hmmgait.vision.segment import SegmentParams

    rows = []
    for name, seed in scenes:
        with tempfile.TemporaryDirectory(prefix="hmmgait-fetrain-") as tmp:
            t0 = time.perf_counter()
            result = generate(name, height=10.0, seed=seed, rgb=True, progress=False, out=tmp)
            labels, camera, info = result.labels, result.camera, dict(result.info or {})
            del result
            log(f"  {name} seed {seed}: rendered in {time.perf_counter() - t0:.0f} s")
            for bname, bank in banks.items():
                t0 = time.perf_counter()
                scored = score_frames(tmp, bank, SegmentParams(), features="hog",
                                      progress=False, workers=1)
                scored.info.update(bank=bank_fingerprint(bank), source=f"scenario {name}",
                                   height=10.0, seed=int(seed))
                prep = PreparedScenario(scenario=name, height=10.0, seed=seed, perspective="off",
                                        features_name="hog", labels=labels, feature_set=None,
                                        camera=camera, info=info, scored=scored)
                recs, _, _ = decode_and_score(prep, bank, list(decoders))
                for r in recs:
                    r["bank"] = bname
                rows += recs
                log(f"  {name} seed {seed} bank {bname}: " + ", ".join(
                    f"{r['decoder']} {r['e_pose_te']:.1f}/{r['e_view_te']:.1f}" for r in recs)
                    + f" ({time.perf_counter() - t0:.0f} s)")
    return rows


def front_end_records(banks: dict, scenes, frames: int, decoders, log=print) -> list:
    """Per bank, scene and decoder: the per-track errors through the people front end."""
    from hmmgait.evaluation.tracking import scene_track_errors
    from hmmgait.synth.crowd import make_scene
    from hmmgait.vision.people import PeopleParams
    from hmmgait.vision.tracking import observe_people

    rows = []
    for name, seed in scenes:
        t0 = time.perf_counter()
        scene = make_scene(name, frames, seed)
        obs = list(observe_people(scene.source(), PeopleParams()))
        log(f"  {name} seed {seed}: front end in {time.perf_counter() - t0:.0f} s")
        for bname, bank in banks.items():
            t0 = time.perf_counter()
            got = scene_track_errors(scene, bank, decoders, observations=obs)
            for d in decoders:
                rows.append({"scenario": name, "seed": int(seed), "frames": int(frames),
                             "bank": bname, "decoder": d, **got[d]["weighted_mean"],
                             "tracks": got[d]["tracks"]})
            log(f"  {name} seed {seed} bank {bname}: " + ", ".join(
                f"{d} {got[d]['weighted_mean'].get('e_pose_te', float('nan')):.1f}/"
                f"{got[d]['weighted_mean'].get('e_view_te', float('nan')):.1f}" for d in decoders)
                + f" ({time.perf_counter() - t0:.0f} s)")
    return rows


def pooled(rows, keys=("bank", "decoder")) -> list:
    """Front-end rows pooled over scenes: per (bank, decoder) the row-weighted means."""
    import numpy as np

    groups = {}
    for r in rows:
        if not r.get("scored_rows"):
            continue
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    out = []
    for key, rs in groups.items():
        w = np.array([r["scored_rows"] for r in rs], float)
        rec = dict(zip(keys, key))
        for f in FIGURES + tuple(f"clean_{f}" for f in FIGURES):
            rec[f] = float(np.average([r[f] for r in rs], weights=w))
        rec["scored_rows"] = int(w.sum())
        out.append(rec)
    return out


def markdown(doc: dict) -> str:
    banks = list(doc["banks"])
    lines = [f"# {doc['question']}", "", f"`{doc['command']}` (commit {doc['commit']})", "",
             "Banks: " + "; ".join(f"**{b}** {doc['banks'][b]['what']} "
                                   f"({doc['banks'][b]['samples']} samples)" for b in banks), ""]
    lines += ["## Clean test scenes (h = 10 m), e_pose / e_view with TE, %", "",
              "| scene | seed | decoder | " + " | ".join(banks) + " |",
              "|---|---|---|" + "---|" * len(banks)]
    clean = doc["clean"]
    for sc in sorted({(r["scenario"], r["seed"]) for r in clean}):
        for d in doc["decoders"]:
            cells = []
            for b in banks:
                r = next((r for r in clean if (r["scenario"], r["seed"]) == sc
                          and r["decoder"] == d and r["bank"] == b), None)
                cells.append("–" if r is None else f"{r['e_pose_te']:.1f} / {r['e_view_te']:.1f}")
            lines.append(f"| {sc[0]} | {sc[1]} | {d} | " + " | ".join(cells) + " |")
    lines += ["", "## Front-end scenes: per-track decodes through the people front end, "
              "e_pose / e_view with TE, % (row-weighted; in brackets the same walkers' clean "
              "masks on the same frames)", "",
              "| scene | seed | decoder | rows | " + " | ".join(banks) + " |",
              "|---|---|---|---|" + "---|" * len(banks)]
    fe = doc["front_end"]
    for sc in [(s, k) for s, k in doc["front_end_scenes"]] + [("all", "–")]:
        for d in doc["decoders"]:
            src = doc["front_end_pooled"] if sc[0] == "all" else fe
            cells, n = [], "–"
            for b in banks:
                r = next((r for r in src if r["decoder"] == d and r["bank"] == b and (
                    sc[0] == "all" or (r["scenario"], r["seed"]) == tuple(sc))), None)
                if r is None or "e_pose_te" not in r:
                    cells.append("–")
                    continue
                n = r["scored_rows"]
                cells.append(f"{r['e_pose_te']:.1f} / {r['e_view_te']:.1f} "
                             f"({r['clean_e_pose_te']:.1f} / {r['clean_e_view_te']:.1f})")
            lines.append(f"| {sc[0]} | {sc[1]} | {d} | {n} | " + " | ".join(cells) + " |")
    if doc.get("answer"):
        lines += ["", "## Answer", "", doc["answer"]]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__)
    p.add_argument("--banks", required=True,
                   help="NAME=MODEL_DIR,… (e.g. A=<default bank>,B=<front-end bank>)")
    p.add_argument("--clean-scenes", default="s2:0,s3:0", help="NAME:SEED,… (h = 10 m)")
    p.add_argument("--front-end-scenes", default="crowd:0,crowd:1,drift:2",
                   help="NAME:SEED,… of crowd / drift scenes")
    p.add_argument("--frames", type=int, default=150, help="frames per front-end scene")
    p.add_argument("--decoders", default=",".join(DECODERS))
    p.add_argument("--out", default=str(ROOT / "docs" / "results" / "experiments"))
    p.add_argument("--name", default="front_end_training")
    p.add_argument("--answer", default=None, help="text of the answer paragraph (markdown)")
    p.add_argument("--add", default=None, metavar="FILE.json",
                   help="an earlier run's JSON (other banks, the same scenes) to report beside "
                        "this one's")
    a = p.parse_args(argv)

    from hmmgait.classify.store import load_bank

    decoders = tuple(filter(None, a.decoders.split(",")))
    banks, info = {}, {}
    for item in a.banks.split(","):
        name, d = item.split("=", 1)
        d = Path(d).expanduser()
        banks[name] = load_bank(d)
        rep = d / "training_report.json"
        what = "clean masks (the train preset)"
        samples = None
        if rep.is_file():
            r = json.loads(rep.read_text())
            sources = [x.get("source", "clean") for x in r.get("data", [])]
            what = " + ".join(sorted({"front-end masks" if s == "front-end" else "clean masks"
                                      for s in sources})) or what
            samples = int(sum(x.get("used", 0) for x in r.get("data", [])))
        info[name] = {"folder": str(d), "what": what,
                      "samples": samples if samples is not None else "3072 (train preset)"}
    t0 = time.perf_counter()
    print("clean test scenes:", flush=True)
    clean = clean_records(banks, _pairs(a.clean_scenes), decoders,
                          log=lambda *x: print(*x, flush=True))
    print("front-end scenes:", flush=True)
    fe_scenes = _pairs(a.front_end_scenes)
    fe = front_end_records(banks, fe_scenes, a.frames, decoders,
                           log=lambda *x: print(*x, flush=True))
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = ""
    cmd = ("PYTHONPATH=. nice -n 10 python3 experiments/front_end_training.py "
           f"--banks {a.banks} --clean-scenes {a.clean_scenes} "
           f"--front-end-scenes {a.front_end_scenes} --frames {a.frames} --decoders {a.decoders}")
    seconds = time.perf_counter() - t0
    if a.add:
        old = json.loads(Path(a.add).read_text())
        if [list(s) for s in fe_scenes] != old["front_end_scenes"]:
            raise SystemExit(f"{a.add}: other front-end scenes ({old['front_end_scenes']})")
        info = {**old["banks"], **info}
        clean = old["clean"] + clean
        fe = old["front_end"] + fe
        cmd = old["command"] + " ; then " + cmd + f" --add {a.add}"
        seconds += float(old.get("seconds", 0.0))
    doc = {"question": " ".join(__doc__.strip().split("\n\n")[0].split()),
           "command": cmd, "commit": commit, "banks": info, "decoders": list(decoders),
           "front_end_scenes": [list(s) for s in fe_scenes],
           "seconds": seconds,
           "clean": clean, "front_end": fe, "front_end_pooled": pooled(fe),
           "answer": a.answer}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{a.name}.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    (out / f"{a.name}.md").write_text(markdown(doc) + "\n")
    print(markdown(doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
