"""Beam width: from DCS (B = 1) to the exact conditional Viterbi path, accuracy against cost.

Question: ``beam`` searches the conditional model DCS decodes greedily,
keeping the B best hypotheses (each asks its own C4 per frame).  B = 1
should be DCS frame for frame; B ≥ 64 the exact MAP path (cond-viterbi).
What do B = 2, 4, 8, 16 buy in e_pose / e_view, and what do they cost in
binary SVM evaluations per frame?

Set-up: the standard bed (s2, circle r = 5 m, h = 10 m, 787 frames,
scenario seeds 0, 1, 2), default HOG bank; beam widths 1, 2, 4, 8, 16, 64,
all from frame 1's C64 (beam's start, as DCS's); dcs (q = 1);
cond-viterbi from the same C64 start (``start="c64"``: the full-width
limit) and with its default start (the HMM-smoothed C64 of the first 45
frames).  ``differs_from_dcs`` / ``differs_from_cond_viterbi_c64``: frames
where the decoded state differs (summed over seeds).  Figures: e_pose /
e_view in % with transitional errors (TE), mean ± sd over seeds.

Answer (run on the full bed, 787 frames × 3 seeds): a wider beam does not
help here; it converges to the bare conditional model's exact MAP path,
which is worse than the greedy one, and the default cond-viterbi (which
also reads each frame's C64) beats every beam.  e_pose / e_view TE %
(SVMs/frame): dcs 21.1 ± 7.5 / 9.0 ± 2.6 (8.6); beam B = 1 21.1 ± 7.5 /
9.0 ± 2.6 (8.6); B = 2 18.8 ± 1.2 / 7.1 ± 1.4 (14.5); B = 4 20.6 ± 0.4 /
7.4 ± 1.2 (26.5); B = 8, 16 20.8 ± 0.6 / 7.4 ± 1.2 (50.5, 98.4); B = 64
20.9 ± 0.6 / 7.4 ± 1.2 (386.1); the bare model's exact path (cond-viterbi,
C64 start, c64_weight 0) 20.6 ± 0.4 / 7.4 ± 1.2 (386.6); the default
cond-viterbi (HMM start, C64 evidence β = 0.5) 15.2 ± 1.3 / 5.9 ± 1.1
(2515.3).  B = 1 equals dcs on all 2361 frames (and from the true start):
beam starts from frame 1's lowest C64 loss, as DCS does.  Before that fix
it started from the calibrated log-probability arg-max, which disagrees
with the loss arg-min on 14.2 % of frames with the default bank's
"coupling" calibration and did at frame 1 on seed 1 (P8V5 against P4V5 =
the truth), so B = 1 differed from dcs on 117 frames there.  B = 64
differs from the bare exact path on 8 of 2361 frames, all at the start of
seed 1, where the two starts (loss ranking vs calibrated posterior)
differ.

    python experiments/beam_width.py [--workers N] [--dask ADDRESS] [--quick]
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

NAME = "beam_width"
WIDTHS = (1, 2, 4, 8, 16, 64)
KEEP = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te", "recovery_frames",
        "binary_evaluations_per_frame", "kernel_seconds")


def decode_grid(scores, widths=WIDTHS, init_state=None) -> dict:
    """``{config: Decoding}`` of dcs, beam at each width and cond-viterbi
    (the bare model from the C64 start, and the default: HMM start, C64
    evidence) on one score source."""
    from hmmgait.run.decoder import run_decoder

    runs = {"dcs": ("dcs", {})}
    runs.update({f"beam B={b}": ("beam", {"width": int(b)}) for b in widths})
    # the model beam searches: the bare conditional model (no per-frame C64)
    runs["cond-viterbi (C64 start)"] = ("cond-viterbi", {"start": "c64", "c64_weight": 0})
    runs["cond-viterbi"] = ("cond-viterbi", {})
    return {k: run_decoder(scores, n, options=o, init_state=init_state).decoding
            for k, (n, o) in runs.items()}


def differing_frames(a, b) -> int:
    """Frames where two state paths differ."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        raise ValueError(f"paths of different lengths: {a.shape} and {b.shape}")
    return int(np.count_nonzero(a != b))


def task(seed: int, frames: int, widths=WIDTHS) -> list:
    """Rows ``{"config", "width", metrics…, differs_from_dcs, differs_from_cond_viterbi_c64}``."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    prepared = scored_scenario(C.BED[0], C.BED[1], int(seed), int(frames))
    bank, _ = default_models("hog")
    names = ["dcs", "cond-viterbi"]
    out, paths = [], {}
    recs, decs, _ = decode_and_score(prepared, bank, names, {}, seed=int(seed))
    for r in recs:
        paths[r["decoder"]] = decs[r["decoder"]].states
        out.append({"config": r["decoder"], "width": None, **{k: r.get(k) for k in KEEP}})
    (r,), decs, _ = decode_and_score(prepared, bank, ["cond-viterbi"],
                                     {"cond-viterbi": {"start": "c64", "c64_weight": 0}}, seed=int(seed))
    paths["cv64"] = decs["cond-viterbi"].states
    out.append({"config": "cond-viterbi (C64 start)", "width": None,
                **{k: r.get(k) for k in KEEP}})
    for b in widths:
        (r,), decs, _ = decode_and_score(prepared, bank, ["beam"], {"beam": {"width": int(b)}},
                                         seed=int(seed))
        paths[f"B{b}"] = decs["beam"].states
        out.append({"config": f"beam B={b}", "width": int(b), **{k: r.get(k) for k in KEEP},
                    "max_hypotheses": decs["beam"].info["max_hypotheses"]})
    # the same check from a given start (the true state of frame 1 as the
    # state before it): both decoders then skip their C64 start
    init = int(prepared.true_states[0])
    _, d0, _ = decode_and_score(prepared, bank, ["dcs"], {}, init_state=init, seed=int(seed))
    _, b0, _ = decode_and_score(prepared, bank, ["beam"], {"beam": {"width": 1}},
                                init_state=init, seed=int(seed))
    a = prepared.scored.arrays
    c64_disagree = float(np.mean(np.argmin(a.c64_loss, 1)[~a.missing]
                                 != np.argmax(a.c64_log_proba, 1)[~a.missing]))
    first = ~a.missing
    t1 = int(np.flatnonzero(first)[0]) if first.any() else 0
    for row in out:
        row["b1_vs_dcs_given_start"] = differing_frames(b0["beam"].states, d0["dcs"].states)
        row["c64_loss_vs_proba_disagree"] = c64_disagree
        row["frame1_loss_vs_proba_differ"] = bool(np.argmin(a.c64_loss[t1])
                                                  != np.argmax(a.c64_log_proba[t1]))
    for row in out:
        key = {"dcs": "dcs", "cond-viterbi": "cond-viterbi",
               "cond-viterbi (C64 start)": "cv64"}.get(row["config"], f"B{row['width']}")
        row["differs_from_dcs"] = differing_frames(paths[key], paths["dcs"])
        row["differs_from_cond_viterbi_c64"] = differing_frames(paths[key], paths["cv64"])
        row["seed"] = int(seed)
    return out


def summarise(results) -> list:
    groups = {}
    for rows in results:
        for r in rows:
            groups.setdefault(r["config"], []).append(r)
    out = []
    for cfg, rs in groups.items():
        row = {"config": cfg, "width": rs[0]["width"]}
        row.update({k: C.mean_spread([r[k] for r in rs]) for k in KEEP})
        row["differs_from_dcs"] = sum(r["differs_from_dcs"] for r in rs)
        row["differs_from_cond_viterbi_c64"] = sum(r["differs_from_cond_viterbi_c64"]
                                                   for r in rs)
        out.append(row)
    for row in out:
        row["_checks"] = {"b1_vs_dcs_given_start": sum(
            r["b1_vs_dcs_given_start"] for r in groups[row["config"]]),
            "c64_loss_vs_proba_disagree": C.mean_spread(
                [r["c64_loss_vs_proba_disagree"] for r in groups[row["config"]]]),
            "seeds_frame1_differ": [r["seed"] for r in groups[row["config"]]
                                    if r["frame1_loss_vs_proba_differ"]]}
    order = ["dcs"] + [f"beam B={b}" for b in WIDTHS] + ["cond-viterbi (C64 start)",
                                                         "cond-viterbi"]
    out.sort(key=lambda r: order.index(r["config"]) if r["config"] in order else 99)
    return out


def figure(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    beams = [r for r in rows if r["width"] is not None]
    for ax, metric in zip(axes, ("e_pose_te", "e_view_te")):
        x = [r["binary_evaluations_per_frame"]["mean"] for r in beams]
        ax.errorbar(x, [r[metric]["mean"] for r in beams],
                    yerr=[r[metric]["sd"] for r in beams], fmt="-o", capsize=3, label="beam")
        for r, xi in zip(beams, x):
            ax.annotate(f"B={r['width']}", (xi, r[metric]["mean"]), fontsize=7,
                        xytext=(4, 3), textcoords="offset points")
        for r, mk in zip([r for r in rows if r["width"] is None], ("ks", "r^", "gv")):
            ax.errorbar([r["binary_evaluations_per_frame"]["mean"]], [r[metric]["mean"]],
                        yerr=[r[metric]["sd"]], fmt=mk, capsize=3, label=r["config"])
        ax.set_xscale("log")
        ax.set_xlabel("binary SVM evaluations per frame (log)")
        ax.set_ylabel(f"{metric} (%)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def answer_text(rows, n_frames_total) -> str:
    f = lambda r, k: f"{r[k]['mean']:.1f}"                              # noqa: E731
    by = {r["config"]: r for r in rows}
    cells = "; ".join(f"{r['config']}: {f(r, 'e_pose_te')} ± {r['e_pose_te']['sd']:.1f} / "
                      f"{f(r, 'e_view_te')} ± {r['e_view_te']['sd']:.1f} at "
                      f"{f(r, 'binary_evaluations_per_frame')} SVMs/frame" for r in rows)
    b1 = by.get("beam B=1")
    same = (f"beam B=1 differs from dcs on {b1['differs_from_dcs']} of {n_frames_total} frames"
            if b1 else "")
    top = max((r for r in rows if r["width"] is not None), key=lambda r: r["width"])
    lim = (f"; beam B={top['width']} differs from cond-viterbi (C64 start) on "
           f"{top['differs_from_cond_viterbi_c64']} of {n_frames_total} frames")
    ch = rows[0]["_checks"]
    why = (f" From the true start (init_state) beam B=1 differs from dcs on "
           f"{ch['b1_vs_dcs_given_start']} frames. Without it, both start from frame 1's C64 "
           f"loss arg-min; the C64's calibrated log-probability arg-max (beam's start before "
           f"the fix) disagrees with it on "
           f"{100 * ch['c64_loss_vs_proba_disagree']['mean']:.1f} % of frames with the "
           f"default bank's C64 calibration ('coupling'), and at frame 1 on seed(s) "
           f"{ch['seeds_frame1_differ'] or 'none'}.")
    return f"e_pose/e_view TE % — {cells}. {same}{lim}.{why}"


def main(argv=None) -> int:
    from hmmgait.sweep.runner import Task

    args = C.parser(__doc__).parse_args(argv)
    bed = C.bed_args(args)
    widths = (1, 4, 64) if args.quick else WIDTHS
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task",
                  {"seed": s, "frames": bed["frames"], "widths": list(widths)},
                  label=f"seed {s}") for s in bed["seeds"]]
    results = C.run_tasks(tasks, args, NAME)
    rows = summarise(results)
    seconds = time.perf_counter() - t0
    answer = answer_text(rows, bed["frames"] * len(bed["seeds"]))
    setup = (C.bed_text(bed) + f"; beam widths {list(widths)} from frame 1's "
             "C64; dcs q=1; cond-viterbi from the C64 start and from its default start. "
             "e_* in %, mean ± sd over seeds; differing frames summed over seeds.")
    C.finish(
        args.out, NAME, argv, seconds, question=__doc__.splitlines()[0], setup=setup,
        answer=answer,
        rows=rows, columns=["config", "e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te",
                            "binary_evaluations_per_frame", "kernel_seconds",
                            "differs_from_dcs", "differs_from_cond_viterbi_c64"],
        headers=["decoder", "e_pose TE", "e_view TE", "e_pose no TE", "e_view no TE",
                 "SVMs/frame", "seconds", "frames ≠ dcs", "frames ≠ cond-viterbi (C64 start)"],
        figure=figure(rows),
        extra={"records": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
