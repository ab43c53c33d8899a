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

from hmmgait import metrics                                    # noqa: E402
from hmmgait.atomic import write_text                          # noqa: E402
from hmmgait.decode import registry                            # noqa: E402
from hmmgait.decode.scores import precompute_scores            # noqa: E402
from hmmgait.evaluation import recovery_frames                 # noqa: E402
from hmmgait.pipeline import extract_features                  # noqa: E402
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", help="bank folder (default: the default bank, trained if needed)")
    ap.add_argument("--seed", type=int, default=100, help="scenario seed (demo's test seed)")
    ap.add_argument("--damage-seed", type=int, default=0)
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
        from hmmgait.workflow import default_bank
        bank = default_bank(progress=False)
    result = generate("s2", height=10, seed=args.seed, frames=args.frames, rgb=True,
                      progress=False)
    result.frames = np.asarray(result.frames)
    true = np.asarray(result.labels["state"], np.int64)
    clean = extract_features(result.frames, progress=False)
    print(f"[dropout] s2 h=10 seed {args.seed}: {len(result)} frames, "
          f"{int(clean.missing.sum())} missing when clean ({time.perf_counter() - t0:.0f} s)")
    clean_pred = None
    records = []
    for label, kind, rate in CONDITIONS:
        fs, hit = condition_features(clean, result, kind, rate, args.damage_seed)
        preds = run_decoders(bank, fs, args.seed)
        if clean_pred is None:
            clean_pred = preds
        runs = occlusion.bursts(hit) if kind not in (None, "random") else []
        for name, states in preds.items():
            err = metrics.error_rates(true, states, fs.missing)
            allf = metrics.error_rates(true, states, None)
            rec = {"condition": label, "damage": kind or "none", "rate": rate,
                   "decoder": name, "frames": err["frames"], "damaged": int(hit.sum()),
                   "missing": err["missing"],
                   "damaged_but_observed": int((hit & ~fs.missing).sum())}
            for k in ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te"):
                rec[k] = err[k]
                rec[f"missing_{k}"] = err.get(f"missing_{k}")
                rec[f"all_{k}"] = allf[k]
            rec["pose_changes"] = int(np.count_nonzero(np.diff(states % 8)))
            if runs:
                rs, ok = [], []
                for a, b in runs:
                    if b >= len(true) - 15:
                        continue
                    base_r = _on_track_after(true, clean_pred[name], b)
                    if base_r is None or base_r > ON_TRACK:
                        continue         # the clean run was not on track here either
                    r = _on_track_after(true, states, b)
                    rs.append(r)
                    ok.append(r is not None and r <= ON_TRACK)
                finite = [r for r in rs if r is not None]
                rec["bursts"] = len(runs)
                rec["bursts_scored"] = len(rs)
                rec["recovered_1s"] = float(np.mean(ok)) if ok else None
                rec["recovery_median"] = float(np.median(finite)) if finite else None
                rec["recovery_max"] = int(max(finite)) if finite else None
                rec["never_recovered"] = int(sum(r is None for r in rs))
            records.append(rec)
        print(f"[dropout] {label}: {int(fs.missing.sum())} missing "
              f"({int(hit.sum())} damaged) — " + ", ".join(
                  f"{r['decoder']} {r['all_e_pose_te']:.1f}/{r['all_e_view_te']:.1f}"
                  for r in records[-len(preds):]), flush=True)
    meta = {"scenario": "s2", "height": 10, "seed": args.seed, "damage_seed": args.damage_seed,
            "frames": len(result), "bank": args.models or "default bank",
            "command": "python3 experiments/dropout.py " + " ".join(argv or sys.argv[1:]),
            "seconds": time.perf_counter() - t0}
    write_text(args.json, json.dumps({"meta": meta, "results": records}, indent=1))
    write_text(args.md, markdown(records, meta))
    print(f"[dropout] done in {meta['seconds']:.0f} s → {args.json}, {args.md}")
    return 0


def _f(v, nd=1):
    return "–" if v is None else f"{v:.{nd}f}"


def markdown(records, meta) -> str:
    lines = [f"# Dropout and occlusion: s2 (circle), h = {meta['height']} m, seed {meta['seed']}, "
             f"{meta['frames']} frames, {meta['bank']}", "",
             f"Produced by `{meta['command']}` ({meta['seconds']:.0f} s).", "",
             "e_pose / e_view in % with transitional errors counted (TE, the strict figure) "
             "and forgiven (no TE). *obs*: frames that kept an observation; *all*: every frame "
             "(dropped frames scored on what the decoder inferred for them). "
             "*recov ≤1 s*: share of bursts after which the decoder was back on track "
             "(15 frames right up to TE) within 30 frames, over bursts where the clean run was; "
             "*median*: median frames to recover.", ""]
    conds = list(dict.fromkeys(r["condition"] for r in records))
    decs = list(dict.fromkeys(r["decoder"] for r in records))
    by = {(r["condition"], r["decoder"]): r for r in records}
    lines += ["## e_pose / e_view, all frames, TE (no TE)", "",
              "| decoder | " + " | ".join(conds) + " |",
              "|---|" + "---|" * len(conds)]
    for d in decs:
        cells = []
        for c in conds:
            r = by[(c, d)]
            cells.append(f"{_f(r['all_e_pose_te'])} ({_f(r['all_e_pose_no_te'])}) / "
                         f"{_f(r['all_e_view_te'])} ({_f(r['all_e_view_no_te'])})")
        lines.append(f"| {d} | " + " | ".join(cells) + " |")
    lines += ["", "## e_pose / e_view on the observed frames only, TE", "",
              "| decoder | " + " | ".join(conds) + " |", "|---|" + "---|" * len(conds)]
    for d in decs:
        lines.append(f"| {d} | " + " | ".join(
            f"{_f(by[(c, d)]['e_pose_te'])} / {_f(by[(c, d)]['e_view_te'])}" for c in conds) + " |")
    bc = [c for c in conds if "recovered_1s" in by[(c, decs[0])]]
    if bc:
        lines += ["", "## Recovery after bursts: recov ≤1 s (median frames)", "",
                  "| decoder | " + " | ".join(bc) + " |", "|---|" + "---|" * len(bc)]
        for d in decs:
            cells = []
            for c in bc:
                r = by[(c, d)]
                share = r["recovered_1s"]
                cells.append(f"{_f(None if share is None else 100 * share, 0)} % "
                             f"({_f(r['recovery_median'], 0)}) of {r['bursts_scored']}")
            lines.append(f"| {d} | " + " | ".join(cells) + " |")
    lines += ["", "Missing frames per condition (the segmenter's verdict on the damaged "
              "frames): " + ", ".join(f"{c}: {by[(c, decs[0])]['missing']}" for c in conds), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
