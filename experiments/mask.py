"""Hard mask vs leaky mask vs no mask: how much does the paper's transition graph do?

Question: every decoder restricts moves to the paper's 64-state graph (stay,
advance, advance turning ±1 view).  What happens to e_pose / e_view when
the mask leaks — a probability ``leak`` spread uniformly over the 60
off-graph states of each row — or when there is no mask at all, and how
often do the decoded paths then leave the graph?

Set-up: the standard bed (s2, circle r = 5 m, h = 10 m, 787 frames,
scenario seeds 0, 1, 2), default HOG bank.  Leaks 0 (the hard mask), 1e-6,
1e-3, 1e-2, 0.1, 0.5 (off-graph mass = on-graph mass) and 60/64 ("no
mask": each off-graph state gets 1/64, as much as an average successor),
plus, for the HMM, ``uniform`` (a fully connected uniform matrix:
``Transitions(p_stay=1/4, p_turn_minus=p_turn_plus=1/3, leak=60/64)``, no
graph at all).  hmm-smooth and hmm-viterbi use the library's ``leak``
option (dense kernels).  The conditional model has no ``leak`` (its C4s
only score successors), so cond-viterbi's leaky variant is built here:
row i of step t puts (1 − leak)·P_C4(k | i, x_t) on successor k and leak/60 on
each other state, from cond-viterbi's own start, decoded by the dense
Viterbi kernel (leak 0 of this construction is checked against
cond-viterbi frame for frame).  ``off_graph``: % of decoded frame-to-frame
moves that are not graph moves (the truth's own rate is given too: the
synthetic walker occasionally turns without advancing the pose).  Figures:
e_pose / e_view in % with transitional errors (TE), mean ± sd over seeds.

Answer (run on the full bed, 787 frames × 3 seeds): the graph mask helps
but a small leak costs nothing.  e_pose / e_view TE % (decoded moves off
the graph): hmm-smooth hard 14.3 / 5.6 (0.25 % — per-frame marginals can
step off the graph even under a hard mask), leak 1e-6 … 1e-2 14.3 /
5.6–5.7, 0.1 14.7 / 5.6 (0.4 %), 0.5 15.7 / 5.3 (1.2 %), no mask (60/64)
17.2 / 6.4 (4.9 %), uniform 18.0 / 8.2 (10.0 %); hmm-viterbi hard 14.7 /
5.2 (0 %), up to 1e-2 the same, 0.1 15.0 / 5.5 (0.2 %), 0.5 15.7 / 5.6 (0.6
%), no mask 17.7 / 5.9 (3.5 %), uniform 18.0 / 8.2 (10.0 %); cond-viterbi
hard 15.2 ± 1.3 / 5.9 ± 1.1 (0 %), identical on every frame up to leak 0.5,
no mask 16.6 ± 1.4 / 6.8 ± 1.3 (1.5 %; 84 frames differ from cond-viterbi)
— with each frame's C64 now read (c64_weight 0.5) the conditional model no
longer needs the mask more than the HMM (+1.5 points of e_pose without it,
the HMM decoders +2.9 and +3.0; without the C64, in the previous run, no
mask cost it 47.9 / 18.8: its C4s only score successors, so nothing scored
an off-graph move).  The true paths leave the graph on 0.81 % of moves
(turns without a pose change).  The leak-0 dense construction equals
cond-viterbi on every frame.

    python experiments/mask.py [--workers N] [--dask ADDRESS] [--quick]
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

NAME = "mask"
NO_MASK = 60.0 / 64.0
LEAKS = (0.0, 1e-6, 1e-3, 1e-2, 0.1, 0.5, NO_MASK, "uniform")
HMM_DECODERS = ("hmm-smooth", "hmm-viterbi")


def off_graph_fraction(path, state_space=None) -> float:
    """% of the frame-to-frame moves of ``path`` that are not moves of the graph
    (NaN for a path of fewer than 2 frames)."""
    from hmmgait.graph.states import DEFAULT_STATE_SPACE

    ss = state_space or DEFAULT_STATE_SPACE
    p = np.asarray(path)
    if p.size < 2:
        return float("nan")
    return 100.0 * ss.path_violations(p).size / (p.size - 1)


def leak_label(leak) -> str:
    if leak == "uniform":
        return "uniform (no graph)"
    if leak == 0:
        return "hard mask"
    if abs(float(leak) - NO_MASK) < 1e-12:
        return "no mask (60/64)"
    return f"leak {float(leak):g}"


def hmm_transitions(leak):
    """The HMM prior at ``leak`` (the default tied parameters), or the uniform matrix."""
    from hmmgait.graph.transitions import Transitions

    if leak == "uniform":
        return Transitions(p_stay=0.25, p_turn_minus=1 / 3, p_turn_plus=1 / 3, leak=NO_MASK)
    return Transitions(leak=float(leak))


def leaky_conditional(succ, lt, leak: float):
    """Dense (S, S) successors and (T, S, S) log-transitions of the
    conditional model with ``leak`` spread over the off-graph states.

    succ : (S, 4) successor table; lt : (T, S, 4) log P(successor k | i, x_t)
    (rows sum to 1 in probability).  On-graph entries become
    log((1 − leak)·P), off-graph ones log(leak / (S − n_i)), n_i the row's
    distinct successors; leak = 0 gives −inf off the graph (the hard mask).
    """
    from hmmgait.graph.kernels import dense_successors

    succ = np.asarray(succ)
    T, S, K = lt.shape
    n_on = np.array([len(set(r)) for r in succ])
    with np.errstate(divide="ignore"):
        off = np.log(leak / (S - n_on)) if leak > 0 else np.full(S, -np.inf)
        on = np.log1p(-leak) + lt
    dense = np.repeat(np.repeat(off[None, :, None], S, axis=2), T, axis=0)
    rows = np.arange(S)[:, None]
    # successors listed twice would be summed; the paper's graph has 4 distinct ones
    for k in range(K):
        dense[:, rows[:, 0], succ[:, k]] = on[:, :, k]
    return dense_successors(S), dense


def cond_viterbi_leaky(scores, leak: float, init_state=None):
    """(path, info) of cond-viterbi (defaults) with a leaky mask."""
    from hmmgait.decode import registry
    from hmmgait.decode.conditional import conditional_inputs
    from hmmgait.graph import kernels as K

    cfg = registry.config("cond-viterbi")
    ss = scores.state_space
    succ, lt, emit, observed, log_init, info = conditional_inputs(scores, ss, init_state, cfg)
    lt = np.broadcast_to(lt, (emit.shape[0],) + succ.shape) if lt.ndim == 2 else lt
    dsucc, dlt = leaky_conditional(succ, np.asarray(lt, float), float(leak))
    path, _ = K.viterbi(dsucc, dlt, emit, observed, log_init)
    return np.asarray(path, np.int64), info


def _record(true, states, missing, ss):
    from hmmgait.evaluation import metrics
    rec = dict(metrics.error_rates(true, states, missing, ss))
    return {k: rec[k] for k in ("e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te")}


def task(seed: int, frames: int, leaks=LEAKS) -> list:
    """Rows ``{"decoder", "leak", metrics…, "off_graph"}``."""
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    prepared = scored_scenario(C.BED[0], C.BED[1], int(seed), int(frames))
    bank, _ = default_models("hog")
    true = prepared.true_states
    out = []
    truth_off = off_graph_fraction(true)
    for leak in leaks:
        tr = hmm_transitions(leak)
        recs, decs, _ = decode_and_score(prepared, bank, list(HMM_DECODERS),
                                         {d: {"transitions": tr} for d in HMM_DECODERS},
                                         seed=int(seed))
        for r in recs:
            out.append({"decoder": r["decoder"], "leak": leak, "label": leak_label(leak),
                        "seed": int(seed),
                        **{k: r[k] for k in ("e_pose_te", "e_view_te", "e_pose_no_te",
                                             "e_view_no_te")},
                        "off_graph": off_graph_fraction(decs[r["decoder"]].states),
                        "truth_off_graph": truth_off})
    scores = prepared.scored.scores()
    (ref,), decs, _ = decode_and_score(prepared, bank, ["cond-viterbi"], {}, seed=int(seed))
    ref_path = decs["cond-viterbi"].states
    for leak in leaks:
        if leak == "uniform":
            continue                  # no C4 evidence would be left: not a decoder
        path, _ = cond_viterbi_leaky(scores, float(leak))
        out.append({"decoder": "cond-viterbi", "leak": leak, "label": leak_label(leak),
                    "seed": int(seed), **_record(true, path, scores.missing, scores.state_space),
                    "off_graph": off_graph_fraction(path), "truth_off_graph": truth_off,
                    "differs_from_cond_viterbi": int(np.count_nonzero(path != ref_path))})
    return out


def summarise(results) -> list:
    groups = {}
    for rows in results:
        for r in rows:
            groups.setdefault((r["decoder"], r["label"]), []).append(r)
    out = []
    for (dec, label), rs in groups.items():
        row = {"decoder": dec, "mask": label, "leak": rs[0]["leak"]}
        for k in ("e_pose_te", "e_view_te", "e_pose_no_te", "e_view_no_te", "off_graph",
                  "truth_off_graph"):
            row[k] = C.mean_spread([r[k] for r in rs])
        row["off_graph_text"] = f"{row['off_graph']['mean']:.2f} ± {row['off_graph']['sd']:.2f}"
        if "differs_from_cond_viterbi" in rs[0]:
            row["differs_from_cond_viterbi"] = sum(r["differs_from_cond_viterbi"] for r in rs)
        out.append(row)
    order = list(HMM_DECODERS) + ["cond-viterbi"]
    out.sort(key=lambda r: order.index(r["decoder"]) if r["decoder"] in order else 99)
    return out


def figure(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(r["mask"] for r in rows))
    decs = list(dict.fromkeys(r["decoder"] for r in rows))
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    x = np.arange(len(labels))
    w = 0.8 / len(decs)
    for ax, metric, title in ((axes[0], "e_pose_te", "e_pose TE (%)"),
                              (axes[1], "e_view_te", "e_view TE (%)"),
                              (axes[2], "off_graph", "decoded moves off the graph (%)")):
        for i, d in enumerate(decs):
            get = {r["mask"]: r for r in rows if r["decoder"] == d}
            y = [get[lab][metric]["mean"] if lab in get else np.nan for lab in labels]
            e = [get[lab][metric]["sd"] if lab in get else 0 for lab in labels]
            ax.bar(x + (i - (len(decs) - 1) / 2) * w, y, width=w, yerr=e, capsize=2, label=d)
        if metric == "off_graph":
            t = rows[0]["truth_off_graph"]["mean"]
            ax.axhline(t, color="k", ls=":", label=f"truth ({t:.2f} %)")
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=35, ha="right", fontsize=7)
        ax.set_ylabel(title)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    return fig


def answer_text(rows) -> str:
    parts = []
    for d in dict.fromkeys(r["decoder"] for r in rows):
        rs = [r for r in rows if r["decoder"] == d]
        parts.append(f"{d}: " + ", ".join(
            f"{r['mask']} {r['e_pose_te']['mean']:.1f}/{r['e_view_te']['mean']:.1f} "
            f"(off-graph {r['off_graph']['mean']:.1f} %)" for r in rs))
    chk = [r for r in rows if r["decoder"] == "cond-viterbi" and r["leak"] == 0.0]
    tail = ""
    if chk:
        tail = (f" The dense leak-0 construction differs from cond-viterbi on "
                f"{chk[0]['differs_from_cond_viterbi']} frames (all seeds).")
    t = rows[0]["truth_off_graph"]["mean"]
    return ("e_pose/e_view TE % (decoded moves off the graph). " + ". ".join(parts)
            + f". The true paths leave the graph on {t:.2f} % of moves." + tail)


def main(argv=None) -> int:
    from hmmgait.sweep.runner import Task

    args = C.parser(__doc__).parse_args(argv)
    bed = C.bed_args(args)
    leaks = (0.0, 1e-2, NO_MASK, "uniform") if args.quick else LEAKS
    t0 = time.perf_counter()
    tasks = [Task(f"experiments.{NAME}:task",
                  {"seed": s, "frames": bed["frames"], "leaks": list(leaks)},
                  label=f"seed {s}") for s in bed["seeds"]]
    results = C.run_tasks(tasks, args, NAME)
    rows = summarise(results)
    seconds = time.perf_counter() - t0
    answer = answer_text(rows)
    setup = (C.bed_text(bed) + f"; leaks {[leak_label(v) for v in leaks]} for "
             f"{', '.join(HMM_DECODERS)} (library leak option) and cond-viterbi (leaky "
             "conditional model built in this script). e_* in %, mean ± sd over seeds; "
             "off_graph: % of decoded moves that are not graph moves.")
    C.finish(
        args.out, NAME, argv, seconds, question=__doc__.splitlines()[0], setup=setup,
        answer=answer,
        rows=rows, columns=["decoder", "mask", "e_pose_te", "e_view_te", "e_pose_no_te",
                            "e_view_no_te", "off_graph_text"],
        headers=["decoder", "mask", "e_pose TE", "e_view TE", "e_pose no TE", "e_view no TE",
                 "off-graph moves (%)"],
        figure=figure(rows),
        extra={"records": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
