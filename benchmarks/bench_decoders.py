"""Speed of the sparse kernels against hmmlearn and dynamax, as ratios measured in one run.

    python benchmarks/bench_decoders.py [--json FILE] [--frames 1652] [--videos 256] [--repeat 20]

On one video (default 1652 frames — Scenario 3's length — and the paper's
64 states) it times Viterbi and forward–backward (posterior marginals +
log-likelihood, i.e. ``kernels.marginals``; what hmmlearn's ``score_samples``
returns):

* hmmgait's numpy-backend kernels (compiled loops over the sparse 64×4
  predecessor table, :mod:`hmmgait.graph._loops`);
* hmmgait's JAX kernels (jit + lax.scan; compile excluded, float32 default
  and float64 via ``jax.enable_x64``);
* hmmlearn (C implementation, both its "log" and "scaling" variants, dense
  64×64 transition matrix with zeros off the graph) on the *same* emission
  scores, through a BaseHMM subclass whose per-frame log-likelihoods are the
  given scores;
* dynamax (``hmm_posterior_mode``, ``hmm_smoother`` without pairwise
  probabilities; jit, compile excluded, float32) on the same scores.

Then the batched JAX Viterbi and marginals over ``--videos`` padded videos
of random lengths up to ``--frames`` (float32 emissions), in frames per
second of real (unpadded) frames.  Every timing is the best of ``--repeat``
runs (least disturbed by other load on a shared machine); the JSON holds the
raw seconds, the ratios (baseline time / our time; > 1 = we are faster) with
the keys ``viterbi.speedup_vs_hmmlearn``, ``forward_backward.speedup_vs_hmmlearn``
(against hmmlearn's faster implementation), ``viterbi.speedup_vs_dynamax``,
``forward_backward.speedup_vs_dynamax`` and ``batch.frames_per_s``, and the
agreement checks (same Viterbi path, max marginal difference).
"""
from __future__ import annotations

import argparse
from importlib import metadata
import json
import platform
import sys
import time

import numpy as np


def _best_time(fn, repeat):
    """Best wall time of ``repeat`` runs: the least disturbed by other work on
    a shared machine (every contender is timed the same way)."""
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.min(times)), out


def _block(x):
    import jax
    return jax.block_until_ready(x)


from hmmgait.bench.kernels import hmmlearn_model, make_problem  # noqa: E402  (one home)


def run(frames=1652, videos=256, repeat=20, seed=0, batch_repeat=3):
    import jax
    from hmmgait.graph import kernels as K
    from hmmgait.graph import kernels_jax as KJ

    ss, tr, emit = make_problem(frames, seed)
    succ, lt = ss.successors, tr.log_probs(ss)
    li = np.full(64, -np.log(64))
    A = tr.matrix(ss)
    pi = np.exp(li)
    X = np.arange(frames)[:, None]
    res = {"frames": frames, "states": 64, "repeat": repeat, "seconds": {}, "agreement": {}}
    sec = res["seconds"]

    # ---- hmmlearn (both implementations), our numpy-backend kernels and dynamax,
    # timed round-robin (one run of each per round, best over the rounds) so that
    # load from other work on a shared machine hits every contender alike
    from dynamax.hidden_markov_model import hmm_posterior_mode, hmm_smoother
    import jax.numpy as jnp
    dyn_vit = jax.jit(hmm_posterior_mode)
    # hmm_smoother's own jit traces compute_trans_probs (it cannot be False there):
    # jit the undecorated function with it fixed, so dynamax skips the (T, S, S)
    # pairwise probabilities as we do
    dyn_fb = jax.jit(lambda p0, A_, ll: hmm_smoother.__wrapped__(p0, A_, ll,
                                                                 compute_trans_probs=False))
    d_args = (jnp.asarray(pi, jnp.float32), jnp.asarray(A, jnp.float32),
              jnp.asarray(emit, jnp.float32))
    models = {impl: hmmlearn_model(emit, A, pi, impl) for impl in ("log", "scaling")}
    contenders = {
        "hmmlearn_log_viterbi": lambda: models["log"].decode(X, algorithm="viterbi"),
        "hmmlearn_log_forward_backward": lambda: models["log"].score_samples(X),
        "hmmlearn_scaling_viterbi": lambda: models["scaling"].decode(X, algorithm="viterbi"),
        "hmmlearn_scaling_forward_backward": lambda: models["scaling"].score_samples(X),
        "numpy_viterbi": lambda: K.viterbi(succ, lt, emit, None, li),
        "numpy_forward_backward": lambda: K.marginals(succ, lt, emit, None, li),
        "dynamax_viterbi": lambda: _block(dyn_vit(*d_args)),
        "dynamax_forward_backward": lambda: _block(dyn_fb(*d_args).smoothed_probs),
    }
    outs = {name: fn() for name, fn in contenders.items()}   # compile / load / warm up
    best = {name: np.inf for name in contenders}
    for _ in range(repeat):
        for name, fn in contenders.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    sec.update({k: float(v) for k, v in best.items()})
    h_lp, h_path = outs["hmmlearn_log_viterbi"]
    h_ll, h_post = outs["hmmlearn_log_forward_backward"]
    n_path, n_lp = outs["numpy_viterbi"]
    n_post, n_ll = outs["numpy_forward_backward"]
    d_path, d_post = outs["dynamax_viterbi"], outs["dynamax_forward_backward"]
    res["agreement"]["dynamax_viterbi_path_equals_hmmlearn"] = bool(
        np.array_equal(np.asarray(d_path), h_path))
    res["agreement"]["dynamax_max_marginal_diff_vs_hmmlearn"] = float(
        np.abs(np.asarray(d_post) - h_post).max())

    # ---- JAX kernels (compile once first; compile time reported separately)
    for label, x64 in (("jax32", False), ("jax64", True)):
        with jax.enable_x64(x64):
            t0 = time.perf_counter()
            _block(KJ.viterbi(succ, lt, emit, None, li))
            _block(KJ.marginals(succ, lt, emit, None, li))
            sec[f"{label}_compile_and_first_run"] = time.perf_counter() - t0
            sec[f"{label}_viterbi"], (j_path, _) = _best_time(
                lambda: _block(KJ.viterbi(succ, lt, emit, None, li)), repeat)
            sec[f"{label}_forward_backward"], (j_post, _) = _best_time(
                lambda: _block(KJ.marginals(succ, lt, emit, None, li)), repeat)
        res["agreement"][f"{label}_viterbi_path_equals_hmmlearn"] = bool(
            np.array_equal(np.asarray(j_path), h_path))
        res["agreement"][f"{label}_max_marginal_diff_vs_hmmlearn"] = float(
            np.abs(np.asarray(j_post) - h_post).max())
    res["agreement"]["numpy_viterbi_path_equals_hmmlearn"] = bool(np.array_equal(n_path, h_path))
    res["agreement"]["numpy_log_prob_diff_vs_hmmlearn"] = float(abs(n_lp - h_lp))
    res["agreement"]["numpy_max_marginal_diff_vs_hmmlearn"] = float(np.abs(n_post - h_post).max())
    res["agreement"]["numpy_log_likelihood_diff_vs_hmmlearn"] = float(abs(n_ll - h_ll))

    # ---- ratios: the faster of hmmlearn's two implementations is its baseline;
    # "ours" is the faster of our backends (the numpy one on a single video)
    ratio = {}
    for task in ("viterbi", "forward_backward"):
        base = min(sec[f"hmmlearn_log_{task}"], sec[f"hmmlearn_scaling_{task}"])
        for ours in ("numpy", "jax32", "jax64"):
            ratio[f"{ours}_{task}_speedup_vs_hmmlearn"] = base / sec[f"{ours}_{task}"]
            ratio[f"{ours}_{task}_speedup_vs_dynamax"] = (sec[f"dynamax_{task}"]
                                                         / sec[f"{ours}_{task}"])
        best = min(sec[f"{o}_{task}"] for o in ("numpy", "jax32", "jax64"))
        ratio[f"{task}.speedup_vs_hmmlearn"] = base / best
        ratio[f"{task}.speedup_vs_dynamax"] = sec[f"dynamax_{task}"] / best
    res["ratios"] = ratio

    # ---- batched JAX: videos of random lengths, padded and masked
    rng = np.random.default_rng(seed + 1)
    lengths = rng.integers(frames // 2, frames + 1, size=videos)
    lengths[0] = frames
    e = np.stack([make_problem(frames, seed + 2 + b)[2] for b in range(min(videos, 8))])
    batch_emit = e[np.arange(videos) % e.shape[0]].astype(np.float32)
    total = int(lengths.sum())
    res["batch"] = {"videos": videos, "padded_frames": frames, "total_frames": total,
                    "dtype": "float32"}
    for task, fn in (("viterbi", KJ.viterbi_batch), ("forward_backward", KJ.marginals_batch)):
        _block(fn(succ, lt, batch_emit, None, li, lengths))
        s, _ = _best_time(lambda: _block(fn(succ, lt, batch_emit, None, li, lengths)),
                          batch_repeat)
        res["batch"][f"{task}_seconds"] = s
        res["batch"][f"{task}_frames_per_second"] = total / s
    # the same videos one at a time through the numpy-backend kernel (a few, extrapolated)
    n_probe = min(8, videos)
    t0 = time.perf_counter()
    for b in range(n_probe):
        K.viterbi(succ, lt, batch_emit[b, :lengths[b]], None, li)
    probe = time.perf_counter() - t0
    res["batch"]["numpy_viterbi_frames_per_second"] = float(lengths[:n_probe].sum() / probe)
    res["batch"]["jax_batch_vs_numpy_viterbi_throughput"] = (
        res["batch"]["viterbi_frames_per_second"] / res["batch"]["numpy_viterbi_frames_per_second"])
    ratio["batch.frames_per_s"] = res["batch"]["viterbi_frames_per_second"]
    res["targets"] = {
        "viterbi.speedup_vs_hmmlearn >= 5": ratio["viterbi.speedup_vs_hmmlearn"] >= 5,
        "forward_backward.speedup_vs_hmmlearn >= 5":
            ratio["forward_backward.speedup_vs_hmmlearn"] >= 5,
        "viterbi.speedup_vs_dynamax > 1": ratio["viterbi.speedup_vs_dynamax"] > 1,
        "forward_backward.speedup_vs_dynamax > 1": ratio["forward_backward.speedup_vs_dynamax"] > 1,
        "batch.frames_per_s >= 2e6": ratio["batch.frames_per_s"] >= 2e6}
    res["environment"] = {"python": sys.version.split()[0], "numpy": np.__version__,
                          "jax": jax.__version__, "jax_backend": jax.default_backend(),
                          "machine": platform.machine(), "processor": platform.processor()}
    for pkg in ("hmmlearn", "dynamax", "numba"):
        res["environment"][pkg] = metadata.version(pkg)
    return res


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", help="write the results here (also printed)")
    p.add_argument("--frames", type=int, default=1652)
    p.add_argument("--videos", type=int, default=256)
    p.add_argument("--repeat", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    res = run(a.frames, a.videos, a.repeat, a.seed)
    text = json.dumps(res, indent=2)
    print(text)
    if a.json:
        with open(a.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
