"""The particle filters on a scripted 1652-frame walk (Scenario 3's length):
frames per second, as ratios to the exact forward filter timed in the same run,
and hmmgait's resamplers (seeded Generator) against filterpy's.

Scores: a slow constant turn, C64 log-probabilities peaked on the true
continuous pose and view plus noise (as in tests/test_particle_heading.py).
Target: ``pf_heading.particles_1000.frames_per_s`` ≥ 2000.
"""
from __future__ import annotations

import numpy as np

from hmmgait.bench._timing import best_of


def scripted_scores(T: int, seed: int = 0):
    """A :class:`~hmmgait.decode.scores.ArrayScores` of a slow turn (C64 only)."""
    from scipy.special import log_softmax

    from hmmgait.decode.scores import ArrayScores
    from hmmgait.graph.heading import view_heading_deg, wrap_deg
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

    rng = np.random.default_rng(seed)
    t = np.arange(T)
    phase = (0.1 + t / 30.0) % 1.0
    heading = (-60.0 + 1.2 * t + 180.0) % 360.0 - 180.0
    s = np.arange(SS.n_states)
    dp = (8 * phase[:, None] - (s % 8)[None] + 4) % 8 - 4
    dv = wrap_deg(heading[:, None] - view_heading_deg(SS.view(s), SS.n_views)[None]) / 45.0
    lp = -(dp ** 2 + dv ** 2) / (2 * 0.6 ** 2) + 0.3 * rng.normal(size=dp.shape)
    return ArrayScores(c64_log_proba=log_softmax(lp, axis=1))


def run(quick: bool = False) -> dict:
    from hmmgait.decode.particle import RESAMPLERS, resample_indices
    from hmmgait.decode.particle.discrete import backward_sample, particle_filter
    from hmmgait.decode.particle.heading import heading_filter
    from hmmgait.graph import kernels
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

    T = 400 if quick else 1652
    repeat = 1 if quick else 3
    scores = scripted_scores(T)
    E = scores.emission_log_probs()
    from hmmgait.graph.model import DEFAULT_MODEL

    W, log_init, log_A, *_ = DEFAULT_MODEL.particle_targets(scores)
    li = np.full(SS.n_states, -np.log(SS.n_states))
    kernels.forward_filter(SS.successors, log_A, E, None, li)        # compile the loops
    t_exact, _ = best_of(lambda: kernels.forward_filter(SS.successors, log_A, E, None, li), repeat)
    out = {"particle.frames": T, "particle.exact_filter.frames_per_s": T / t_exact}

    heading_filter(E[:50], n_particles=1000)                          # warm-up
    for n in ((1000,) if quick else (100, 1000, 10000)):
        t, _ = best_of(lambda n=n: heading_filter(E, n_particles=n), repeat)
        out[f"pf_heading.particles_{n}.frames_per_s"] = T / t
        out[f"pf_heading.particles_{n}.ratio_to_exact_filter"] = t_exact / t
    t_pf, filt = best_of(lambda: particle_filter(SS.successors, W, log_init, n_particles=1000),
                         repeat)
    t_bs, _ = best_of(lambda: backward_sample(SS.successors, W, filt.marginals,
                                              n_trajectories=1000), repeat)
    out["pf.particles_1000.frames_per_s"] = T / t_pf
    out["pf.particles_1000.ratio_to_exact_filter"] = t_exact / t_pf
    out["pf_smooth.particles_1000.frames_per_s"] = T / (t_pf + t_bs)

    try:
        import filterpy.monte_carlo as fmc
    except ImportError as exc:
        out["resampling.reason"] = f"filterpy not installed ({exc})"
        return out
    w = np.random.default_rng(1).random(1000)
    w /= w.sum()
    rng = np.random.default_rng(2)
    for name in RESAMPLERS:
        ours, _ = best_of(lambda: [resample_indices(RESAMPLERS[name], w, rng)
                                   for _ in range(200)], repeat)
        theirs, _ = best_of(lambda: [getattr(fmc, f"{name}_resample")(w) for _ in range(200)],
                            repeat)
        out[f"resampling.{name}.speedup_vs_filterpy"] = theirs / ours
    return out
