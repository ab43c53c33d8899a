"""The HMM kernels on the paper's problem size (64 states, a 1652-frame
video: Scenario 3), against hmmlearn and dynamax on the same scores.

* Viterbi and forward–backward (posterior marginals + log-likelihood):
  hmmgait's JAX kernels (compile excluded) against the faster of hmmlearn's
  two implementations ("log" and "scaling", dense 64×64 transitions with
  zeros off the graph) and against dynamax (``hmm_posterior_mode``,
  ``hmm_smoother``, jit-compiled, dense);
* ``batch.frames_per_s``: batched Viterbi over many padded videos
  (:mod:`hmmgait.graph.batch`; the JAX batch as ``batch.jax_frames_per_s``)
  (the particle filters: :mod:`hmmgait.bench.particle`).

Every time is the best of N runs; a ratio > 1 means hmmgait is faster.
Kernel names follow hmmgait.graph.kernels_jax as of this writing.
"""
from __future__ import annotations

import numpy as np

from hmmgait.bench._timing import best_of


def make_problem(T: int, seed: int = 0):
    """(StateSpace, Transitions, (T, 64) log-emissions): emissions shaped like
    calibrated C64 scores along a noisy walk on the graph."""
    from hmmgait.graph.states import StateSpace
    from hmmgait.graph.transitions import Transitions

    ss = StateSpace()
    rng = np.random.default_rng(seed)
    tr = Transitions()
    s = [int(rng.integers(64))]
    row = tr.row()
    for _ in range(T - 1):
        s.append(int(ss.successors[s[-1], rng.choice(4, p=row)]))
    emit = rng.normal(size=(T, 64))
    emit[np.arange(T), s] += 2.0
    emit -= np.log(np.exp(emit).sum(1, keepdims=True))
    return ss, tr, emit


def hmmlearn_model(emit, A, pi, implementation):
    """hmmlearn's HMM with fixed per-frame log-likelihoods: observation t is frame t."""
    from hmmlearn.base import BaseHMM

    class FixedEmissionHMM(BaseHMM):
        def _compute_log_likelihood(self, X):
            return emit[X[:, 0].astype(int)]

        def _get_n_fit_scalars_per_param(self):
            return {}

        def _init(self, X, lengths=None):
            pass

        def _check(self):
            pass

    m = FixedEmissionHMM(n_components=A.shape[0], implementation=implementation)
    m.startprob_, m.transmat_ = pi, A
    return m


def run(quick: bool = False) -> dict:
    import jax

    from hmmgait.graph import kernels_jax as KJ

    T = 1652
    repeat = 2 if quick else 10
    ss, tr, emit = make_problem(T)
    succ, lt = ss.successors, tr.log_probs(ss)
    li = np.full(64, -np.log(64))
    A, pi = tr.matrix(ss), np.exp(li)
    out = {"kernels.frames": T, "kernels.states": 64}
    block = jax.block_until_ready

    from hmmgait.graph import kernels as K

    # one video: the fastest backend (numpy with compiled loops over the 4
    # predecessors); JAX is timed beside it and runs the batches below
    K.viterbi(succ, lt, emit, None, li)
    K.marginals(succ, lt, emit, None, li)
    block(KJ.viterbi(succ, lt, emit, None, li))
    block(KJ.marginals(succ, lt, emit, None, li))
    t_vit, (path, _) = best_of(lambda: K.viterbi(succ, lt, emit, None, li), repeat)
    t_fb, (post, _) = best_of(lambda: K.marginals(succ, lt, emit, None, li), repeat)
    t_vit_j, _ = best_of(lambda: block(KJ.viterbi(succ, lt, emit, None, li)), repeat)
    t_fb_j, _ = best_of(lambda: block(KJ.marginals(succ, lt, emit, None, li)), repeat)
    out["viterbi.ms"], out["forward_backward.ms"] = 1e3 * t_vit, 1e3 * t_fb
    out["viterbi.jax_ms"], out["forward_backward.jax_ms"] = 1e3 * t_vit_j, 1e3 * t_fb_j

    try:
        X = np.arange(T)[:, None]
        best_v = best_f = np.inf
        for impl in ("log", "scaling"):
            m = hmmlearn_model(emit, A, pi, impl)
            tv, (_, h_path) = best_of(lambda: m.decode(X, algorithm="viterbi"), repeat)
            tf, (_, h_post) = best_of(lambda: m.score_samples(X), repeat)
            best_v, best_f = min(best_v, tv), min(best_f, tf)
        out["viterbi.speedup_vs_hmmlearn"] = best_v / t_vit
        out["forward_backward.speedup_vs_hmmlearn"] = best_f / t_fb
        out["viterbi.same_path_as_hmmlearn"] = bool(np.array_equal(np.asarray(path), h_path))
        out["forward_backward.max_diff_vs_hmmlearn"] = float(np.abs(np.asarray(post)
                                                                    - h_post).max())
    except ImportError as exc:
        out["viterbi.speedup_vs_hmmlearn"] = out["forward_backward.speedup_vs_hmmlearn"] = None
        out["hmmlearn.reason"] = f"hmmlearn not installed ({exc})"

    try:
        from dynamax.hidden_markov_model.inference import hmm_posterior_mode, hmm_smoother

        dv, ds = jax.jit(hmm_posterior_mode), jax.jit(hmm_smoother)
        args = (pi, A, emit)
        block(dv(*args))
        block(ds(*args).smoothed_probs)
        tv, d_path = best_of(lambda: block(dv(*args)), repeat)
        tf, d_post = best_of(lambda: block(ds(*args).smoothed_probs), repeat)
        out["viterbi.speedup_vs_dynamax"] = tv / t_vit
        out["forward_backward.speedup_vs_dynamax"] = tf / t_fb
        out["viterbi.same_path_as_dynamax"] = bool(np.array_equal(np.asarray(path),
                                                                  np.asarray(d_path)))
    except ImportError as exc:
        out["viterbi.speedup_vs_dynamax"] = out["forward_backward.speedup_vs_dynamax"] = None
        out["dynamax.reason"] = f"dynamax not installed ({exc})"

    videos = 16 if quick else 256
    rng = np.random.default_rng(1)
    lengths = rng.integers(T // 2, T + 1, size=videos)
    lengths[0] = T
    e = np.stack([make_problem(T, 2 + b)[2] for b in range(4)])
    batch = e[np.arange(videos) % 4]
    # the batched kernel (hmmgait.graph.batch: numba prange over sequences by
    # default), checked against the single-video kernel; the JAX batch beside it
    from hmmgait.graph.batch import viterbi_batch
    obs = rng.random((videos, T)) > 0.05                # some missing frames
    got = viterbi_batch(succ, lt, batch, obs, li, lengths)
    tb, _ = best_of(lambda: viterbi_batch(succ, lt, batch, obs, li, lengths),
                    2 if quick else 3)
    one = [K.viterbi(succ, lt, batch[b, :lengths[b]], obs[b, :lengths[b]], li)
           for b in range(0, videos, max(videos // 8, 1))]
    out["batch.same_as_single_kernel"] = bool(all(
        np.array_equal(o.path, got.path[b, :lengths[b]]) and o.log_prob == got.log_prob[b]
        for o, b in zip(one, range(0, videos, max(videos // 8, 1)))))
    block(KJ.viterbi_batch(succ, lt, batch, obs, li, lengths))
    tj, _ = best_of(lambda: block(KJ.viterbi_batch(succ, lt, batch, obs, li, lengths)),
                    2 if quick else 3)
    out["batch.videos"] = videos
    out["batch.frames_per_s"] = float(lengths.sum() / tb)
    out["batch.jax_frames_per_s"] = float(lengths.sum() / tj)

    out["jax.version"] = jax.__version__
    return out
