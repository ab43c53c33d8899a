"""Online (filter, fixed lag L) vs offline smoothing: accuracy against latency.

Question: how much accuracy does an online decoder give up against the
offline smoothers, and how many frames of look-ahead (latency) buy it back?

Set-up: the standard bed (s2, circle r = 5 m, h = 10 m, 787 frames, 30 fps,
seeds 0, 1, 2; default HOG bank, scored once and cached).  Online:
``hmm-filter`` (latency 0), ``hmm-lag`` with L = 0, 2, 5, 10, 20, 40 frames,
``pf-heading-lag`` (``pf-heading`` reported 20 frames late)
(the state of frame t is decided when frame t + L arrives), ``pf`` (discrete
particle filter) and ``pf-heading`` (continuous particle filter), and
``dcs`` (greedy, latency 0) as the paper's reference.  Offline (the whole
video before the first answer): ``hmm-smooth``, ``hmm-viterbi``,
``cond-smooth`` (default ``combine="conditional"``) and ``cond-smooth``
with ``combine="hybrid", evidence_weight="auto"``.  Latency is given in frames and in seconds at the
scenario's frame rate; an offline decoder's latency is the video's length
(T − 1 frames for frame 1).  The latency of each configuration is also
*measured* on a random score source (:func:`measured_latency`: change the
scores of frame u and find the earliest frame whose output changes).
``kernel_ms_per_frame`` is the decoder's own compute per frame.

Answer (run of 2026-12-16, 3 seeds, e_pose / e_view with TE, %, mean ± sd):
almost nothing is lost online.  ``hmm-filter`` (latency 0) gives 15.0 ± 1.8
/ 4.0 ± 0.7 against ``hmm-smooth`` 14.3 ± 0.7 / 5.6 ± 0.7 and
``hmm-viterbi`` 14.7 ± 1.0 / 5.2 ± 1.0: 0.7 points of e_pose, and the
filter is 1.6 points *better* on e_view.  ``hmm-lag`` closes the e_pose gap
by L = 10 frames (0.33 s: 14.3 ± 0.7 / 5.5 ± 1.0) and is identical to the
smoother from L = 20 on; L = 2 (0.07 s) already gives 14.8 / 4.2.  The best
decoder of all is online: ``pf-heading`` 8.0 ± 0.5 / 4.5 ± 1.2 at latency
0; ``pf`` 15.5 / 4.0 and ``dcs`` 21.1 ± 7.5 / 9.0 ± 2.6.  Twenty frames of
look-ahead (0.67 s, measured latency 20) make it better still:
``pf-heading-lag`` 6.2 ± 0.3 / 3.9 ± 0.3, the best of all.  The conditional
model's smoother is now a true smoother: it reads each frame's C64
(c64_weight 0.5), so its smoothed marginals are no longer the filtered ones
and its measured look-ahead is the whole probe span (90 frames, as
hmm-smooth's; 30 before, its HMM-smoothed start of frames 1–45 only):
``cond-smooth`` 15.1 ± 1.0 / 5.5 ± 0.6 and the ``hybrid`` smoother 15.3 ±
1.2 / 5.6 ± 0.6, both behind hmm-smooth on e_pose.  The remaining HMM
errors are transitional (e_pose without TE ≤ 0.2 %).  Cost: hmm-lag's
compute grows about linearly with L — at L = 40 about 7–11 times the
filter's per frame (wall time on the shared machine, which varies between
runs: 5.75 and 2.79 ms/frame at L = 40 against the filter's 0.85 and 0.25
in two runs).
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

NAME = "online_offline"
LAGS = (0, 2, 5, 10, 20, 40)
ONLINE = ("hmm-filter", "pf", "pf-heading", "dcs")
OFFLINE = ("hmm-smooth", "hmm-viterbi", "cond-smooth")
#: marginals differing by more than this count as changed (measured_latency)
ATOL = 1e-15
FIGURES = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te")


def configurations(lags=LAGS):
    """``[(label, decoder, options)]``: every configuration the experiment runs."""
    out = [(d, d, {}) for d in ONLINE]
    out += [(f"hmm-lag L={int(L)}", "hmm-lag", {"lag": int(L)}) for L in lags]
    # the continuous particle filter reported 20 frames late (fixed-lag smoothing)
    out.append(("pf-heading-lag", "pf-heading-lag", {}))
    out += [(d, d, {}) for d in OFFLINE]
    # the conditional model's smoother with real look-ahead (unnormalised rows)
    out.append(("cond-smooth hybrid", "cond-smooth", {"combine": "hybrid",
                                                      "evidence_weight": "auto"}))
    return out


def latency_frames(decoder: str, options: dict, n_frames: int) -> int:
    """Frames between a frame's arrival and its decoded state (nominal).

    0 for the filters and DCS, L for ``hmm-lag``, ``n_frames − 1`` for the
    offline decoders (frame 1 is decided when the last frame has arrived).
    """
    if decoder == "hmm-lag":
        return min(int(options["lag"]), n_frames - 1)
    if decoder == "pf-heading-lag":
        from hmmgait.decode import registry
        # the configuration's look-ahead in frames (⅔ s at the scenarios' 30 fps)
        return min(int(registry.config(decoder, **options).filter_options()["lag"]),
                   n_frames - 1)
    if decoder in ONLINE or decoder == "c64":
        return 0
    if decoder in OFFLINE or decoder in ("cond-viterbi", "beam"):
        return n_frames - 1
    raise ValueError(f"no latency known for decoder {decoder!r}")


def _output(dec):
    """What a decoder commits to per frame: its states and (if any) marginals."""
    return dec.states, dec.marginals


def measured_latency(decoder: str, options: dict, make_scores, probes, seed: int = 0) -> int:
    """Latency in frames measured by perturbation.

    ``make_scores(u)`` returns a score source (u = None: the original; an
    integer: frame u's scores replaced).  For each probe frame u, the
    earliest frame t ≤ u whose decoded state or marginals differ from the
    original run gives a look-ahead of u − t; the result is the largest
    over the probes (0 when no earlier frame changes: an online decoder).
    """
    from hmmgait.decode import registry

    base_states, base_marg = _output(registry.decode(decoder, make_scores(None), seed=seed,
                                                     **options))
    worst = 0
    for u in probes:
        states, marg = _output(registry.decode(decoder, make_scores(int(u)), seed=seed,
                                               **options))
        changed = states[:u] != base_states[:u]
        if marg is not None and base_marg is not None:
            # above rounding (~1e-17: a locally normalised chain's β is 1 up to
            # rounding), far below any real influence within the look-ahead
            changed |= (np.abs(marg[:u] - base_marg[:u]) > ATOL).any(1)
        hit = np.flatnonzero(changed)
        if hit.size:
            worst = max(worst, int(u - hit[0]))
    return worst


def task(seed: int, frames: int, lags) -> list:
    """Every configuration on one bed seed: one row per configuration."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    scenario, height, _ = BED
    prepared = scored_scenario(scenario, height=height, seed=int(seed), frames=int(frames),
                               perspective="off", features="hog")
    bank, _ = default_models("hog")
    fps = float(prepared.scored.fps or 30.0)
    T = int(len(prepared.true_states))
    rows = []
    for label, decoder, options in configurations(lags):
        t0 = time.perf_counter()
        (rec,), _, _ = decode_and_score(prepared, bank, [decoder], {decoder: options},
                                        seed=int(seed))
        wall = time.perf_counter() - t0
        lat = latency_frames(decoder, options, T)
        rows.append({"config": label, "decoder": decoder, "options": options,
                     "mode": ("online" if decoder in ONLINE or decoder in ("hmm-lag", "pf-heading-lag")
                              else "offline"),
                     "seed": int(seed), "frames": T, "fps": fps,
                     "latency_frames": lat, "latency_s": lat / fps,
                     **{k: rec[k] for k in FIGURES},
                     "kernel_ms_per_frame": 1000.0 * rec["kernel_seconds"] / T,
                     "wall_seconds": wall})
    return rows


def random_source(T: int = 120, seed: int = 0):
    """``make_scores(u)`` for :func:`measured_latency`: a noisy walk on the graph
    (``hmmgait.bench.kernels.make_problem``) as C64 and C4 scores."""
    from hmmgait.bench.kernels import make_problem
    from hmmgait.decode.scores import ArrayScores

    ss, _, emit = make_problem(T, seed)
    # flatter than make_problem's: the smoothers' look-back then outlasts the
    # longest lag before the influence of one frame falls below ATOL
    emit = 0.3 * emit
    rng = np.random.default_rng([seed, 1])
    c4 = rng.normal(size=(T, ss.n_states, 4))
    spare = rng.normal(size=(T, ss.n_states)) * 3.0
    spare4 = rng.normal(size=(T, ss.n_states, 4)) * 3.0

    def make(u):
        e, c = emit.copy(), c4.copy()
        if u is not None:
            e[u], c[u] = spare[u], spare4[u]
        return ArrayScores(c64_log_proba=e, c4_loss=c, state_space=ss)
    return make


def aggregate(rows) -> list:
    """Mean ± sd over seeds per configuration, in configuration order."""
    out = []
    for cfg in dict.fromkeys(r["config"] for r in rows):
        rs = [r for r in rows if r["config"] == cfg]
        first = rs[0]
        agg = {k: first[k] for k in ("config", "decoder", "options", "mode", "latency_frames",
                                      "latency_s", "fps")}
        agg["frames"] = int(np.mean([r["frames"] for r in rs]))
        agg["seeds"] = [r["seed"] for r in rs]
        for k in FIGURES + ("kernel_ms_per_frame",):
            agg[k] = mean_spread([r[k] for r in rs])
        out.append(agg)
    return out


def figure(agg):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    T = max(a["frames"] for a in agg)
    lag = [a for a in agg if a["decoder"] == "hmm-lag"]
    for ax, key, title in ((axes[0], "e_pose_te", "e_pose (TE) %"),
                           (axes[1], "e_view_te", "e_view (TE) %")):
        x = [max(a["latency_frames"], 0.5) for a in lag]
        ax.errorbar(x, [a[key]["mean"] for a in lag], yerr=[a[key]["sd"] for a in lag],
                    marker="o", label="hmm-lag (L = 0 … 40)", capsize=3)
        for a in agg:
            if a["decoder"] == "hmm-lag":
                continue
            xa = max(a["latency_frames"], 0.5)
            ax.errorbar([xa], [a[key]["mean"]], yerr=[a[key]["sd"]], marker="s"
                        if a["mode"] == "offline" else "^", capsize=3, linestyle="none",
                        label=a["config"])
        ax.set_xscale("log")
        ax.set_xlabel("latency (frames; 0 drawn at 0.5; offline = whole video)")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        sec = ax.secondary_xaxis("top", functions=(lambda f: f / agg[0]["fps"],
                                                   lambda s: s * agg[0]["fps"]))
        sec.set_xlabel("latency (s)")
    axes[0].set_ylabel("error % (mean ± sd over seeds)")
    axes[1].legend(fontsize=7, loc="best")
    fig.suptitle(f"{BED[0]} h = {BED[1]:g} m, {T} frames: accuracy against latency")
    fig.tight_layout()
    return fig


def answer_text(agg) -> str:
    """The measured answer (numbers from ``agg``)."""
    by = {a["config"]: a for a in agg}
    f = lambda c, k: by[c][k]["mean"]                              # noqa: E731
    best_off = min(OFFLINE, key=lambda c: f(c, "e_pose_te"))
    lags = [a for a in agg if a["decoder"] == "hmm-lag"]
    target = f("hmm-smooth", "e_pose_te")
    close = [a for a in lags if a["e_pose_te"]["mean"] <= target + 1.0]
    first = close[0]["config"] if close else None
    return (f"hmm-filter {f('hmm-filter', 'e_pose_te'):.1f} / {f('hmm-filter', 'e_view_te'):.1f} % "
            f"(e_pose / e_view, TE) against hmm-smooth {f('hmm-smooth', 'e_pose_te'):.1f} / "
            f"{f('hmm-smooth', 'e_view_te'):.1f} % and the best offline ({best_off}) "
            f"{f(best_off, 'e_pose_te'):.1f} / {f(best_off, 'e_view_te'):.1f} %; "
            + ", ".join(f"L={a['options']['lag']}: {a['e_pose_te']['mean']:.1f} / "
                        f"{a['e_view_te']['mean']:.1f}" for a in lags)
            + (f". {first} ({close[0]['latency_s']:.2f} s) is within 1 point of hmm-smooth's "
               f"e_pose." if first else ". No lag up to 40 frames comes within 1 point of "
               "hmm-smooth's e_pose.")
            + f" pf {f('pf', 'e_pose_te'):.1f} / {f('pf', 'e_view_te'):.1f}, pf-heading "
              f"{f('pf-heading', 'e_pose_te'):.1f} / {f('pf-heading', 'e_view_te'):.1f}, "
              f"dcs {f('dcs', 'e_pose_te'):.1f} / {f('dcs', 'e_view_te'):.1f}.")



def main(argv=None) -> int:
    from hmmgait.sweep import Task

    args = parser(__doc__).parse_args(argv)
    bed = bed_args(args)
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task", {"seed": s, "frames": bed["frames"],
                                               "lags": list(LAGS)}, label=f"seed {s}")
             for s in bed["seeds"]]
    rows = [r for rs in run_tasks(tasks, args, NAME) for r in rs]
    agg = aggregate(rows)
    make = random_source(T=120, seed=0)
    probes = (30, 60, 90)
    measured = {label: measured_latency(d, o, make, probes) for label, d, o in configurations()}
    for a in agg:
        a["measured_latency_frames_random_source"] = measured[a["config"]]
    measured_note = ("latency measured on a 120-frame random source by perturbing frames "
                     f"{probes}: " + ", ".join(f"{k} {v}" for k, v in measured.items()))
    measured_answer = answer_text(agg)
    seconds = time.perf_counter() - t0
    setup = (f"{BED[0]} h = {BED[1]:g} m, {bed['frames']} frames at {agg[0]['fps']:g} fps, "
             f"seeds {bed['seeds']}, default HOG bank; figures in % (mean ± sd over seeds). "
             f"Offline latency = frames − 1. {measured_note}.")
    finish(args.out, NAME + ("-quick" if args.quick else ""), argv, seconds,
           question=header_question(__doc__),
           setup=setup,
           answer=header_answer(__doc__) + " Measured: " + measured_answer,
           rows=agg,
           columns=["config", "mode", "latency_frames", "latency_s",
                    "measured_latency_frames_random_source", "e_pose_te", "e_pose_no_te",
                    "e_view_te", "e_view_no_te", "kernel_ms_per_frame"],
           headers=["configuration", "mode", "latency (frames)", "latency (s)",
                    "measured latency (random source)", "e_pose TE", "e_pose no TE",
                    "e_view TE", "e_view no TE", "ms/frame"],
           figure=figure(agg),
           extra={"per_seed": rows}, printed=measured_answer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
