"""Frame dropout and occlusion 0–50 %: how each decoder degrades when the person disappears or is partly hidden.

Question: on scenario 2 (circle, h = 10 m) with the default bank, what
happens to e_pose / e_view when 10 %, 30 % or 50 % of the frames have no
silhouette — scattered at random, or in bursts of 1–3 s — and when a light
bar (fence rail) or tree trunk hides the legs on 30 % of the frames (in
bursts)?  Do the soft decoders recover after a burst, and what does DCS do?

Set-up: the standard bed's scenario (s2 h = 10 m, 787 frames), scenario
seed 0 and damage seed 0 only (one run per condition: this experiment
re-renders RGB and re-segments every damaged frame, so it is kept small;
``--seeds`` / ``--damage-seeds`` widen it).  Every condition is applied to
the rendered RGB frames (:mod:`hmmgait.synth.occlusion`) and goes through
the real segmentation and HOG, so a dropped frame is missing because the
segmenter found no person, not because we said so.  Frames are independent
in the pipeline, so only the damaged frames are re-segmented; the rest
reuse the clean features.  Every registered decoder runs, plus
``dcs+reinit30`` (DCS re-initialised by C64 every 30 frames, the paper's
proposed fix).

Figures (percentages, as the paper): ``e_*`` over the frames that still had
an observation, ``missing_e_*`` over the dropped frames (what the decoder
inferred there: DCS holds its last state), ``all_e_*`` over every frame.
``recovery`` — after each burst, frames until 15 consecutive predictions
are right up to a transitional error (pose and view each within one);
``recovered_1s`` — the fraction of bursts after which that took ≤ 30
frames (1 s); a burst after which the clean run itself was not on track
within 1 s is not counted.

Answer (run of 2026-12-16 on scenario seed 0, damage seeds 0 and 1 — two
runs per condition, so no spread is given; e_pose / e_view with TE, %,
over every frame): the smoothers and the particle filters degrade
gracefully, DCS and hmm-viterbi do not.  Clean: dcs 18.0 / 8.1,
hmm-smooth 14.7 / 6.1, pf-heading 8.1 / 5.3.  With 50 % of the frames
dropped in 1–3 s bursts: dcs 60.5 / 18.4, c64 55.0 / 17.7, hmm-viterbi
51.1 / 22.5, against hmm-smooth 23.8 / 18.5, hmm-filter 25.7 / 16.4,
cond-smooth 28.8 / 13.2 (it reads each frame's C64 since the
decoder change; 31.6 / 18.2 before), pf 37.8 / 15.1 and pf-heading 17.3 /
19.6.  The
difference is what a decoder infers inside a burst: e_pose on the dropped
frames is 88 % for dcs (it holds its last state) and 87 % for hmm-viterbi
(the MAP path stays put where nothing is observed) but 34 % for
hmm-smooth and 26 % for pf-heading, which keep walking.  On the frames
that still have an observation the soft decoders stay at their clean
figures (burst 50 %: hmm-smooth 14.1, hmm-viterbi 14.8, pf-heading 8.5),
DCS does not (33.1: lost after some bursts).  Random (scattered) 50 %
dropout costs little: hmm-smooth 17.7 / 5.5, pf-heading 10.9 / 8.3, dcs
35.8 / 7.4.  After a burst, the soft decoders are back on track within
1 s after 100 % of the bursts (hmm-viterbi 93 %), dcs after 73 %.  The
partial occluders are worse than dropping the frame: a bar across the
shins on 30 % of the frames (only 44 frames end up missing, the rest are
damaged silhouettes) gives dcs 58.1 / 48.2, hmm-smooth 34.4 / 27.2,
pf-heading 19.6 / 22.4; a trunk (30 %) dcs 45.7 / 25.6, hmm-smooth
23.0 / 9.1, pf-heading 11.1 / 6.7.  The paper's fix, dcs re-initialised
by C64 every 30 frames, helps against occluders (bar 45.2 / 33.3, tree
36.8 / 19.6) but not against dropout (random 50 %: 40.1 / 10.2, worse
than plain dcs; burst 50 %: 59.9 / 22.5).  One scenario seed only: the
run re-renders and re-segments the frames (155–193 s per damage seed on a
busy machine; the re-run with the current decoders took 103 s with 2
workers).
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments._common import (  # noqa: E402
    BED, bed_args, command_line, header_answer,
    header_question, mean_spread, parser, run_tasks,
    write_outputs)
from hmmgait.evaluation import metrics                                    # noqa: E402
from hmmgait.decode import registry                                       # noqa: E402
from hmmgait.run.streaming import score_features                          # noqa: E402
from hmmgait.evaluation.scenarios import recovery_frames                  # noqa: E402
from hmmgait.synth import occlusion                                       # noqa: E402

NAME = "dropout"
DECODERS = ("dcs", "c64", "hmm-viterbi", "hmm-smooth", "hmm-filter", "hmm-lag",
            "cond-viterbi", "cond-smooth", "beam", "pf", "pf-heading")
# DCS with the paper's proposed fix: re-initialise by C64 every 30 frames
VARIANTS = {"dcs+reinit30": ("dcs", {"reinit_every": 30})}
RATES = (0.1, 0.3, 0.5)
CONDITIONS = ([("clean", None, 0.0)]
              + [(f"random {int(r * 100)}%", "random", r) for r in RATES]
              + [(f"burst {int(r * 100)}%", "burst", r) for r in RATES]
              + [("bar 30%", "bar", 0.3), ("tree 30%", "tree", 0.3)])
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
    from hmmgait.run.pipeline import extract_features

    if kind is None:
        return clean, np.zeros(clean.n_frames, bool)
    hit, make = damaged(result, kind, rate, seed)
    idx = np.flatnonzero(hit)
    sub = extract_features(np.stack([make(int(t)) for t in idx]), progress=False)
    feats, miss = clean.features.copy(), clean.missing.copy()
    feats[idx], miss[idx] = sub.features, sub.missing
    return replace(clean, features=feats, missing=miss), hit


def run_decoders(bank, fs, seed):
    """{decoder: (T,) states}: every decoder on one scoring pass (a score source
    is never modified by a decoder, so one serves them all)."""
    base = score_features(bank, fs.features, fs.missing).to_scores(bank.state_space)
    out = {}
    runs = [(n, n, {}) for n in DECODERS] + [(k, n, o) for k, (n, o) in VARIANTS.items()]
    for key, name, opts in runs:
        # the source's frame rate, as decode_and_score gives it (the HMM prior uses it)
        dec = registry.decode(name, base, seed=seed, fps=fs.fps, **opts)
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


def task(seed: int, frames: int, damage_seed: int, conditions) -> list:
    """Every condition × decoder on one scenario seed and one damage seed.

    ``conditions``: ``[[label, kind or None, rate], …]``.  Renders the
    scenario with RGB (the damage is painted into the frames), extracts the
    clean features once and re-segments only the damaged frames.
    """
    from hmmgait.run.pipeline import extract_features
    from hmmgait.sweep.scored import default_models
    from hmmgait.synth.scenarios import generate

    t0 = time.perf_counter()
    bank, _ = default_models("hog")
    scenario, height, _ = BED
    result = generate(scenario, height=height, seed=int(seed), frames=int(frames), rgb=True,
                      progress=False)
    result.frames = np.asarray(result.frames)
    true = np.asarray(result.labels["state"], np.int64)
    clean = extract_features(result.frames, progress=False)
    clean_pred = None
    records = []
    for label, kind, rate in conditions:
        if kind is None and clean_pred is not None:
            continue
        fs, hit = condition_features(clean, result, kind, rate, int(damage_seed))
        preds = run_decoders(bank, fs, int(seed))
        if kind is None:
            clean_pred = preds
        if clean_pred is None:                 # the recoveries compare with the clean run
            clean_pred = run_decoders(bank, clean, int(seed))
        for name, states in preds.items():
            rec = score(true, states, fs.missing, hit, kind, clean_pred[name])
            rec.update(condition=label, damage=kind or "none", rate=float(rate),
                       damage_seed=int(damage_seed), seed=int(seed), decoder=name)
            records.append(rec)
    records.append({"condition": "_timing", "seconds": time.perf_counter() - t0,
                    "seed": int(seed), "damage_seed": int(damage_seed)})
    return records


def _f(v, nd=1):
    return "–" if v is None else f"{v:.{nd}f}"


def aggregate(records):
    """{(condition, decoder): mean figures over damage seeds, recoveries pooled}."""
    groups = {}
    for r in records:
        groups.setdefault((r["condition"], r["decoder"]), []).append(r)
    out = {}
    for key, rs in groups.items():
        agg = {"n_runs": len(rs), "missing": float(np.mean([r["missing"] for r in rs]))}
        for k in ("all_e_pose_te", "all_e_view_te"):
            agg[f"{k}_spread"] = mean_spread([r[k] for r in rs])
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
    lines = ["## Details", "",
             f"Scenario seeds {meta['seeds']}, damage seeds {meta['damage_seeds']}: every "
             "figure is the mean over the runs (the clean run once per scenario seed), "
             "recoveries pooled.", "",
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


def table_rows(by, conds, decs) -> list:
    """The headline table: one row per condition × decoder."""
    rows = []
    for c in conds:
        for d in decs:
            r = by[(c, d)]
            rows.append({"condition": c, "decoder": d, "missing": r["missing"],
                         "all_e_pose_te": r["all_e_pose_te_spread"],
                         "all_e_view_te": r["all_e_view_te_spread"],
                         "e_pose_te": r["e_pose_te"], "e_view_te": r["e_view_te"],
                         "missing_e_pose_te": r.get("missing_e_pose_te"),
                         "recovered_1s": (None if r.get("recovered_1s") is None
                                          else 100.0 * r["recovered_1s"]),
                         "recovery_median": r.get("recovery_median")})
    return rows


def figure(by, conds, decs):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    shown = [d for d in ("dcs", "dcs+reinit30", "c64", "hmm-viterbi", "hmm-smooth",
                         "cond-smooth", "pf", "pf-heading") if d in decs]
    for ax, kind in ((axes[0], "random"), (axes[1], "burst")):
        cs = ["clean"] + [c for c in conds if c.startswith(kind)]
        x = [0.0] + [float(c.split()[1].rstrip("%")) for c in cs[1:]]
        for d in shown:
            ax.plot(x, [by[(c, d)]["all_e_pose_te"] for c in cs], marker="o", label=d)
        ax.set_title(f"{kind} dropout: e_pose (TE) over all frames")
        ax.set_xlabel("frames without a person (%)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("e_pose TE % (every frame)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    return fig


def answer_text(by, conds, decs) -> str:
    parts = []
    for d in ("dcs", "dcs+reinit30", "c64", "hmm-viterbi", "hmm-smooth", "cond-smooth", "pf",
              "pf-heading"):
        if d not in decs:
            continue
        cells = [f"{c} {by[(c, d)]['all_e_pose_te']:.1f}/{by[(c, d)]['all_e_view_te']:.1f}"
                 for c in conds if c in ("clean", "random 50%", "burst 30%", "burst 50%",
                                         "bar 30%", "tree 30%")]
        rec = by.get(("burst 50%", d), {}).get("recovered_1s")
        if rec is not None:
            cells.append(f"back on track within 1 s after {100 * rec:.0f} % of the 50 % bursts")
        parts.append(f"{d}: " + ", ".join(cells))
    return "e_pose/e_view TE % over every frame: " + "; ".join(parts) + "."



def main(argv=None) -> int:
    from hmmgait.sweep import Task

    p = parser(__doc__)
    p.set_defaults(seeds="0")
    p.add_argument("--damage-seeds", default="0",
                   help="seeds of the damage (which frames, trunk offsets); figures are "
                        "averaged over them, recoveries pooled (default 0)")
    p.add_argument("--from-json", metavar="FILE", default=None,
                   help="rewrite the outputs from a previous run's JSON (its records and "
                        "set-up) without running anything: for an edited header")
    args = p.parse_args(argv)
    bed = bed_args(args)
    try:
        dseeds = [int(v) for v in str(args.damage_seeds).split(",") if v.strip()]
    except ValueError:
        raise SystemExit(f"--damage-seeds must be comma-separated integers, got "
                         f"{args.damage_seeds!r}")
    if not dseeds:
        raise SystemExit("--damage-seeds is empty")
    if args.from_json:
        return rewrite(args, Path(args.from_json))
    conditions = CONDITIONS
    if args.quick:
        dseeds = dseeds[:1]
        conditions = [c for c in CONDITIONS if c[0] in ("clean", "random 30%", "burst 30%")]
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task", {"seed": s, "frames": bed["frames"],
                                               "damage_seed": ds,
                                               "conditions": [list(c) for c in conditions]},
                  label=f"seed {s} damage {ds}")
             for s in bed["seeds"] for ds in dseeds]
    out = [r for rs in run_tasks(tasks, args, NAME) for r in rs]
    timing = [r for r in out if r["condition"] == "_timing"]
    records = [r for r in out if r["condition"] != "_timing"]
    meta = {"scenario": BED[0], "height": BED[1], "seeds": bed["seeds"],
            "damage_seeds": dseeds, "frames": bed["frames"], "bank": "default bank",
            "task_seconds": [t["seconds"] for t in timing],
            "seconds": time.perf_counter() - t0,
            "command": command_line(NAME, argv)}
    return write_all(args.out, NAME + ("-quick" if args.quick else ""), records, meta)


def rewrite(args, path: Path) -> int:
    """Outputs from a saved run (``--from-json``): the same records and set-up."""
    import json

    saved = json.loads(path.read_text())
    if "results" not in saved or "meta" not in saved:
        raise SystemExit(f"--from-json {path}: not a dropout.py output (no results/meta)")
    meta = {"command": saved.get("command", ""), **saved["meta"]}
    return write_all(args.out, saved["experiment"], saved["results"], meta)


def write_all(out_dir, name, records, meta) -> int:
    """Aggregate ``records`` and write JSON + Markdown + PNG (returns 0)."""
    from hmmgait.util.atomic import write_text

    by = aggregate(records)
    conds = list(dict.fromkeys(r["condition"] for r in records))
    decs = list(dict.fromkeys(r["decoder"] for r in records))
    measured = answer_text(by, conds, decs)
    setup = (f"{meta['scenario']} h = {meta['height']:g} m, {meta['frames']} frames, scenario "
             f"seeds {meta['seeds']}, damage seeds {meta['damage_seeds']} (mean over the runs; "
             "with one run, no spread); default HOG bank. *all*: every frame, dropped ones scored on what the "
             "decoder inferred; *obs*: frames that kept an observation; *dropped*: the "
             "dropped frames only; *on track ≤ 1 s*: % of bursts after which the decoder "
             "was back on track within 30 frames; *median*: frames to get there.")
    paths = write_outputs(
        out_dir, name,
        question=header_question(__doc__),
        setup=setup,
        answer=header_answer(__doc__) + " Measured: " + measured,
        rows=table_rows(by, conds, decs),
        columns=["condition", "decoder", "missing", "all_e_pose_te", "all_e_view_te",
                 "e_pose_te", "e_view_te", "missing_e_pose_te", "recovered_1s",
                 "recovery_median"],
        headers=["condition", "decoder", "missing frames", "e_pose all", "e_view all",
                 "e_pose obs", "e_view obs", "e_pose dropped", "on track ≤ 1 s %", "median"],
        figure=figure(by, conds, decs),
        extra={"meta": meta, "results": records, "command": meta["command"]})
    # the detailed tables (TE and no TE, observed / dropped frames, recoveries)
    write_text(paths["md"], paths["md"].read_text() + "\n" + markdown(records, meta))
    print(measured)
    print(f"[{NAME}] {meta['seconds']:.0f} s (run)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
