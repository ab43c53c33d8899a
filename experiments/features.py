"""HOG vs CNN features: which front end gives the lower error, for DCS and the soft decoders?

Question: with the same segmentation, the same ECOC SVM banks on the same
training preset, and the same decoders, do the CNN features (hmmgait's own
small CNN trained on the ``train`` preset's RGB person crops, penultimate
layer → one-versus-all ECOC SVMs) beat the silhouette HOG features, with
and without transitional errors — and what do they cost (training the
CNN bank once, scoring per frame)?

Set-up: s1 (straight walk, h = 2 m, 250 frames), s2 (circle, h = 10 m, 787
frames) and s3 (figure 8, h = 10 m, 1652 frames), seeds 0, 1, 2, features
"hog" and "cnn", perspective off; the scored scenarios are the same cache
entries as ``hmmgait repro``'s Table 2.  Decoders: c64 (reference), dcs
and the soft decoders (hmm-viterbi, hmm-smooth, hmm-filter, cond-viterbi,
cond-smooth, beam, pf, pf-heading).  e_* in %, mean ± sd over seeds.  The
CNN bank's training time is measured before the sweep (``cnn_bank_seconds``;
"loaded" if it was already in the model cache, and the time then includes
any wait on another process training it); ``scenario_seconds`` is the time
to render and score a scenario (or load it from the cache).

Answer (run of 2026-12-16, s1, s2 and s3, 3 seeds each; e_pose / e_view
with TE, %, mean ± sd): HOG has the lower e_pose for every decoder on all
three scenarios, and the lower or equal e_view.  s1: dcs HOG 6.3 ± 2.2 /
0.0 vs CNN 14.8 ± 2.0 / 10.1 ± 4.2, hmm-viterbi 6.5 / 0.0 vs 23.9 / 0.4,
pf-heading 4.0 / 0.0 vs 13.7 / 0.0, c64 8.9 / 0.0 vs 51.9 / 20.4.  s2: dcs
21.1 ± 7.5 / 9.0 ± 2.6 vs 32.1 ± 4.4 / 14.7 ± 3.9, hmm-smooth 14.3 / 5.6 vs
24.9 / 7.5, pf-heading 8.0 / 4.5 vs 11.7 / 5.8.  s3: dcs 19.5 ± 2.5 / 8.6 ±
2.4 vs 38.6 ± 11.8 / 19.6 ± 12.2, hmm-smooth 15.7 / 5.3 vs 26.9 / 8.8,
pf-heading 8.6 / 4.9 vs 11.3 / 7.7.  Forgiving transitional errors, most of
the CNN's extra pose errors vanish for the soft decoders (hmm-viterbi
no-TE: s1 0.1 %, s2 2.3 %, s3 3.6 %) but not for c64 (s1 34.0, s2 14.3, s3
18.7 %): the CNN bank is off by one pose, not lost.  The soft decoders'
gain over DCS survives the feature change on s2 and s3 (CNN: hmm-smooth
−7.2 and −11.7, pf-heading −20.3 and −27.3 points of e_pose; e_view s2 14.7
→ 7.5 / 5.8, s3 19.6 → 8.8 / 7.7), while on s1 DCS beats the HMMs in e_pose
with CNN (14.8 vs 23.9) and loses in e_view (10.1 vs 0.4).  Now that they
read each frame's C64, cond-viterbi and cond-smooth no longer break with
CNN (s2 22.6 / 8.0 and 22.0 / 8.1, previously 58.8 / 49.3 and 35.7 / 11.0;
s3 27.1 / 10.0 and 26.1 / 9.7): cond-smooth is the best CNN decoder after
pf-heading on s2 and s3.  The C4-only beam still breaks with CNN (s2 46.3 /
29.1, s3 60.1 / 44.3; not investigated — likely the one-versus-all C4s'
probabilities make poor transition rows).  The paper's CNN column is not
ours: it used AlexNet/ImageNet features, ours is the small built-in CNN.
Cost: the CNN bank (hmmgait's CNN trained on the ``train`` preset, then the
SVMs) was trained by another process into the shared model cache between
08:00:07 and 08:14:37 UTC (the cache folder's lock and bank files), 14.5
min wall on the shared, loaded machine; loading it took 7 s in this run.
s1 and s2 came from the score cache; rendering and scoring s3 (1652 frames)
took 184 ± 16 s per seed with HOG and 56 ± 6 s with CNN, and the whole run
751 s.  The CNN bank runs far fewer binary SVMs (s2: c64 64, dcs 4.1 per
frame vs 2016 and 8.6 with HOG).
"""
from __future__ import annotations

from pathlib import Path
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments._common import (  # noqa: E402
    bed_args, header_answer,
    header_question, mean_spread, parser, run_tasks,
    finish)

NAME = "features"
#: scenario → (height m, frames) as the paper's Table 2
SCENARIOS = {"s1": (2.0, 250), "s2": (10.0, 787), "s3": (10.0, 1652)}
FEATURES = ("hog", "cnn")
DECODERS = ("c64", "dcs", "hmm-viterbi", "hmm-smooth", "hmm-filter", "cond-viterbi",
            "cond-smooth", "beam", "pf", "pf-heading")
FIGURES = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te")


def task(scenario: str, height: float, frames: int, features: str, seed: int,
         decoders=DECODERS) -> list:
    """Every decoder on one scored scenario (rendered and scored on first use)."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    t0 = time.perf_counter()
    prepared = scored_scenario(scenario, height=float(height), seed=int(seed),
                               frames=int(frames), perspective="off", features=features)
    scenario_seconds = time.perf_counter() - t0
    bank, _ = default_models(features)
    recs, _, _ = decode_and_score(prepared, bank, list(decoders), {}, seed=int(seed))
    return [{"scenario": scenario, "height": float(height), "frames": int(frames),
             "features": features, "seed": int(seed), "decoder": r["decoder"],
             "missing": r["missing"], "scenario_seconds": scenario_seconds,
             "binary_evaluations_per_frame": r["binary_evaluations_per_frame"],
             **{k: r[k] for k in FIGURES}} for r in recs]


def cnn_bank_time() -> dict:
    """Load (or train into the cache) the CNN default bank; how long it took."""
    from hmmgait.run.cnn_workflow import default_cnn_models  # noqa: F401 (import cost apart)
    from hmmgait.run.workflow import code_fingerprint, default_cache_dir
    from hmmgait.sweep.scored import default_models

    cached = (default_cache_dir() / f"bank-cnn-seed0-{code_fingerprint()}").is_dir()
    t0 = time.perf_counter()
    default_models("cnn")
    return {"cnn_bank_seconds": time.perf_counter() - t0,
            "cnn_bank": "loaded (already cached)" if cached else "trained"}


def aggregate(rows) -> list:
    keys = list(dict.fromkeys((r["scenario"], r["decoder"], r["features"]) for r in rows))
    out = []
    for s, d, f in keys:
        rs = [r for r in rows if (r["scenario"], r["decoder"], r["features"]) == (s, d, f)]
        out.append({"scenario": s, "frames": rs[0]["frames"], "decoder": d, "features": f,
                    "seeds": [r["seed"] for r in rs],
                    **{k: mean_spread([r[k] for r in rs]) for k in FIGURES},
                    "svm_per_frame": mean_spread([r["binary_evaluations_per_frame"]
                                                  for r in rs]),
                    "scenario_seconds": mean_spread([r["scenario_seconds"] for r in rs])})
    return out


def figure(agg):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    scenarios = list(dict.fromkeys(a["scenario"] for a in agg))
    decoders = list(dict.fromkeys(a["decoder"] for a in agg))
    by = {(a["scenario"], a["decoder"], a["features"]): a for a in agg}
    fig, axes = plt.subplots(2, len(scenarios), figsize=(4.5 * len(scenarios), 6.5),
                             squeeze=False, sharey="row")
    x = np.arange(len(decoders))
    for j, s in enumerate(scenarios):
        for i, key in enumerate(("e_pose_te", "e_view_te")):
            ax = axes[i, j]
            for k, (f, off) in enumerate((("hog", -0.2), ("cnn", 0.2))):
                vals = [by.get((s, d, f), {}).get(key, {}).get("mean") for d in decoders]
                sds = [by.get((s, d, f), {}).get(key, {}).get("sd") for d in decoders]
                ax.bar(x + off, [v or 0 for v in vals], 0.4, yerr=[v or 0 for v in sds],
                       label=f.upper(), capsize=2)
            ax.set_title(f"{s}: {key.replace('_te', '')} (TE)")
            ax.set_xticks(x, decoders, rotation=45, ha="right", fontsize=7)
            ax.grid(alpha=0.3, axis="y")
    axes[0, 0].set_ylabel("error % (mean ± sd over seeds)")
    axes[1, 0].set_ylabel("error % (mean ± sd over seeds)")
    axes[0, 0].legend()
    fig.tight_layout()
    return fig


def answer_text(agg, timing) -> str:
    by = {(a["scenario"], a["decoder"], a["features"]): a for a in agg}
    parts = []
    for s in dict.fromkeys(a["scenario"] for a in agg):
        cells = []
        for d in ("dcs", "hmm-viterbi", "cond-smooth", "pf-heading"):
            h, c = by.get((s, d, "hog")), by.get((s, d, "cnn"))
            if h is None or c is None:
                continue
            cells.append(f"{d} HOG {h['e_pose_te']['mean']:.1f}/{h['e_view_te']['mean']:.1f} "
                         f"vs CNN {c['e_pose_te']['mean']:.1f}/{c['e_view_te']['mean']:.1f}")
        parts.append(f"{s}: " + ", ".join(cells))
    return ("e_pose/e_view TE %: " + "; ".join(parts)
            + f". CNN bank {timing['cnn_bank']} in {timing['cnn_bank_seconds']:.0f} s.")



def main(argv=None) -> int:
    from hmmgait.sweep import Task

    p = parser(__doc__)
    p.add_argument("--scenarios", default=",".join(SCENARIOS),
                   help="comma-separated subset of s1,s2,s3 (default all three)")
    args = p.parse_args(argv)
    bed = bed_args(args)
    names = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    bad = [s for s in names if s not in SCENARIOS]
    if bad or not names:
        raise SystemExit(f"--scenarios must be a subset of {','.join(SCENARIOS)}, got "
                         f"{args.scenarios!r}")
    if args.quick:
        names = names[:1]
    t0 = time.perf_counter()
    timing = cnn_bank_time()
    print(f"[{NAME}] CNN bank {timing['cnn_bank']}: {timing['cnn_bank_seconds']:.0f} s",
          flush=True)
    cap = bed["frames"] if (args.quick or args.frames is not None) else None
    tasks = [Task(f"experiments.{NAME}:task",
                  {"scenario": s, "height": SCENARIOS[s][0],
                   "frames": SCENARIOS[s][1] if cap is None else min(cap, SCENARIOS[s][1]),
                   "features": f, "seed": seed},
                  label=f"{s} {f} seed {seed}")
             for s in names for f in FEATURES for seed in bed["seeds"]]
    rows = [r for rs in run_tasks(tasks, args, NAME) for r in rs]
    agg = aggregate(rows)
    measured = answer_text(agg, timing)
    seconds = time.perf_counter() - t0
    setup = (", ".join(f"{s} (h = {SCENARIOS[s][0]:g} m, {agg_frames(agg, s)} frames)"
                       for s in names)
             + f"; seeds {bed['seeds']}; features HOG and CNN (the built-in CNN), default "
               "banks, perspective off; e_* in %, mean ± sd over seeds; SVMs/frame = binary "
               "learners evaluated per frame; scenario s = render + score (or cache load) "
               "per scenario.")
    finish(args.out, NAME + ("-quick" if args.quick else ""), argv, seconds,
           question=header_question(__doc__),
           setup=setup, answer=header_answer(__doc__) + " Measured: " + measured,
           rows=agg,
           columns=["scenario", "decoder", "features", "e_pose_te", "e_pose_no_te",
                    "e_view_te", "e_view_no_te", "svm_per_frame", "scenario_seconds"],
           headers=["scenario", "decoder", "features", "e_pose TE", "e_pose no TE",
                    "e_view TE", "e_view no TE", "SVMs/frame", "scenario s"],
           figure=figure(agg),
           extra={**timing, "per_seed": rows}, printed=measured)
    return 0


def agg_frames(agg, scenario):
    return next(a["frames"] for a in agg if a["scenario"] == scenario)


if __name__ == "__main__":
    sys.exit(main())
