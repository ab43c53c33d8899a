"""Periodic re-initialisation of DCS by C64 (the paper's own suggestion): accuracy against cost.

Question: the paper proposes re-initialising DCS by C64 from time to time
so that a chain that has gone wrong is pulled back.  How much accuracy does
re-initialising every 15, 30, 60 or 120 frames (dcs ``reinit_every``), or
whenever C4's winning margin is small (``reinit_margin``), buy — from C64's
own start, from the correct start and from a wrong one — and at what cost in
binary SVM evaluations per frame (one C64 = 2016, one C4 = 6)?

Set-up: the standard bed (s2, circle r = 5 m, h = 10 m, 787 frames,
scenario seeds 0, 1, 2), default HOG bank.  Starts: ``c64`` (no
``init_state``: frame 1 by C64), ``correct`` (``init_state`` = the true
state of frame 1, taken as the state before frame 1, as the authors'
start.m), ``wrong`` (pose ⊞4 and view ⊞4 from it: half a gait cycle and the
opposite heading).  Re-initialisation: none, every 15/30/60/120 frames, and
margin < 0.05 or < 0.15 (C4 loss units; the median margin on the true path
is ≈ 0.28).  For reference, cond-viterbi, beam (width 8) and hmm-smooth from
the same starts.  Figures: e_pose / e_view in % with transitional errors
(TE), mean ± sd over seeds; ``recovery_frames`` as DESIGN.md.

Answer (run on the full bed, 787 frames × 3 seeds): re-initialisation only
pays from a wrong start; from a good start it costs accuracy, because each
C64 call can put the chain on C64's own error (C64 alone: 21.7 %).  e_pose
/ e_view TE % (SVMs/frame): from the correct start, none 16.7 / 7.2 (6.0),
every 120 17.2 / 7.4 (21.3), every 60 17.1 / 7.4 (39.2), every 30 19.0 /
7.3 (72.4), every 15 21.1 / 7.5 (138.8), margin < 0.05 23.4 / 7.3 (196),
margin < 0.15 24.7 / 8.5 (514).  From the wrong start (P⊞4, V⊞4): none 30.9
/ 22.6 (the chain needs 112–198 frames to get on track), every 120 28.6 /
19.7, every 60 22.9 / 15.0, every 30 22.0 / 11.1 (recovery 30 frames),
every 15 22.5 / 9.3 (15 frames), margin < 0.05 23.8 / 7.3 (recovery 1–7
frames, 197 SVMs/frame).  From C64's own start: none 21.1 / 9.0 (one seed
half a cycle off), every 60 19.4 / 8.3 is the best.  For comparison, from
the wrong start hmm-smooth gets 14.7 / 5.9 (2–3 frames to recover, 2016
SVMs/frame), cond-viterbi — which now also reads each frame's C64 — 15.5 /
6.2 (2–3 frames, 2400) and beam 21.9 / 8.4 (48): a soft decoder recovers at
once where DCS must be told to look again.

    python experiments/reinit.py [--workers N] [--dask ADDRESS] [--quick]
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments import _common as C                                   # noqa: E402

NAME = "reinit"
STARTS = ("c64", "correct", "wrong")
#: (label, dcs options)
REINIT = (("none", {}), ("every 15", {"reinit_every": 15}), ("every 30", {"reinit_every": 30}),
          ("every 60", {"reinit_every": 60}), ("every 120", {"reinit_every": 120}),
          ("margin<0.05", {"reinit_margin": 0.05}), ("margin<0.15", {"reinit_margin": 0.15}))
REFERENCE = ("cond-viterbi", "beam", "hmm-smooth")
KEEP = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te", "recovery_frames",
        "binary_evaluations_per_frame")
METRICS = KEEP


def start_state(kind: str, true_first: int, state_space=None):
    """The ``init_state`` of a start kind: None (``c64``), the true state of
    frame 1 (``correct``) or pose ⊞4, view ⊞4 from it (``wrong``)."""
    from hmmgait.errors import HmmgaitError
    from hmmgait.graph.states import DEFAULT_STATE_SPACE

    ss = state_space or DEFAULT_STATE_SPACE
    if kind == "c64":
        return None
    if kind == "correct":
        return int(true_first)
    if kind == "wrong":
        p, v = ss.pose(int(true_first)), ss.view(int(true_first))
        half_p, half_v = ss.n_poses // 2, ss.n_views // 2
        return int(ss.index((p - 1 + half_p) % ss.n_poses + 1, (v - 1 + half_v) % ss.n_views + 1))
    raise HmmgaitError(f"start must be one of {', '.join(STARTS)}, got {kind!r}")


def task(seed: int, frames: int, start: str, reinit=REINIT, reference=REFERENCE) -> list:
    """Rows ``{"start", "config", metrics…}``: dcs under each re-initialisation,
    then each reference decoder, all from ``start``."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    prepared = scored_scenario(C.BED[0], C.BED[1], int(seed), int(frames))
    bank, _ = default_models("hog")
    init = start_state(start, prepared.true_states[0])
    out = []
    for label, opts in reinit:
        (rec,), decs, _ = decode_and_score(prepared, bank, ["dcs"], {"dcs": dict(opts)},
                                           init_state=init, seed=int(seed))
        out.append({"start": start, "config": f"dcs {label}", "seed": int(seed),
                    "c64_calls": len(decs["dcs"].info["c64_frames"]),
                    **{k: rec.get(k) for k in KEEP}})
    recs, _, _ = decode_and_score(prepared, bank, list(reference), {}, init_state=init,
                                  seed=int(seed))
    for r in recs:
        out.append({"start": start, "config": r["decoder"], "seed": int(seed),
                    **{k: r.get(k) for k in KEEP}})
    return out


def summarise(results) -> list:
    groups = {}
    for rows in results:
        for r in rows:
            groups.setdefault((r["start"], r["config"]), []).append(r)
    out = []
    for (start, cfg), rs in groups.items():
        row = {"start": start, "config": cfg}
        row.update({k: C.mean_spread([r[k] for r in rs]) for k in METRICS})
        row["never_recovered"] = sum(r["recovery_frames"] is None for r in rs)
        if "c64_calls" in rs[0]:
            row["c64_calls"] = C.mean_spread([r["c64_calls"] for r in rs])
        out.append(row)
    return out


def figure(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    starts = list(dict.fromkeys(r["start"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    for ax, metric in zip(axes, ("e_pose_te", "e_view_te")):
        for i, s in enumerate(starts):
            rs = [r for r in rows if r["start"] == s]
            x = [r["binary_evaluations_per_frame"]["mean"] for r in rs]
            y = [r[metric]["mean"] for r in rs]
            ax.scatter(x, y, color=f"C{i}", label=f"start: {s}")
            for r, xi, yi in zip(rs, x, y):
                ax.annotate(r["config"].replace("dcs ", ""), (xi, yi), fontsize=6,
                            xytext=(3, 2), textcoords="offset points", color=f"C{i}")
        ax.set_xscale("log")
        ax.set_xlabel("binary SVM evaluations per frame (log)")
        ax.set_ylabel(f"{metric} (%)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def answer_text(rows) -> str:
    f = lambda r, k: "–" if r[k]["mean"] is None else f"{r[k]['mean']:.1f}"   # noqa: E731
    parts = []
    for s in dict.fromkeys(r["start"] for r in rows):
        rs = [r for r in rows if r["start"] == s]
        parts.append(f"start {s}: " + "; ".join(
            f"{r['config']} {f(r, 'e_pose_te')}/{f(r, 'e_view_te')} "
            f"({f(r, 'binary_evaluations_per_frame')} SVMs/frame, recovery "
            f"{f(r, 'recovery_frames')})" for r in rs))
    return "e_pose/e_view TE % (cost, frames to get on track) — " + ". ".join(parts) + "."


def main(argv=None) -> int:
    from hmmgait.sweep.runner import Task

    args = C.parser(__doc__).parse_args(argv)
    bed = C.bed_args(args)
    reinit = REINIT[:3] if args.quick else REINIT
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task",
                  {"seed": s, "frames": bed["frames"], "start": st,
                   "reinit": [[a, b] for a, b in reinit], "reference": list(REFERENCE)},
                  label=f"{st} seed {s}") for st in STARTS for s in bed["seeds"]]
    results = C.run_tasks(tasks, args, NAME)
    rows = summarise(results)
    seconds = time.perf_counter() - t0
    answer = answer_text(rows)
    setup = (C.bed_text(bed) + f"; starts {', '.join(STARTS)} (wrong = pose ⊞4, "
             f"view ⊞4 from the truth); dcs re-initialisation {[a for a, _ in reinit]}; "
             f"reference decoders {', '.join(REFERENCE)} from the same start. e_* in %, "
             "mean ± sd over seeds.")
    C.finish(
        args.out, NAME, argv, seconds, question=__doc__.splitlines()[0], setup=setup,
        answer=answer,
        rows=rows, columns=["start", "config", "e_pose_te", "e_view_te", "e_pose_no_te",
                            "e_view_no_te", "recovery_frames", "never_recovered",
                            "binary_evaluations_per_frame", "c64_calls"],
        headers=["start", "decoder", "e_pose TE", "e_view TE", "e_pose no TE", "e_view no TE",
                 "recovery (frames)", "never on track", "SVMs/frame", "C64 calls"],
        figure=figure(rows),
        extra={"records": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
