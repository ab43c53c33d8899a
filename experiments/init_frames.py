"""DCS's C64 initialisation frames q: does a longer C64 start help?

Question: Algorithm 1 classifies the first q frames by C64 and hands over
to the C4 chain from the last of them (dcs option ``q``).  Does q = 1, 2, 5,
10, 20 or 45 change e_pose / e_view, the frames to get on track
(``recovery_frames``) or the cost, and how does DCS compare with the soft
decoders, which need no hard start?

Set-up: the standard bed (s2, circle r = 5 m, h = 10 m, 787 frames,
scenario seeds 0, 1, 2), default HOG bank; dcs with each q (no
``init_state``: the start is C64's); soft decoders hmm-smooth, hmm-filter,
cond-viterbi, beam and pf-heading with their own starts, for reference.
Figures: e_pose / e_view in % with transitional errors (TE), mean ± sd
over seeds; ``recovery_frames``: the first frame from which 15 consecutive
frames are right up to a TE; binary SVM evaluations per frame.

Answer (run on the full bed, 787 frames × 3 seeds): q only decides which
single frame's C64 starts the C4 chain (frames 1…q are classified
independently and the chain starts from frame q's arg-min), so its effect
is luck, not pooling.  e_pose / e_view TE %: q = 1 21.1 ± 7.5 / 9.0 ± 2.6
(seed 1's frame-1 C64 is half a cycle off, P±4: that run needs 115 frames
to get on track and scores 29.7 %); q = 2, 5, 10, 20: 16.8–16.9 ± 1.2 / 7.2
± 0.8 (all starts within P±1); q = 45: 18.6 ± 2.2 / 7.4 (now seed 2's
frame-45 C64 is P±4 off: 21.1 % on that seed).  Cost grows with q: 8.6,
11.1, 18.8, 31.5, 57.1, 120.9 binary SVMs per frame.  The soft decoders,
which need no hard start, are on track within 0–3 frames on every seed:
hmm-smooth 14.3 ± 0.7 / 5.6 ± 0.7, hmm-filter 15.0 ± 1.8 / 4.0 ± 0.7,
pf-heading 8.0 ± 0.5 / 4.5 ± 1.2, cond-viterbi 15.2 ± 1.3 / 5.9 ± 1.1
(which now also reads each frame's C64; its HMM-smoothed start was right on
these seeds) and beam 20.8 ± 0.6 / 7.4 ± 1.2 (width 8, now started from
frame 1's 8 lowest C64 losses, DCS's ranking: on track within 0–2 frames,
even on seed 1, where the lowest is dcs q = 1's P±4 start).

    python experiments/init_frames.py [--workers N] [--dask ADDRESS] [--quick]
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments import _common as C                                   # noqa: E402

NAME = "init_frames"
QS = (1, 2, 5, 10, 20, 45)
SOFT = ("hmm-smooth", "hmm-filter", "cond-viterbi", "beam", "pf-heading")
KEEP = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te", "recovery_frames",
        "binary_evaluations_per_frame", "trajectory_error")
METRICS = ("e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te", "recovery_frames",
           "binary_evaluations_per_frame")


def task(seed: int, frames: int, qs=QS, soft=SOFT) -> list:
    """Rows ``{"config", "q", metrics…}``: dcs at each q, then each soft decoder."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    prepared = scored_scenario(C.BED[0], C.BED[1], int(seed), int(frames))
    bank, _ = default_models("hog")
    out = []
    for q in qs:
        (rec,), (dec,), _ = _one(decode_and_score, prepared, bank, "dcs", {"q": int(q)}, seed)
        # the state the C4 chain starts from: C64's arg-min at frame q
        start = int(dec.states[min(int(q), len(dec.states)) - 1])
        truth = int(prepared.true_states[min(int(q), len(dec.states)) - 1])
        ss = dec.state_space
        out.append({"config": f"dcs q={q}", "q": int(q), "seed": int(seed),
                    "c64_frames": len(dec.info["c64_frames"]),
                    "start_pose_off": int(ss.pose_distance(ss.pose(start), ss.pose(truth))),
                    "start_view_off": int(ss.view_distance(ss.view(start), ss.view(truth))),
                    **{k: rec.get(k) for k in KEEP}})
    recs, _, _ = decode_and_score(prepared, bank, list(soft), {}, seed=int(seed))
    for r in recs:
        out.append({"config": r["decoder"], "q": None, "seed": int(seed),
                    **{k: r.get(k) for k in KEEP}})
    return out


def _one(fn, prepared, bank, name, opts, seed):
    recs, decs, trajs = fn(prepared, bank, [name], {name: opts}, seed=int(seed))
    return recs, list(decs.values()), trajs


def summarise(results) -> list:
    groups = {}
    for rows in results:
        for r in rows:
            groups.setdefault(r["config"], []).append(r)
    out = []
    for cfg, rs in groups.items():
        row = {"config": cfg, "q": rs[0]["q"]}
        row.update({k: C.mean_spread([r[k] for r in rs]) for k in METRICS})
        row["never_recovered"] = sum(r["recovery_frames"] is None for r in rs)
        row["recovery_per_seed"] = [r["recovery_frames"] for r in rs]
        if "start_pose_off" in rs[0]:
            row["start_off"] = ", ".join(f"P±{r['start_pose_off']}V±{r['start_view_off']}"
                                         for r in rs)
        out.append(row)
    return out


def figure(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dcs = [r for r in rows if r["q"] is not None]
    soft = [r for r in rows if r["q"] is None]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, metric, label in ((axes[0], "e_pose_te", "e_pose TE (%)"),
                              (axes[1], "e_view_te", "e_view TE (%)"),
                              (axes[2], "recovery_frames", "frames to get on track (× = one seed)")):
        q = [r["q"] for r in dcs]
        if metric == "recovery_frames":
            # a few seeds with very different values: show each, not a spread
            ax.plot(q, [r[metric]["mean"] for r in dcs], "k-o", lw=2, label="dcs (mean)")
            for r in dcs:
                v = [x for x in r["recovery_per_seed"] if x is not None]
                ax.plot([r["q"]] * len(v), v, "kx", ms=6, alpha=0.6)
        else:
            ax.errorbar(q, [r[metric]["mean"] for r in dcs], yerr=[r[metric]["sd"] for r in dcs],
                        fmt="k-o", capsize=3, lw=2, label="dcs")
        for i, r in enumerate(soft):
            if r[metric]["mean"] is not None:
                ax.axhline(r[metric]["mean"], ls="--", lw=1, color=f"C{i}", label=r["config"])
        ax.set_xscale("log")
        ax.set_xticks(q)
        ax.set_xticklabels([str(v) for v in q])
        ax.set_xlabel("q (C64 frames at the start)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def answer_text(rows) -> str:
    dcs = [r for r in rows if r["q"] is not None]
    soft = [r for r in rows if r["q"] is None]
    f = lambda r, k: "–" if r[k]["mean"] is None else f"{r[k]['mean']:.1f}"   # noqa: E731
    cells = "; ".join(f"q={r['q']}: {f(r, 'e_pose_te')}/{f(r, 'e_view_te')}, recovery "
                      f"{f(r, 'recovery_frames')} frames, {f(r, 'binary_evaluations_per_frame')}"
                      f" SVMs/frame" for r in dcs)
    ref = "; ".join(f"{r['config']} {f(r, 'e_pose_te')}/{f(r, 'e_view_te')}" for r in soft)
    ep = [r["e_pose_te"]["mean"] for r in dcs]
    return (f"DCS e_pose/e_view TE % — {cells}. Range over q: e_pose "
            f"{min(ep):.1f}–{max(ep):.1f}. Soft decoders (no hard start): {ref}.")


def main(argv=None) -> int:
    from hmmgait.sweep.runner import Task

    args = C.parser(__doc__).parse_args(argv)
    bed = C.bed_args(args)
    qs = (1, 5, 45) if args.quick else QS
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task",
                  {"seed": s, "frames": bed["frames"], "qs": list(qs), "soft": list(SOFT)},
                  label=f"seed {s}") for s in bed["seeds"]]
    results = C.run_tasks(tasks, args, NAME)
    rows = summarise(results)
    seconds = time.perf_counter() - t0
    answer = answer_text(rows)
    setup = (C.bed_text(bed) + f"; dcs q ∈ {list(qs)}, soft decoders "
             f"{', '.join(SOFT)} with their own starts. e_* in %, mean ± sd over seeds; "
             "start_off: how far the C4 chain's first state (C64 at frame q) was from the "
             "truth, per seed.")
    C.finish(
        args.out, NAME, argv, seconds, question=__doc__.splitlines()[0], setup=setup,
        answer=answer,
        rows=rows, columns=["config", "e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te",
                            "recovery_frames", "never_recovered",
                            "binary_evaluations_per_frame", "start_off"],
        headers=["decoder", "e_pose TE", "e_view TE", "e_pose no TE", "e_view no TE",
                 "recovery (frames)", "never on track", "SVMs/frame", "start (per seed)"],
        figure=figure(rows),
        extra={"records": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
