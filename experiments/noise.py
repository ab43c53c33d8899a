"""Hard DCS against the soft decoders as the classifier noise grows.

Question: DCS commits to one C4 decision per frame and never looks back;
the soft decoders weigh every frame's scores.  When the classifiers get
worse, which degrades faster?

Set-up: the standard bed (scenario s2, circle r = 5 m, h = 10 m, 787
frames, scenario seeds 0, 1, 2), scored once by the default HOG bank.  The
calibrated scores are then corrupted in two ways, each draw from its own
noise seed (= the scenario seed):

* ``gauss`` — i.i.d. Gaussian noise of scale σ added to every C4 and C64
  log-probability, renormalised (``log_softmax``); the losses move
  consistently (loss − τ̂·noise, τ̂ the classifier's calibration temperature
  fitted on the clean scores), so the hard decoders' arg-mins see the same
  corruption as the soft decoders' probabilities;
* ``swap`` — a fraction f of the observed frames gets all its scores
  (every C4 and the C64) from another observed frame drawn at random.

Decoders dcs, c64, hmm-smooth, hmm-filter, cond-viterbi, beam (width 8)
and pf-heading, each with its defaults and its own start.  Figures:
e_pose / e_view in % with transitional errors counted (TE), mean ± sd over
the three seeds.

Answer (run on the full bed, 787 frames × 3 seeds): the hard decoders
degrade fastest, the C64-based soft decoders slowest — now including
cond-viterbi, which reads each frame's C64.  e_pose TE % at σ = 0 / 0.5 / 1
/ 2 / 4: dcs 21.1 / 26.5 / 33.3 / 68.6 / 83.7; c64 21.7 / 42.6 / 58.6 /
74.5 / 82.7; hmm-smooth 14.3 / 14.8 / 15.8 / 19.6 / 29.4; hmm-filter 15.0 /
16.0 / 17.1 / 23.3 / 38.5; cond-viterbi 15.2 / 16.1 / 17.5 / 21.4 / 40.7;
beam 20.8 / 23.5 / 30.8 / 55.4 / 82.8; pf-heading 8.0 / 8.7 / 9.1 / 12.1 /
19.9 (e_view TE at σ = 2: dcs 35.6, c64 50.7, beam 19.9, cond-viterbi 8.3,
hmm-smooth 5.9, pf-heading 5.8).  With a fraction f = 0 / 0.1 / 0.2 / 0.4 /
0.6 of frames carrying another frame's scores: dcs 21.1 / 59.8 / 75.8 /
82.7 / 83.9 — worse than C64 alone (21.7 / 28.9 / 34.1 / 48.2 / 60.3) from
10 % on, because each swapped frame can push the chain to a wrong successor
and the chain can then move back only one graph step per frame; hmm-smooth
14.3 / 15.3 / 17.1 / 23.6 / 33.1, pf-heading 8.0 / 7.9 / 8.9 / 11.4 / 15.4,
cond-viterbi 15.2 / 21.0 / 25.9 / 48.3 / 72.0.  The C4-only soft decoder
(beam) shares much of DCS's fragility (48.5 % at f = 0.1): in the bare,
locally normalised C4 model every state's outgoing row sums to one whatever
the frame shows, so later frames hardly penalise a wrong state (the
smoothed marginals equal the filtered ones).  cond-viterbi, which adds the
C64 (c64_weight 0.5), degrades much less (21.0 % at f = 0.1; 48.0 % without
the C64, in the previous run) but faster than hmm-smooth.  Best soft
decoder (pf-heading) gains over DCS: 13.1 points clean, 56.5 at σ = 2, 51.9
at f = 0.1.

    python experiments/noise.py [--workers N] [--dask ADDRESS] [--quick]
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

NAME = "noise"
DECODERS = ("dcs", "c64", "hmm-smooth", "hmm-filter", "cond-viterbi", "beam", "pf-heading")
LEVELS = {"gauss": (0.0, 0.5, 1.0, 2.0, 4.0), "swap": (0.0, 0.1, 0.2, 0.4, 0.6)}
QUICK_LEVELS = {"gauss": (0.0, 2.0), "swap": (0.0, 0.4)}


# ------------------------------------------------------------ corruption
def temperature(loss, log_proba, observed) -> np.ndarray:
    """Per-classifier temperature τ̂ with log_proba ≈ log_softmax(−loss / τ̂).

    loss, log_proba : (T, …, K) — the last axis is the classifier's classes;
    the middle axes (e.g. the 64 C4s) each get their own τ̂.  Least squares
    on the class-centred values of the observed frames; returns (…) floats
    (1.0 where the losses are constant).
    """
    L = np.asarray(loss, float)[observed]
    P = np.asarray(log_proba, float)[observed]
    dl = L - L.mean(-1, keepdims=True)
    dp = P - P.mean(-1, keepdims=True)
    # dp ≈ −dl / τ  →  1/τ = −Σ dl·dp / Σ dl²
    num = -(dl * dp).sum(axis=(0, -1))
    den = (dl * dl).sum(axis=(0, -1))
    inv = np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)
    return 1.0 / np.where(inv > 0, inv, 1.0)


def _gauss_pair(loss, log_proba, sigma, rng, observed):
    from scipy.special import log_softmax
    eps = rng.normal(size=log_proba.shape)
    eps[~observed] = 0.0
    tau = temperature(loss, log_proba, observed)
    noisy_lp = log_softmax(log_proba + sigma * eps, axis=-1)
    noisy_loss = loss - tau[..., None] * sigma * eps
    noisy_lp[~observed] = log_proba[~observed]          # missing rows stay as they were
    return noisy_loss, noisy_lp


def corrupt(arrays, kind: str, level: float, seed: int):
    """A corrupted copy of ``arrays`` (a ScoreArrays-like object with c4_loss,
    c4_log_proba (T, S, 4), c64_loss, c64_log_proba (T, S), class_log_prior,
    missing, c4_learners, c64_learners).

    kind "gauss": Gaussian noise of scale ``level`` (natural-log units) on
    every log-probability, renormalised; losses moved by −τ̂·noise.
    kind "swap": a fraction ``level`` of the observed frames takes all its
    scores from another observed frame (drawn with ``seed``).
    Level 0 returns the arrays unchanged (the same object).
    """
    from dataclasses import replace

    from hmmgait.errors import HmmgaitError

    if kind not in LEVELS:
        raise HmmgaitError(f"noise kind must be one of {sorted(LEVELS)}, got {kind!r}")
    level = float(level)
    if not np.isfinite(level) or level < 0 or (kind == "swap" and level > 1):
        raise HmmgaitError(f"noise level for {kind!r} must be "
                           f"{'in [0, 1]' if kind == 'swap' else '≥ 0'}, got {level}")
    if level == 0.0:
        return arrays
    rng = np.random.default_rng([int(seed), 12, 0 if kind == "gauss" else 1])
    observed = ~np.asarray(arrays.missing, bool)
    names = ("c4_loss", "c4_log_proba", "c64_loss", "c64_log_proba")
    new = {n: (None if getattr(arrays, n) is None else np.array(getattr(arrays, n), float))
           for n in names}
    if kind == "gauss":
        for a, b in (("c4_loss", "c4_log_proba"), ("c64_loss", "c64_log_proba")):
            if new[b] is not None:
                new[a], new[b] = _gauss_pair(new[a], new[b], level, rng, observed)
    else:
        idx = np.flatnonzero(observed)
        n = int(round(level * idx.size))
        hit = rng.choice(idx, size=n, replace=False)
        # a donor other than the frame itself (when there is one)
        donor = idx[rng.integers(idx.size, size=n)]
        if idx.size > 1:
            same = donor == hit
            while same.any():
                donor[same] = idx[rng.integers(idx.size, size=int(same.sum()))]
                same = donor == hit
        for k, v in new.items():
            if v is not None:
                v[hit] = v[donor]
    return replace(arrays, **new)


def with_arrays(prepared, arrays):
    """``prepared`` (a PreparedScenario) whose scored video carries ``arrays``."""
    from dataclasses import replace
    return replace(prepared, scored=replace(prepared.scored, arrays=arrays))


# ------------------------------------------------------------------- task
KEEP = ("decoder", "seed", "e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te",
        "trajectory_error", "binary_evaluations_per_frame", "recovery_frames", "pose_changes")


def task(seed: int, frames: int, kind: str, level: float, decoders=DECODERS) -> list:
    """Report records (one per decoder, trimmed to ``KEEP``) of the bed's
    ``seed`` with its scores corrupted by ``kind`` at ``level``."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    prepared = scored_scenario(C.BED[0], C.BED[1], int(seed), int(frames))
    bank, _ = default_models("hog")
    noisy = with_arrays(prepared, corrupt(prepared.scored.arrays, kind, level, seed))
    records, _, _ = decode_and_score(noisy, bank, list(decoders), {}, seed=int(seed))
    out = []
    for r in records:
        out.append({k: r.get(k) for k in KEEP} | {"kind": kind, "level": float(level)})
    return out


# ------------------------------------------------------------------- main
def summarise(results, decoders=DECODERS) -> list:
    """Rows (one per kind × level × decoder) of mean ± sd over seeds."""
    groups = {}
    for recs in results:
        for r in recs:
            groups.setdefault((r["kind"], r["level"], r["decoder"]), []).append(r)
    rows = []
    for (kind, level, dec), rs in groups.items():
        rows.append({"kind": kind, "level": level, "decoder": dec,
                     **{k: C.mean_spread([r[k] for r in rs])
                        for k in ("e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te",
                                  "binary_evaluations_per_frame")}})
    order = {d: i for i, d in enumerate(decoders)}
    rows.sort(key=lambda r: (r["kind"], r["level"], order.get(r["decoder"], 99)))
    return rows


def figure(rows, decoders=DECODERS):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = sorted({r["kind"] for r in rows})
    fig, axes = plt.subplots(2, len(kinds), figsize=(5.5 * len(kinds), 7), squeeze=False)
    for j, kind in enumerate(kinds):
        for i, metric in enumerate(("e_pose_te", "e_view_te")):
            ax = axes[i, j]
            for d in decoders:
                rs = [r for r in rows if r["kind"] == kind and r["decoder"] == d]
                if not rs:
                    continue
                x = [r["level"] for r in rs]
                y = np.array([r[metric]["mean"] for r in rs], float)
                e = np.array([r[metric]["sd"] for r in rs], float)
                style = "k-o" if d == "dcs" else "-o"
                ax.errorbar(x, y, yerr=e, fmt=style, ms=3, capsize=2, label=d,
                            lw=2 if d == "dcs" else 1)
            ax.set_xlabel("noise σ (log-prob units)" if kind == "gauss"
                          else "fraction of frames with another frame's scores")
            ax.set_ylabel(f"{metric} (%)")
            ax.set_title(f"{kind}: {metric}")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def answer_text(rows) -> str:
    """One paragraph of numbers: each decoder's e_pose / e_view at the clean and
    the worst level of each kind, and the best soft decoder's margin over DCS."""
    parts = []
    for kind in sorted({r["kind"] for r in rows}):
        lv = sorted({r["level"] for r in rows if r["kind"] == kind})
        lo, hi = lv[0], lv[-1]
        get = {(r["level"], r["decoder"]): r for r in rows if r["kind"] == kind}
        cells = []
        for d in DECODERS:
            if (lo, d) in get and (hi, d) in get:
                a, b = get[(lo, d)], get[(hi, d)]
                cells.append(f"{d} {a['e_pose_te']['mean']:.1f}→{b['e_pose_te']['mean']:.1f} / "
                             f"{a['e_view_te']['mean']:.1f}→{b['e_view_te']['mean']:.1f}")
        soft = [d for d in DECODERS if d not in ("dcs", "c64") and (hi, d) in get]
        best = {}
        for level in lv:
            if (level, "dcs") not in get or not soft:
                continue
            b = min(soft, key=lambda d: get[(level, d)]["e_pose_te"]["mean"])
            best[level] = (b, get[(level, "dcs")]["e_pose_te"]["mean"]
                           - get[(level, b)]["e_pose_te"]["mean"])
        gap = ", ".join(f"{lvl:g}: {b} by {g:.1f}" for lvl, (b, g) in best.items())
        parts.append(f"{kind} ({lo:g}→{hi:g}), e_pose/e_view TE %: " + "; ".join(cells)
                     + f". Best soft decoder's e_pose gain over DCS per level: {gap}.")
    return " ".join(parts)


def main(argv=None) -> int:
    from hmmgait.sweep.runner import Task

    args = C.parser(__doc__).parse_args(argv)
    bed = C.bed_args(args)
    levels = QUICK_LEVELS if args.quick else LEVELS
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task",
                  {"seed": s, "frames": bed["frames"], "kind": kind, "level": float(lv),
                   "decoders": list(DECODERS)}, label=f"{kind} {lv:g} seed {s}")
             for kind, lvs in levels.items() for lv in lvs for s in bed["seeds"]]
    results = C.run_tasks(tasks, args, NAME)
    rows = summarise(results)
    seconds = time.perf_counter() - t0
    answer = answer_text(rows)
    setup = (C.bed_text(bed) + f"; noise kinds {dict(levels)}; decoders "
             f"{', '.join(DECODERS)} (defaults). e_* in %, mean ± sd over seeds.")
    C.finish(
        args.out, NAME, argv, seconds, question=__doc__.splitlines()[0], setup=setup,
        answer=answer, rows=rows,
        columns=["kind", "level", "decoder", "e_pose_te", "e_view_te", "e_pose_no_te",
                 "e_view_no_te", "binary_evaluations_per_frame"],
        headers=["noise", "level", "decoder", "e_pose TE", "e_view TE", "e_pose no TE",
                 "e_view no TE", "SVMs/frame"],
        figure=figure(rows),
        extra={"records": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
