"""Recovery after a wrong start: how long each decoder stays lost when told the wrong state.

Question: when a decoder is started from a wrong label (the opposite view,
half a gait cycle off in pose, or both), how many frames until it is on
track, and what does the wrong start cost over the first 60 frames and
over the rest?  Do the soft decoders do better given a (right) start
state than from their own start?

Set-up: the standard bed (s2, circle r = 5 m, h = 10 m, 787 frames, seeds
0, 1, 2; default HOG bank, scored once and cached); every registered
decoder, each started five ways: ``own`` (no init_state: each decoder's own
start — C64 frames for dcs, the HMM's uniform prior, cond-*'s HMM-smoothed
start …), ``true`` (init_state = the true state of frame 1; init_state is
the state *before* frame 1, and staying is on the graph), ``opposite view``
(true view ⊞ 4, same pose), ``half cycle`` (true pose ⊞ 4, same view) and
``both``.  ``recovery`` = frames until 15 consecutive frames are right up
to a transitional error (:func:`hmmgait.evaluation.metrics.recovery_frames`;
"never" when that does not happen in the video); e_pose / e_view (TE, %)
over frames 1–60 and over frames 61–787.

Answer (run of 2026-12-16, 3 seeds; frames to recover, mean over seeds;
e_pose / e_view with TE, %): a wrong start costs the soft decoders a few
frames and DCS a few seconds.  The generative HMM decoders (viterbi,
smooth, lag) and — now that they read each frame's C64 — cond-viterbi and
cond-smooth are back on track 8 frames after the opposite view and 3 after
half a cycle or both (hmm-filter 10 / 6 / 5), and their figures after frame
60 are exactly those of their own start (hmm-viterbi 14.7 / 5.5,
cond-viterbi 15.0 / 6.3, cond-smooth 14.9 / 5.9); pf-heading 9 / 5 / 12,
beam 25 / 8 / 11, pf 33 / 12 / 22.  pf-heading-lag (the same filter
reported 20 frames late) is on track from frame 1 whatever the start (0 / 0
/ 0) and has the lowest e_pose here: 5.8–6.2 / 3.8–4.2 over the whole video
for every start (own 6.2 ± 0.3 / 3.9 ± 0.3).  DCS needs 97 ± 91 (opposite
view), 83 ± 35 (half cycle) and 142 ± 49 (both) frames, is 79–96 % wrong in
pose over frames 1–60, and still pays after frame 60 (both: 25.8 / 16.2
against 16.8 / 7.8 from the true start): it reads only C4 of its own
previous state, so it cannot see that it is lost.  c64 ignores the start
(it only uses it before the first observation).  Given the true start, the
soft decoders gain little over their own start (frames 1–60, e_pose:
hmm-viterbi 13.9 vs 14.4, cond-smooth 16.7 vs 17.2, pf-heading 11.7 vs
15.6, pf-heading-lag 7.2 vs 7.8), while DCS gains much: 16.1 ± 7.7 vs 46.1
± 47.3 — its own C64 start went wrong on one seed (recovery 38 ± 66
frames).  No decoder failed to recover within the 787 frames.
"""
from __future__ import annotations

from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments._common import (  # noqa: E402
    BED, bed_args, header_answer,
    header_question, mean_spread, parser, run_tasks,
    finish)

NAME = "recovery"
STARTS = ("own", "true", "opposite view", "half cycle", "both")
HEAD = 60                       # frames: "the first 60 frames" (2 s at 30 fps)


def wrong_start(state: int, kind: str, state_space=None) -> int | None:
    """The start state of ``kind`` built from the true ``state`` (0-based).

    ``own`` → None (the decoder's own start); ``true`` → ``state``;
    ``opposite view`` → view ⊞ 4, same pose; ``half cycle`` → pose ⊞ 4,
    same view; ``both`` → both.
    """
    from hmmgait.graph.states import DEFAULT_STATE_SPACE

    ss = state_space or DEFAULT_STATE_SPACE
    if kind == "own":
        return None
    p, v = int(ss.pose(state)), int(ss.view(state))
    half_p, half_v = ss.n_poses // 2, ss.n_views // 2
    if kind == "true":
        return int(state)
    if kind == "opposite view":
        return int(ss.index(p, ss.view_plus(v, half_v)))
    if kind == "half cycle":
        return int(ss.index(ss.pose_plus(p, half_p), v))
    if kind == "both":
        return int(ss.index(ss.pose_plus(p, half_p), ss.view_plus(v, half_v)))
    raise ValueError(f"start must be one of {STARTS}, got {kind!r}")


def split_errors(true, pred, missing, head: int = HEAD) -> dict:
    """e_pose_te / e_view_te over frames [0, head) and [head, T) (observed frames)."""
    from hmmgait.evaluation.metrics import error_rates

    out = {}
    for part, sl in (("first", slice(0, head)), ("rest", slice(head, None))):
        e = error_rates(true[sl], pred[sl], missing[sl])
        out[f"{part}_e_pose_te"], out[f"{part}_e_view_te"] = e["e_pose_te"], e["e_view_te"]
    return out


def task(seed: int, frames: int, starts, decoders=None) -> list:
    """Every decoder × start on one bed seed: one row each."""
    from hmmgait.decode import registry
    from hmmgait.evaluation.metrics import recovery_frames
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    scenario, height, _ = BED
    prepared = scored_scenario(scenario, height=height, seed=int(seed), frames=int(frames),
                               perspective="off", features="hog")
    bank, _ = default_models("hog")
    true = prepared.true_states
    missing = prepared.missing
    decoders = list(decoders or registry.available())
    rows = []
    for kind in starts:
        init = wrong_start(int(true[0]), kind)
        recs, decs, _ = decode_and_score(prepared, bank, decoders, {}, init_state=init,
                                         seed=int(seed))
        for rec in recs:
            states = decs[rec["decoder"]].states
            rows.append({"start": kind, "decoder": rec["decoder"], "seed": int(seed),
                         "init_state": init, "true_first_state": int(true[0]),
                         "frames": int(len(true)),
                         "recovery": recovery_frames(true, states),
                         "e_pose_te": rec["e_pose_te"], "e_view_te": rec["e_view_te"],
                         **split_errors(true, states, missing)})
    return rows


FIGS = ("recovery", "first_e_pose_te", "first_e_view_te", "rest_e_pose_te", "rest_e_view_te",
        "e_pose_te", "e_view_te")


def aggregate(rows) -> list:
    """Mean ± sd over seeds per (decoder, start); ``never``: seeds that never recovered."""
    out = []
    decoders = list(dict.fromkeys(r["decoder"] for r in rows))
    starts = list(dict.fromkeys(r["start"] for r in rows))
    for d in decoders:
        for s in starts:
            rs = [r for r in rows if r["decoder"] == d and r["start"] == s]
            if not rs:
                continue
            agg = {"decoder": d, "start": s, "seeds": [r["seed"] for r in rs],
                   "frames": max(r["frames"] for r in rs),
                   "never": sum(r["recovery"] is None for r in rs)}
            for k in FIGS:
                agg[k] = mean_spread([r[k] for r in rs])
            out.append(agg)
    return out


def figure(agg):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    decoders = list(dict.fromkeys(a["decoder"] for a in agg))
    starts = list(dict.fromkeys(a["start"] for a in agg))
    by = {(a["decoder"], a["start"]): a for a in agg}
    fig, axes = plt.subplots(2, 1, figsize=(12, 7), sharex=True)
    w = 0.8 / len(starts)
    x = np.arange(len(decoders))
    for j, s in enumerate(starts):
        # never recovered (on every seed): drawn at the video's length; 0 at 0.5 (log axis)
        vals = [by[(d, s)]["frames"] if by[(d, s)]["recovery"]["mean"] is None
                else max(by[(d, s)]["recovery"]["mean"], 0.5) for d in decoders]
        axes[0].bar(x + (j - len(starts) / 2 + 0.5) * w, vals, w, label=s)
        axes[1].bar(x + (j - len(starts) / 2 + 0.5) * w,
                    [by[(d, s)]["first_e_pose_te"]["mean"] or 0 for d in decoders], w, label=s)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("frames to recover (mean)\n(at the video's length: never)")
    axes[1].set_ylabel(f"e_pose TE %, frames 1–{HEAD}")
    axes[1].set_xticks(x, decoders, rotation=30, ha="right")
    axes[0].legend(fontsize=8, ncol=len(starts))
    for ax in axes:
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"Recovery after a wrong start: {BED[0]} h = {BED[1]:g} m")
    fig.tight_layout()
    return fig


def _fmt(a, k):
    m = a[k]["mean"]
    return "–" if m is None else f"{m:.0f}" if k == "recovery" else f"{m:.1f}"


def answer_text(agg) -> str:
    by = {(a["decoder"], a["start"]): a for a in agg}
    parts = []
    for d in dict.fromkeys(a["decoder"] for a in agg):
        cells = []
        for s in STARTS:
            a = by.get((d, s))
            if a is None:
                continue
            never = f" ({a['never']} never)" if a["never"] else ""
            cells.append(f"{s} {_fmt(a, 'recovery')}{never}")
        parts.append(f"{d}: " + ", ".join(cells))
    return "Frames to recover (mean over seeds): " + "; ".join(parts) + "."



def main(argv=None) -> int:
    from hmmgait.sweep import Task

    args = parser(__doc__).parse_args(argv)
    bed = bed_args(args)
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task", {"seed": s, "frames": bed["frames"],
                                               "starts": list(STARTS)}, label=f"seed {s}")
             for s in bed["seeds"]]
    rows = [r for rs in run_tasks(tasks, args, NAME) for r in rs]
    agg = aggregate(rows)
    measured = answer_text(agg)
    seconds = time.perf_counter() - t0
    setup = (f"{BED[0]} h = {BED[1]:g} m, {bed['frames']} frames, seeds {bed['seeds']}, default "
             f"HOG bank; e_* in % (TE), mean ± sd over seeds; recovery in frames (mean ± sd "
             f"over the seeds that recovered; 'never' counts the others).")
    finish(args.out, NAME + ("-quick" if args.quick else ""), argv, seconds,
           question=header_question(__doc__),
           setup=setup, answer=header_answer(__doc__) + " Measured: " + measured,
           rows=agg,
           columns=["decoder", "start", "recovery", "never", "first_e_pose_te",
                    "first_e_view_te", "rest_e_pose_te", "rest_e_view_te"],
           headers=["decoder", "start", "recovery (frames)", "never", 
                    f"e_pose 1–{HEAD}", f"e_view 1–{HEAD}", f"e_pose {HEAD + 1}–",
                    f"e_view {HEAD + 1}–"],
           figure=figure(agg),
           extra={"per_seed": rows}, printed=measured)
    return 0


if __name__ == "__main__":
    sys.exit(main())
