"""Perspective correction on/off over 10–40 m: does the homography help each decoder?

Question: with the default bank (trained on h = 10 m silhouettes), how do
e_pose / e_view grow with the camera height (10, 20, 30, 40 m at
d = 30 m, elevation 18.4°–53.1°) without perspective correction, and how
much of that does the correction (a virtual rotation to the training
elevation) win back — for c64, dcs and the soft decoders?

Set-up: scenario s2 (circle r = 5 m, d = 30 m) at h = 10, 20, 30, 40 m with
Table 3's frame counts (787, 784, 810, 817), seeds 0, 1, 2, HOG features,
the default bank; perspective "off" at every height and "on" at 20–40 m
(at 10 m the correction is the identity: the bank's own elevation).  The
scored scenarios are the same cache entries as ``hmmgait repro``'s
Table 3.  Every registered decoder runs on each; e_* in % (TE counted and
forgiven), mean ± sd over the seeds.

Answer (run of 2026-12-16, 3 seeds, e_pose / e_view with TE, %, mean ± sd):
errors grow steeply with height without correction, the correction wins
back a large part of it for every decoder at 30–40 m, and it helps DCS most
in e_view (−43 points at 40 m).  At 40 m, off → on: dcs 77.8 ± 11.4 / 62.9
± 29.9 → 58.7 ± 2.2 / 19.7 ± 5.8; c64 70.7 / 52.0 → 59.2 / 35.3;
hmm-viterbi 57.6 / 30.7 → 36.2 / 11.8; hmm-smooth 53.4 / 29.0 → 34.9 /
11.0; cond-viterbi 57.4 / 37.9 → 38.8 / 13.1; cond-smooth 57.7 / 37.7 →
37.0 / 12.9 (both now read each frame's C64); pf 58.0 / 32.2 → 38.6 / 11.8;
pf-heading 24.0 / 16.1 → 16.2 / 9.4 (10 m: 7.9 / 4.4); pf-heading-lag 16.2
± 2.3 / 15.7 ± 2.9 → 9.0 ± 0.7 / 9.3 ± 2.3 (10 m: 6.2 / 3.6).  At 20 m the
gain is smaller (dcs 32.5 / 10.5 → 26.2 / 9.1, hmm-viterbi 28.9 / 7.6 →
25.4 / 9.1: e_view slightly worse for the HMMs), at 30 m dcs 59.7 / 27.0 →
40.7 / 14.3.  Corrected, the soft decoders but beam keep e_view at 9–13 %
up to 40 m (the HMM family, pf, pf-heading and pf-heading-lag: 9.3–11.8 %,
cond-viterbi / cond-smooth 13.1 / 12.9; 5–8 points above their 10 m
figures), while e_pose still doubles or more from 10 to 40 m (hmm-viterbi
14.7 → 36.2) for every decoder but pf-heading-lag (6.2 → 9.0) — the
correction to the training elevation does not make a 40 m silhouette a 10 m
one.  At every height and both settings pf-heading-lag has the lowest
e_pose, then pf-heading; the HMM decoders, pf and cond-viterbi /
cond-smooth follow (cond-smooth third at 20 m and at 30 m corrected); beam,
c64 and dcs are the worst three everywhere except at 20 m corrected, where
dcs (26.2) beats pf (26.7).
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

NAME = "perspective"
SCENARIO = "s2"
#: height (m) → frames (the paper's Table 3 frame counts)
HEIGHTS = {10.0: 787, 20.0: 784, 30.0: 810, 40.0: 817}
FIGURES = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te", "trajectory_error_pct")
#: decoders drawn in the figure (all are in the table)
PLOTTED = ("c64", "dcs", "hmm-viterbi", "cond-smooth", "pf-heading")


def grid(heights=HEIGHTS, frames=None):
    """``[(height, frames, perspective)]``: "off" everywhere, "on" above 10 m."""
    out = []
    for h, n in heights.items():
        n = n if frames is None else min(n, frames)
        for persp in (("off",) if float(h) == 10.0 else ("off", "on")):
            out.append((float(h), int(n), persp))
    return out


def task(height: float, frames: int, perspective: str, seed: int, decoders=None) -> list:
    """Every decoder on one scored scenario: slim report records."""
    from hmmgait.sweep.tasks import evaluate_task

    recs = evaluate_task(SCENARIO, height=float(height), seed=int(seed), frames=int(frames),
                         perspective=perspective, features="hog", decoders=decoders)
    return [{"height": float(height), "perspective": perspective, "seed": int(seed),
             "frames": int(frames), "decoder": r["decoder"],
             **{k: r.get(k) for k in FIGURES[:4]},
             "trajectory_error_pct": (None if r.get("trajectory_error") is None
                                      else 100.0 * r["trajectory_error"])} for r in recs]


def aggregate(rows) -> list:
    """Mean ± sd over seeds per (height, perspective, decoder)."""
    keys = list(dict.fromkeys((r["height"], r["perspective"], r["decoder"]) for r in rows))
    out = []
    for h, p, d in keys:
        rs = [r for r in rows if (r["height"], r["perspective"], r["decoder"]) == (h, p, d)]
        out.append({"height": h, "perspective": p, "decoder": d, "frames": rs[0]["frames"],
                    "seeds": [r["seed"] for r in rs],
                    **{k: mean_spread([r[k] for r in rs]) for k in FIGURES}})
    return out


def gains(agg) -> list:
    """Per height > 10 m and decoder: off − on (points of e_pose_te / e_view_te; > 0 helps)."""
    by = {(a["height"], a["perspective"], a["decoder"]): a for a in agg}
    out = []
    for (h, p, d), a in by.items():
        if p != "on" or (h, "off", d) not in by:
            continue
        off = by[(h, "off", d)]
        out.append({"height": h, "decoder": d,
                    "gain_e_pose_te": off["e_pose_te"]["mean"] - a["e_pose_te"]["mean"],
                    "gain_e_view_te": off["e_view_te"]["mean"] - a["e_view_te"]["mean"]})
    return out


def figure(agg):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    decoders = [d for d in PLOTTED if any(a["decoder"] == d for a in agg)]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, key in ((axes[0], "e_pose_te"), (axes[1], "e_view_te")):
        for i, d in enumerate(decoders):
            for persp, style in (("off", "--"), ("on", "-")):
                # "on" at 10 m is the identity: it shares the 10 m "off" point
                pts = sorted((a["height"], a[key]["mean"], a[key]["sd"]) for a in agg
                             if a["decoder"] == d and (a["perspective"] == persp or
                                                       (persp == "on" and a["height"] == 10.0)))
                if not pts:
                    continue
                h, m, s = zip(*pts)
                ax.errorbar(h, m, yerr=s, linestyle=style, marker="o" if persp == "on" else "x",
                            color=colors[i % len(colors)], capsize=2,
                            label=f"{d} {'corrected' if persp == 'on' else 'distorted'}")
        ax.set_xlabel("camera height h (m), d = 30 m")
        ax.set_ylabel(f"{key.replace('_te', '')} with TE, % (mean ± sd)")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle("s2: error vs height, perspective correction on (solid) vs off (dashed)")
    fig.tight_layout()
    return fig


def answer_text(agg) -> str:
    by = {(a["height"], a["perspective"], a["decoder"]): a for a in agg}
    heights = sorted({a["height"] for a in agg})
    parts = []
    for d in ("c64", "dcs", "hmm-viterbi", "cond-smooth", "pf-heading"):
        cells = []
        for h in heights:
            off = by.get((h, "off", d))
            on = by.get((h, "on", d))
            if off is None:
                continue
            c = f"{h:g} m {off['e_pose_te']['mean']:.1f}/{off['e_view_te']['mean']:.1f}"
            if on is not None:
                c += f" → {on['e_pose_te']['mean']:.1f}/{on['e_view_te']['mean']:.1f}"
            cells.append(c)
        if cells:
            parts.append(f"{d}: " + ", ".join(cells))
    return ("e_pose/e_view TE % off → on: " + "; ".join(parts) + ".")



def main(argv=None) -> int:
    from hmmgait.sweep import Task

    p = parser(__doc__)
    args = p.parse_args(argv)
    bed = bed_args(args)
    t0 = time.perf_counter()
    heights = {10.0: HEIGHTS[10.0], 40.0: HEIGHTS[40.0]} if args.quick else HEIGHTS
    # --frames / --quick cap each height's frame count (other cache keys than repro's)
    cap = bed["frames"] if (args.quick or args.frames is not None) else None
    tasks = [Task(f"experiments.{NAME}:task", {"height": h, "frames": n, "perspective": persp,
                                               "seed": s},
                  label=f"h{h:g} {persp} seed {s}")
             for h, n, persp in grid(heights, cap) for s in bed["seeds"]]
    rows = [r for rs in run_tasks(tasks, args, NAME) for r in rs]
    agg = aggregate(rows)
    measured = answer_text(agg)
    seconds = time.perf_counter() - t0
    setup = (f"{SCENARIO} (circle r = 5 m, d = 30 m) at h = "
             + ", ".join(f"{h:g} m ({n} frames)" for h, n, _ in grid(heights, cap)
                         if _ == "off")
             + f"; seeds {bed['seeds']}; HOG, default bank; perspective off everywhere, on "
               "above 10 m; e_* in %, mean ± sd over seeds; traj. error = RMS distance / path "
               "length after similarity alignment, in %.")
    finish(args.out, NAME + ("-quick" if args.quick else ""), argv, seconds,
           question=header_question(__doc__),
           setup=setup, answer=header_answer(__doc__) + " Measured: " + measured,
           rows=agg,
           columns=["height", "perspective", "decoder", "frames", "e_pose_te",
                    "e_pose_no_te", "e_view_te", "e_view_no_te", "trajectory_error_pct"],
           headers=["h (m)", "perspective", "decoder", "frames", "e_pose TE",
                    "e_pose no TE", "e_view TE", "e_view no TE", "traj. error %"],
           figure=figure(agg),
           extra={"gains": gains(agg), "per_seed": rows}, printed=measured)
    return 0


if __name__ == "__main__":
    sys.exit(main())
