"""How each decoder degrades when the person disappears or is partly hidden.

Question: on scenario 2 (circle, h = 10 m) with the default bank, what
happens to e_pose / e_view when 10 %, 30 % or 50 % of the frames have no
silhouette — scattered at random, or in bursts of 1–3 s — and when a light
bar (fence rail) or tree trunk hides the legs on 10–50 % of the frames (in
bursts)?  Do the soft decoders recover after a burst, and what does DCS do?

Every condition is applied to the rendered RGB frames
(:mod:`hmmgait.synth.occlusion`) and goes through the real segmentation and
HOG, so a dropped frame is missing because the segmenter found no person,
not because we said so.  Frames are independent in the pipeline, so only
the damaged frames are re-segmented; the rest reuse the clean features.

Figures (percentages, as the paper): ``e_*`` over the frames that still had
an observation, ``missing_e_*`` over the dropped frames (what the decoder
inferred there: DCS holds its last state), ``all_e_*`` over every frame.
``recovery`` — after each burst, frames until 15 consecutive predictions
are right up to a transitional error (pose and view each within one);
``recovered_1s`` — the fraction of bursts after which that took ≤ 30
frames (1 s); a burst after which the clean run itself was not on track
within 1 s is not counted.

    python3 experiments/dropout.py [--models DIR] [--seed 100] [--frames N]
        [--json docs/results/dropout-s2-h10.json] [--md docs/results/dropout-s2-h10.md]
"""
from __future__ import annotations

import argparse
from dataclasses import replace
import json
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hmmgait.evaluation import metrics                                    # noqa: E402
from hmmgait.util.atomic import write_text                          # noqa: E402
from hmmgait.decode import registry                            # noqa: E402
from hmmgait.decode.scores import precompute_scores            # noqa: E402
from hmmgait.evaluation.scenarios import recovery_frames                 # noqa: E402
from hmmgait.run.pipeline import extract_features                  # noqa: E402
from hmmgait.synth import occlusion                            # noqa: E402

DECODERS = ("dcs", "c64", "hmm-viterbi", "hmm-smooth", "hmm-filter", "hmm-lag",
            "cond-viterbi", "cond-smooth", "beam", "pf", "pf-heading")
# DCS with the paper's proposed fix: re-initialise by C64 every 30 frames
VARIANTS = {"dcs+reinit30": ("dcs", {"reinit_every": 30})}
RATES = (0.1, 0.3, 0.5)
CONDITIONS = ([("clean", None, 0.0)]
              + [(f"random {int(r * 100)}%", "random", r) for r in RATES]
              + [(f"burst {int(r * 100)}%", "burst", r) for r in RATES]
              + [(f"bar {int(r * 100)}%", "bar", r) for r in RATES]
              + [(f"tree {int(r * 100)}%", "tree", r) for r in RATES])
ON_TRACK = 30          # frames: "recovered within 1 s" at 30 fps


def damaged(result, kind, rate, seed):
    """(affected (T,) bool, function t → damaged RGB frame)."""
    T = len(result)
    mode = "random" if kind == "random" else "burst"
    hit = occlusion.dropout_frames(T, rate, mode=mode, fps=result.fps, seed=seed)
    if kind in ("random", "burst"):
        return hit, lambda t: occlusion.remove_person(result.frames[t], result.masks[t])
    # one trunk position per burst: a tree does not jump about while it hides the walker
    rng = np.random.default_rng([seed, 5])
    offset = np.zeros(T)
    for a, b in occlusion.bursts(hit):
        offset[a:b] = rng.uniform(-0.25, 0.25)
    return hit, lambda t: occlusion.occlude(result.frames[t], result.masks[t], kind, offset[t])


def condition_features(clean, result, kind, rate, seed):
    """FeatureSet of the damaged video (only affected frames re-segmented)."""
    if kind is None:
        return clean, np.zeros(clean.n_frames, bool)
    hit, make = damaged(result, kind, rate, seed)
    idx = np.flatnonzero(hit)
    sub = extract_features(np.stack([make(int(t)) for t in idx]), progress=False)
    feats, miss = clean.features.copy(), clean.missing.copy()
    feats[idx], miss[idx] = sub.features, sub.missing
    return replace(clean, features=feats, missing=miss), hit


def run_decoders(bank, fs, seed):
    base = precompute_scores(bank, fs.features, fs.missing)
    out = {}
    runs = [(n, n, {}) for n in DECODERS] + [(k, n, o) for k, (n, o) in VARIANTS.items()]
    for key, name, opts in runs:
        dec = registry.decode(name, base.fresh_copy(), seed=seed, **opts)
        out[key] = dec.states
    return out


def _on_track_after(true, pred, start):
    r = recovery_frames(true[start:], pred[start:], run=15)
    return r


def score(true, states, missing, hit, kind, clean_states) -> dict:
    """One record: error figures and, after each burst, the frames to recover."""
    err = metrics.error_rates(true, states, missing)
    allf = metrics.error_rates(true, states, None)
    rec = {"frames": err["frames"], "damaged": int(hit.sum()), "missing": err["missing"],
           "damaged_but_observed": int((hit & ~missing).sum())}
    for k in ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te"):
        rec[k] = err[k]
        rec[f"missing_{k}"] = err.get(f"missing_{k}")
        rec[f"all_{k}"] = allf[k]
    rec["pose_changes"] = int(np.count_nonzero(np.diff(states % 8)))
    if kind in (None, "random"):
        return rec
    rs = []
    for _, b in occlusion.bursts(hit):
        if b >= len(true) - 15:
            continue
        base = _on_track_after(true, clean_states, b)
        if base is None or base > ON_TRACK:
            continue                 # the clean run was not on track here either
        rs.append(_on_track_after(true, states, b))
    rec["bursts"] = len(occlusion.bursts(hit))
    rec["recoveries"] = rs           # None: never back on track
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", help="bank folder (default: the default bank, trained if needed)")
    ap.add_argument("--seed", type=int, default=100, help="scenario seed (demo's test seed)")
    ap.add_argument("--damage-seeds", default="0,1,2",
                    help="seeds of the damage (which frames, trunk offsets); figures are "
                         "averaged over them, recoveries pooled")
    ap.add_argument("--frames", type=int, default=None, help="first N frames only (quick)")
    ap.add_argument("--json", default=str(ROOT / "docs/results/dropout-s2-h10.json"))
    ap.add_argument("--md", default=str(ROOT / "docs/results/dropout-s2-h10.md"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    from hmmgait.synth.scenarios import generate
    if args.models:
        from hmmgait.classify.store import load_bank
        bank = load_bank(args.models)
    else:
        from hmmgait.run.workflow import default_bank
        bank = default_bank(progress=False)
    result = generate("s2", height=10, seed=args.seed, frames=args.frames, rgb=True,
                      progress=False)
    result.frames = np.asarray(result.frames)
    true = np.asarray(result.labels["state"], np.int64)
    clean = extract_features(result.frames, progress=False)
    print(f"[dropout] s2 h=10 seed {args.seed}: {len(result)} frames, "
          f"{int(clean.missing.sum())} missing when clean ({time.perf_counter() - t0:.0f} s)")
    seeds = [int(v) for v in str(args.damage_seeds).split(",")]
    clean_pred = None
    records = []
    for label, kind, rate in CONDITIONS:
        for dseed in (seeds[:1] if kind is None else seeds):
            fs, hit = condition_features(clean, result, kind, rate, dseed)
            preds = run_decoders(bank, fs, args.seed)
            if clean_pred is None:
                clean_pred = preds
            recs = [score(true, states, fs.missing, hit, kind, clean_pred[name])
                    for name, states in preds.items()]
            for name, rec in zip(preds, recs):
                rec.update(condition=label, damage=kind or "none", rate=rate,
                           damage_seed=dseed, decoder=name)
            records += recs
            print(f"[dropout] {label} (damage seed {dseed}): {int(fs.missing.sum())} missing "
                  f"({int(hit.sum())} damaged) — " + ", ".join(
                      f"{r['decoder']} {r['all_e_pose_te']:.1f}/{r['all_e_view_te']:.1f}"
                      for r in recs), flush=True)
    meta = {"scenario": "s2", "height": 10, "seed": args.seed, "damage_seeds": seeds,
            "frames": len(result), "bank": args.models or "default bank",
            "command": "python3 experiments/dropout.py " + " ".join(argv or sys.argv[1:]),
            "seconds": time.perf_counter() - t0}
    write_text(args.json, json.dumps({"meta": meta, "results": records}, indent=1))
    write_text(args.md, markdown(records, meta))
    print(f"[dropout] done in {meta['seconds']:.0f} s → {args.json}, {args.md}")
    return 0


def _f(v, nd=1):
    return "–" if v is None else f"{v:.{nd}f}"


def aggregate(records):
    """{(condition, decoder): mean figures over damage seeds, recoveries pooled}."""
    groups = {}
    for r in records:
        groups.setdefault((r["condition"], r["decoder"]), []).append(r)
    out = {}
    for key, rs in groups.items():
        agg = {"n_seeds": len(rs), "missing": float(np.mean([r["missing"] for r in rs]))}
        for k in rs[0]:
            if k.startswith(("e_", "all_e_", "missing_e_")):
                vals = [r[k] for r in rs if r[k] is not None]
                agg[k] = float(np.mean(vals)) if vals else None
        if "recoveries" in rs[0]:
            pooled = [v for r in rs for v in r["recoveries"]]
            ok = [v is not None and v <= ON_TRACK for v in pooled]
            finite = [v for v in pooled if v is not None]
            agg.update(bursts_scored=len(pooled),
                       recovered_1s=float(np.mean(ok)) if ok else None,
                       recovery_median=float(np.median(finite)) if finite else None,
                       never_recovered=int(sum(v is None for v in pooled)))
        out[key] = agg
    return out


def markdown(records, meta) -> str:
    by = aggregate(records)
    conds = list(dict.fromkeys(r["condition"] for r in records))
    decs = list(dict.fromkeys(r["decoder"] for r in records))
    lines = [f"# Dropout and occlusion: s2 (circle), h = {meta['height']} m, scenario seed "
             f"{meta['seed']}, {meta['frames']} frames, {meta['bank']}", "",
             f"Produced by `{meta['command'].strip()}` ({meta['seconds']:.0f} s); every figure "
             f"is the mean over damage seeds {meta['damage_seeds']} (the clean run once).", "",
             "e_pose / e_view in %, transitional errors counted (TE, the strict figure) and, "
             "in brackets, forgiven (no TE). *random*: frames with no silhouette scattered at "
             "random; *burst*: in runs of 1–3 s; *bar* / *tree*: a light rail across the "
             "knees and shins / a trunk in front of the legs on that share of the frames "
             "(in 1–3 s runs). The person is painted out of the RGB frame (or the occluder "
             "painted in) and the real segmentation decides what is missing. DCS holds its "
             "last state through a missing frame; dcs+reinit30 re-initialises by C64 every "
             "30 frames (the paper's proposed fix).", ""]
    lines += ["## All frames (dropped frames scored on what the decoder inferred): "
              "e_pose TE (no TE) / e_view TE (no TE)", "",
              "| decoder | " + " | ".join(conds) + " |", "|---|" + "---|" * len(conds)]
    for d in decs:
        cells = []
        for c in conds:
            r = by[(c, d)]
            cells.append(f"{_f(r['all_e_pose_te'])} ({_f(r['all_e_pose_no_te'])}) / "
                         f"{_f(r['all_e_view_te'])} ({_f(r['all_e_view_no_te'])})")
        lines.append(f"| {d} | " + " | ".join(cells) + " |")
    lines += ["", "## Observed frames only: e_pose TE / e_view TE", "",
              "| decoder | " + " | ".join(conds) + " |", "|---|" + "---|" * len(conds)]
    for d in decs:
        lines.append(f"| {d} | " + " | ".join(
            f"{_f(by[(c, d)]['e_pose_te'])} / {_f(by[(c, d)]['e_view_te'])}" for c in conds) + " |")
    lines += ["", "## Dropped frames only (what was inferred there): e_pose TE / e_view TE", "",
              "| decoder | " + " | ".join(conds[1:]) + " |", "|---|" + "---|" * (len(conds) - 1)]
    for d in decs:
        lines.append(f"| {d} | " + " | ".join(
            f"{_f(by[(c, d)].get('missing_e_pose_te'))} / {_f(by[(c, d)].get('missing_e_view_te'))}"
            for c in conds[1:]) + " |")
    bc = [c for c in conds if "recovered_1s" in by[(c, decs[0])]]
    if bc:
        lines += ["", "## Recovery after each burst", "",
                  "Share of bursts after which the decoder was back on track (15 consecutive "
                  "frames right up to a transitional error) within 1 s (30 frames), median "
                  "frames to get there, and bursts scored (pooled over damage seeds; a burst "
                  "after which the clean run itself was not on track within 1 s is left out).",
                  "", "| decoder | " + " | ".join(bc) + " |", "|---|" + "---|" * len(bc)]
        for d in decs:
            cells = []
            for c in bc:
                r = by[(c, d)]
                share = r["recovered_1s"]
                cells.append(f"{_f(None if share is None else 100 * share, 0)} % "
                             f"({_f(r['recovery_median'], 0)}) of {r['bursts_scored']}")
            lines.append(f"| {d} | " + " | ".join(cells) + " |")
    lines += ["", "Missing frames per condition (the segmenter's verdict, mean over seeds): "
              + ", ".join(f"{c}: {by[(c, decs[0])]['missing']:.0f}" for c in conds), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
