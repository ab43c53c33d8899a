"""Training cost and held-out quality of the classifier bank (C64 + 64 C4), JSON out.

    python benchmarks/bench_train.py --train DIR --test DIR [DIR …] [--json FILE]
                                     [--n-jobs 1,2] [--baseline-pairs 40]

``--train``/``--test`` are synth folders (``hmmgait synth --scenario train
--no-rgb``; held-out subjects e.g. ``--scenario s2 --seed 1``).  Measured in
one run:

* the whole bank's fit time (C64 = 2016 one-versus-one learners + 64 C4s)
  for each ``--n-jobs``, and, as the baseline the speed target is a ratio
  against, scikit-learn's liblinear ``LinearSVC(loss="hinge", dual=True)``
  timed on ``--baseline-pairs`` random pairs of the same data and
  extrapolated to the 2016 pair learners (``ratio = baseline / ours``);
* the model size on disk (``save_bank``);
* on each test folder: per-frame accuracy of C64; of every C4(s) on the
  frames whose true state is one of its successors (mean and worst over
  the C4s with such frames); of C4(true previous state) on frame t (what
  DCS sees when it is on track); and reliability (ECE, Brier, log loss)
  at τ = 1, at the calibrated temperatures and (C64) with the calibration
  the bank chose (pairwise coupling when it won on held-out data).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.special import log_softmax

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hmmgait.classify.bank import DEFAULT_TEMPERATURE, ClassifierBank  # noqa: E402
from hmmgait.classify.calibration import reliability  # noqa: E402
from hmmgait.classify.store import load_bank, save_bank  # noqa: E402
from hmmgait.commands.train import feature_info, load_training_data  # noqa: E402


def baseline_liblinear(X, y, n_pairs, seed=0):
    """Seconds per pair learner of LinearSVC (liblinear dual hinge), on random pairs."""
    from sklearn.svm import LinearSVC
    import warnings
    rng = np.random.default_rng(seed)
    S = int(y.max()) + 1
    pairs = set()
    while len(pairs) < n_pairs:
        a, b = sorted(rng.choice(S, 2, replace=False).tolist())
        if (y == a).any() and (y == b).any():
            pairs.add((a, b))
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for a, b in pairs:
            m = (y == a) | (y == b)
            LinearSVC(C=1.0, loss="hinge", dual=True, max_iter=10000).fit(
                X[m], np.where(y[m] == a, 1, -1))
    return (time.perf_counter() - t) / n_pairs


def evaluate(bank: ClassifierBank, X, y) -> dict:
    succ = bank.state_space.successors
    S = bank.state_space.n_states
    out = {"frames": int(len(y))}
    if bank.has_c64:
        L64 = bank.c64_loss(X)
        pred = L64.argmin(1)
        sp = bank.state_space
        out["c64_accuracy"] = float((pred == y).mean())
        dp = sp.pose_distance(sp.pose(pred), sp.pose(y))
        dv = sp.view_distance(sp.view(pred), sp.view(y))
        # the paper's figures: pose / view right, and right up to a transitional error (±1)
        out["c64_pose_accuracy"] = float((dp == 0).mean())
        out["c64_pose_accuracy_no_te"] = float((dp <= 1).mean())
        out["c64_view_accuracy"] = float((dv == 0).mean())
        out["c64_view_accuracy_no_te"] = float((dv <= 1).mean())
        out["c64_calibration"] = bank.c64_calibration_
        out["c64_reliability"] = {
            "before": reliability(log_softmax(-L64 / DEFAULT_TEMPERATURE, axis=1), y),
            "after_temperature": reliability(log_softmax(-L64 / bank.c64_temperature_, axis=1),
                                             y),
            "after": reliability(bank.c64_log_proba(X), y)}
    L4 = bank.c4_loss_all(X)                                   # (T, S, 4)
    acc, n = [], []
    for s in range(S):
        hit = succ[s][None, :] == y[:, None]                   # (T, 4)
        rows = np.flatnonzero(hit.any(1))
        if rows.size:
            k = hit[rows].argmax(1)
            acc.append(float((L4[rows, s].argmin(1) == k).mean()))
            n.append(int(rows.size))
    out["c4_successor_set_accuracy_mean"] = float(np.mean(acc))
    out["c4_successor_set_accuracy_weighted"] = float(np.average(acc, weights=n))
    out["c4_successor_set_accuracy_worst"] = float(np.min(acc))
    out["c4_evaluated"] = len(acc)
    # C4 of the true previous state on frame t (DCS on track); off-graph steps skipped
    prev, cur = y[:-1], y[1:]
    k = np.array([np.flatnonzero(succ[p] == c)[0] if (succ[p] == c).any() else -1
                  for p, c in zip(prev, cur)])
    ok = k >= 0
    t_idx = np.flatnonzero(ok) + 1
    Lp = L4[t_idx, prev[ok]]
    out["c4_true_previous_accuracy"] = float((Lp.argmin(1) == k[ok]).mean())
    lp_after = log_softmax(-Lp / bank.c4_temperature_[prev[ok]][:, None], axis=1)
    out["c4_reliability"] = {
        "before": reliability(log_softmax(-Lp / DEFAULT_TEMPERATURE, axis=1), k[ok]),
        "after": reliability(lp_after, k[ok])}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", required=True)
    ap.add_argument("--test", nargs="+", default=[])
    ap.add_argument("--json", default=None)
    ap.add_argument("--n-jobs", default="1",
                    help="comma list; only plug-in learners use threads (the default "
                         "learners are one serial libsvm pass plus one BLAS product)")
    ap.add_argument("--baseline-pairs", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    res = {"cpu_count": os.cpu_count()}
    t = time.perf_counter()
    X, y, _, params = load_training_data([args.train], "hog", progress=False, log=lambda *a: None)
    res["train_samples"], res["n_features"] = int(len(y)), int(X.shape[1])
    res["seconds_features_train"] = time.perf_counter() - t

    bank = None
    res["fit"] = []
    for nj in [int(v) for v in args.n_jobs.split(",")]:
        t = time.perf_counter()
        b = ClassifierBank(seed=args.seed, n_jobs=nj).fit(X, y, progress=False)
        res["fit"].append({"n_jobs": nj, "seconds_fit": b.fit_report_["seconds_fit"],
                           "seconds_total_with_calibration": time.perf_counter() - t})
        bank = bank or b
    res["training_report"] = {k: v for k, v in bank.fit_report_.items()
                              if not k.endswith("_counts")}
    n_learners = bank.c64_n_learners
    per = baseline_liblinear(X, y, args.baseline_pairs, args.seed)
    best = min(f["seconds_fit"] for f in res["fit"])
    res["baseline_liblinear"] = {"seconds_per_pair": per, "pairs_timed": args.baseline_pairs,
                                 "extrapolated_seconds_c64": per * n_learners,
                                 "ratio_baseline_over_ours": per * n_learners / best}

    with tempfile.TemporaryDirectory() as tmp:
        d = save_bank(bank, Path(tmp) / "m", feature_info("hog", params))
        res["model_bytes"] = int(sum(p.stat().st_size for p in d.iterdir()))
        t = time.perf_counter()
        loaded = load_bank(d)
        res["seconds_load"] = time.perf_counter() - t

    res["test"] = {}
    for folder in args.test:
        Xt, yt, per_f, _ = load_training_data([folder], "hog", progress=False,
                                              log=lambda *a: None)
        r = evaluate(loaded, Xt, yt)
        r["missing_frames"] = per_f[0]["missing"]
        res["test"][folder] = r
    text = json.dumps(res, indent=1)
    if args.json:
        Path(args.json).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
