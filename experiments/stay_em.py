"""HMM stay probability and EM adaptation on an unlabelled video (and a cadence mismatch).

Question: how sensitive are the HMM decoders to the graph prior's stay
probability p_stay (P(same pose next frame), by default 1 − 8·1 Hz / 30 fps
≈ 0.733), and does Baum–Welch on the video itself (``em_iters``; it reads
only the C64 scores, never a label) find the walker's own p_stay and repair
a wrong prior — including a walker whose cadence per frame is twice what
the prior assumes?

Set-up: the standard bed (s2, circle r = 5 m, h = 10 m, 787 frames,
scenario seeds 0, 1, 2), default HOG bank.  (a) p_stay ∈ {0.5, 0.6, 0.7,
0.733, 0.8, 0.9, 0.95} for hmm-smooth, hmm-viterbi and cond-viterbi;
(b) em_iters ∈ {0, 5, 20} for hmm-smooth and hmm-viterbi from a prior of
p_stay 0.5, 0.733 and 0.95; (c) cadence mismatch: every second frame of the
same videos (394 frames, still read as 30 fps, so the walker advances twice
as many poses per frame as the 1 Hz prior says), decoded with the default
prior, with EM (5, 20 iterations) and with the right prior
(``cadence_hz=2``, i.e. the cadence the prior must assume at the frame rate
it is told).  ``true_p_stay``: the fraction of true frame-to-frame moves that
keep the state (from the labels, for comparison only); ``fitted_p_stay``:
what EM ended with.  Figures: e_pose / e_view in % with transitional
errors (TE), mean ± sd over seeds.

Answer (run on the full bed, 787 frames × 3 seeds): with the calibrated C64
the HMM decoders are insensitive to p_stay — hmm-smooth 14.2–14.3 ± 0.8 /
5.6 ± 0.7 and hmm-viterbi 14.6–14.7 ± 1.0 / 5.2 ± 1.0 (e_pose / e_view TE
%) for every p_stay from 0.5 to 0.95 — because the C64 evidence is sharp
(median gap between the two best emissions ≈ 2.2 nats on seed 0).
cond-viterbi is exactly unchanged (15.2 ± 1.3 / 5.9 ± 1.1, now that it also
reads each frame's C64): with its default prior_weight 0 the prior is read
only on missing frames (none here) and in its HMM start.  With weaker
evidence (C64 log-probabilities × 0.25) the prior matters: hmm-viterbi 14.7
at p_stay 0.5, 14.8 at 0.733, 17.4 at 0.9, 21.9 ± 5.0 at 0.95 (hmm-smooth
13.2–13.6).  EM on the video (it reads only the C64 scores, never a label)
moves p_stay from 0.5, 0.733 or 0.95 to 0.766 ± 0.008 in 5 iterations (the
walkers' own value from the labels: 0.758 ± 0.009) and repairs the bad
prior: hmm-viterbi from 0.95 with weak evidence 21.9 → 14.8.  Cadence
mismatch (every 2nd frame read as 30 fps; walker p_stay 0.520 against the
prior's 0.733): EM finds 0.532; with the calibrated C64 nothing changes
(hmm-smooth 12.6–12.7 / 5.5, hmm-viterbi 13.2–13.3 / 5.9 for the default
prior, EM or cadence_hz 2); with weak evidence hmm-viterbi goes 16.0
(default prior) → 13.2 (EM 5) / 13.3 (cadence_hz 2).  Flattening the C64
also lowered hmm-smooth's error (14.3 → 13.2): the calibrated C64 looks
over-confident.

    python experiments/stay_em.py [--workers N] [--dask ADDRESS] [--quick]
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments import _common as C                                   # noqa: E402

NAME = "stay_em"
P_STAYS = (0.5, 0.6, 0.7, None, 0.8, 0.9, 0.95)        # None: the default prior (0.733)
STAY_DECODERS = ("hmm-smooth", "hmm-viterbi", "cond-viterbi")
EM_ITERS = (0, 5, 20)
EM_FROM = (0.5, None, 0.95)
EM_DECODERS = ("hmm-smooth", "hmm-viterbi")
KEEP = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te", "recovery_frames",
        "pose_changes", "true_pose_changes")


def subsample(prepared, step: int):
    """Every ``step``-th frame of a scored PreparedScenario (labels, scores,
    boxes); the frame rate it reports is unchanged (that is the mismatch)."""
    from dataclasses import replace

    from hmmgait.errors import HmmgaitError

    step = int(step)
    if step < 1:
        raise HmmgaitError(f"step must be ≥ 1, got {step}")
    if step == 1:
        return prepared
    sv = prepared.scored
    a = sv.arrays
    arrays = replace(a, **{k: (None if getattr(a, k) is None else np.asarray(getattr(a, k))[::step])
                           for k in ("c4_loss", "c4_log_proba", "c64_loss", "c64_log_proba",
                                     "missing")})
    scored = replace(sv, arrays=arrays, frame_numbers=np.asarray(sv.frame_numbers)[::step],
                     reasons=list(sv.reasons)[::step], bboxes=list(sv.bboxes)[::step],
                     images={})
    labels = {k: np.asarray(v)[::step] for k, v in prepared.labels.items()}
    return replace(prepared, labels=labels, scored=scored)


def true_p_stay(states, state_space=None) -> float:
    """Fraction of frame-to-frame moves of ``states`` that keep the state."""
    s = np.asarray(states)
    if s.size < 2:
        return float("nan")
    return float(np.mean(s[1:] == s[:-1]))


def _configs(quick: bool):
    """(group, label, decoder, options) of every run on one video."""
    runs = []
    for p in (P_STAYS if not quick else (0.5, None, 0.95)):
        opts = {} if p is None else {"p_stay": p}
        for d in STAY_DECODERS:
            runs.append(("p_stay", f"p_stay {'0.733 (default)' if p is None else p}", d, opts))
    for p0 in (EM_FROM if not quick else (0.5,)):
        for n in (EM_ITERS if not quick else (0, 5)):
            opts = {"em_iters": n} | ({} if p0 is None else {"p_stay": p0})
            for d in EM_DECODERS:
                runs.append(("em", f"from {'0.733' if p0 is None else p0}, em {n}", d, opts))
    return runs


MISMATCH = (("default prior", {}), ("em 5", {"em_iters": 5}), ("em 20", {"em_iters": 20}),
            ("cadence_hz 2", {"cadence_hz": 2.0}))


def flatten(prepared, factor: float):
    """``prepared`` with its C64 log-probabilities multiplied by ``factor`` and
    renormalised (factor < 1: weaker evidence, the classifiers less sure of
    themselves; factor 1 returns ``prepared`` itself).  Losses and C4s are
    left alone: only the HMM's emissions change."""
    from dataclasses import replace

    from scipy.special import log_softmax

    factor = float(factor)
    if factor == 1.0:
        return prepared
    if not (np.isfinite(factor) and factor > 0):
        from hmmgait.errors import HmmgaitError
        raise HmmgaitError(f"flatten factor must be > 0, got {factor}")
    a = prepared.scored.arrays
    lp = np.asarray(a.c64_log_proba, float)
    arrays = replace(a, c64_log_proba=log_softmax(factor * lp, axis=1))
    return replace(prepared, scored=replace(prepared.scored, arrays=arrays))


#: C64 evidence: as calibrated, and flattened (log-probabilities × 0.25)
EVIDENCE = (1.0, 0.25)


def _evidence_label(f):
    return "calibrated C64" if f == 1.0 else f"C64 log-probs ×{f:g}"


def task(seed: int, frames: int, quick: bool = False, evidence=EVIDENCE) -> list:
    """Rows ``{"group", "evidence", "config", "decoder", metrics…, "fitted_p_stay",
    "true_p_stay"}``."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.run.decoder import decoder_config
    from hmmgait.sweep.scored import default_models, scored_scenario

    base = scored_scenario(C.BED[0], C.BED[1], int(seed), int(frames))
    bank, _ = default_models("hog")
    out = []

    def run(prep, group, ev, label, dec, opts):
        (rec,), decs, _ = decode_and_score(prep, bank, [dec], {dec: dict(opts)}, seed=int(seed))
        tr = decs[dec].info.get("transitions") or {}
        # the prior the decoder was given (before any EM)
        p0 = decoder_config(dec, dict(opts), fps=prep.scored.fps).prior().p_stay
        out.append({"group": group, "evidence": _evidence_label(ev), "config": label,
                    "decoder": dec, "seed": int(seed), "frames": int(len(prep.true_states)),
                    "prior_p_stay": float(p0),
                    "fitted_p_stay": tr.get("p_stay") if opts.get("em_iters") else None,
                    "true_p_stay": true_p_stay(prep.true_states),
                    **{k: rec.get(k) for k in KEEP}})

    for ev in evidence:
        prepared = flatten(base, ev)
        for group, label, dec, opts in _configs(quick):
            if ev != 1.0 and dec == "cond-viterbi":
                continue              # reads C4s; the C64 only sets its start
            run(prepared, group, ev, label, dec, opts)
        half = subsample(prepared, 2)
        for label, opts in MISMATCH:
            for dec in EM_DECODERS:
                run(half, "cadence ×2", ev, label, dec, opts)
    return out


def summarise(results) -> list:
    groups = {}
    for rows in results:
        for r in rows:
            groups.setdefault((r["group"], r["evidence"], r["config"], r["decoder"]),
                              []).append(r)
    out = []
    for (g, ev, cfg, dec), rs in groups.items():
        row = {"group": g, "evidence": ev, "config": cfg, "decoder": dec}
        for k in ("e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te", "prior_p_stay",
                  "fitted_p_stay", "true_p_stay", "pose_changes", "true_pose_changes"):
            row[k] = C.mean_spread([r[k] for r in rs])
        # probabilities need three decimals (the table's cells have one)
        for k in ("prior_p_stay", "fitted_p_stay", "true_p_stay"):
            v = row[k]
            row[f"{k}_text"] = ("–" if v["mean"] is None else f"{v['mean']:.3f}"
                                + (f" ± {v['sd']:.3f}" if v["n"] > 1 and v["sd"] > 5e-4 else ""))
        out.append(row)
    return out


def figure(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    evs = list(dict.fromkeys(r["evidence"] for r in rows))
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8))
    ax = axes[0]
    for j, ev in enumerate(evs):
        for i, d in enumerate(STAY_DECODERS):
            rs = sorted([r for r in rows if r["group"] == "p_stay" and r["decoder"] == d
                         and r["evidence"] == ev], key=lambda r: r["prior_p_stay"]["mean"])
            if rs:
                ax.errorbar([r["prior_p_stay"]["mean"] for r in rs],
                            [r["e_pose_te"]["mean"] for r in rs],
                            yerr=[r["e_pose_te"]["sd"] for r in rs], fmt="-o" if j == 0 else "--s",
                            color=f"C{i}", capsize=3, ms=4, label=f"{d}, {ev}")
    tp = [r["true_p_stay"]["mean"] for r in rows if r["group"] == "p_stay"]
    if tp:
        ax.axvline(float(np.mean(tp)), color="k", ls=":", label="walker's p_stay (labels)")
    ax.set_xlabel("prior p_stay")
    ax.set_ylabel("e_pose TE (%)")
    ax.set_title("stay probability")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    for ax, group, title in ((axes[1], "em", "EM adaptation (no labels)"),
                             (axes[2], "cadence ×2", "cadence mismatch (every 2nd frame)")):
        rs = [r for r in rows if r["group"] == group]
        labels = list(dict.fromkeys(r["config"] for r in rs))
        x = np.arange(len(labels))
        hues = [(d, ev) for ev in evs for d in EM_DECODERS]
        w = 0.8 / len(hues)
        for i, (d, ev) in enumerate(hues):
            y = [next((r["e_pose_te"]["mean"] for r in rs if r["config"] == lab
                       and r["decoder"] == d and r["evidence"] == ev), np.nan) for lab in labels]
            ax.bar(x + (i - (len(hues) - 1) / 2) * w, y, width=w, label=f"{d}, {ev}")
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=35, ha="right", fontsize=7)
        ax.set_ylabel("e_pose TE (%)")
        ax.set_title(title)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return fig


def answer_text(rows) -> str:
    f = lambda v: "–" if v is None or v.get("mean") is None else f"{v['mean']:.1f}"   # noqa
    g = lambda v: "–" if v is None or v.get("mean") is None else f"{v['mean']:.3f}"   # noqa
    parts = []
    for ev in dict.fromkeys(r["evidence"] for r in rows):
        sub = [r for r in rows if r["evidence"] == ev]
        block = []
        for d in STAY_DECODERS:
            rs = sorted([r for r in sub if r["group"] == "p_stay" and r["decoder"] == d],
                        key=lambda r: r["prior_p_stay"]["mean"])
            if rs:
                block.append(f"{d} over p_stay " + ", ".join(
                    f"{g(r['prior_p_stay'])}: {f(r['e_pose_te'])}/{f(r['e_view_te'])}"
                    for r in rs))
        em = [r for r in sub if r["group"] == "em"]
        block.append("EM (no labels) " + ", ".join(
            f"{r['decoder']} {r['config']}: {f(r['e_pose_te'])}/{f(r['e_view_te'])}"
            + (f" (p_stay → {g(r['fitted_p_stay'])})" if r["fitted_p_stay"]["mean"] is not None
               else "") for r in em))
        mm = [r for r in sub if r["group"] == "cadence ×2"]
        if mm:
            block.append("cadence ×2 (walker's p_stay "
                         f"{g(mm[0]['true_p_stay'])}): " + ", ".join(
                             f"{r['decoder']} {r['config']}: {f(r['e_pose_te'])}/"
                             f"{f(r['e_view_te'])}"
                             + (f" (p_stay → {g(r['fitted_p_stay'])})"
                                if r["fitted_p_stay"]["mean"] is not None else "") for r in mm))
        parts.append(f"[{ev}] " + "; ".join(block))
    tp = [r["true_p_stay"] for r in rows if r["group"] == "p_stay"][:1]
    head = "e_pose/e_view TE %"
    if tp:
        head += f"; the walker's p_stay from the labels is {g(tp[0])}"
    return head + ". " + ". ".join(parts) + "."


def main(argv=None) -> int:
    from hmmgait.sweep.runner import Task

    args = C.parser(__doc__).parse_args(argv)
    bed = C.bed_args(args)
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task",
                  {"seed": s, "frames": bed["frames"], "quick": bool(args.quick)},
                  label=f"seed {s}") for s in bed["seeds"]]
    results = C.run_tasks(tasks, args, NAME)
    rows = summarise(results)
    seconds = time.perf_counter() - t0
    answer = answer_text(rows)
    setup = (C.bed_text(bed) + f"; (a) p_stay sweep for "
             f"{', '.join(STAY_DECODERS)}; (b) em_iters {list(EM_ITERS)} from p_stay "
             "0.5 / 0.733 / 0.95 (EM reads only the C64 scores, no labels); (c) every 2nd "
             "frame read as 30 fps (cadence ×2 per frame); each with the calibrated C64 and with "
             "its log-probabilities ×0.25 (weak evidence, where a prior can matter). e_* in "
             "%, mean ± sd over seeds.")
    C.finish(
        args.out, NAME, argv, seconds, question=__doc__.splitlines()[0], setup=setup,
        answer=answer,
        rows=rows, columns=["group", "evidence", "config", "decoder", "e_pose_te", "e_view_te",
                            "e_pose_no_te", "e_view_no_te", "prior_p_stay_text",
                            "fitted_p_stay_text", "true_p_stay_text", "pose_changes", "true_pose_changes"],
        headers=["group", "evidence", "setting", "decoder", "e_pose TE", "e_view TE", "e_pose no TE",
                 "e_view no TE", "prior p_stay", "EM p_stay", "walker p_stay",
                 "pose changes", "true pose changes"],
        figure=figure(rows),
        extra={"records": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
