"""Throughput of the particle filters, as ratios in one run (JSON out).

Scores: a scripted 1652-frame walk (the length of the paper's Scenario 3)
on a slow constant turn, C64 log-probabilities peaked on the true continuous
pose and view plus noise (as in tests/test_particle_heading.py).  Timed:

* ``pf-heading`` (:func:`heading_filter`) with 100 / 1000 / 10000 particles,
  and with each resampler at 1000 — target ≥ 2000 frames/s at 1000;
* the discrete ``pf`` (filter, and FFBS smoother) at 1000 particles;
* baseline: the exact numpy-backend forward filter (``kernels.forward_filter``)
  on the same emissions, the work a particle filter approximates;
* resampling: the four schemes on a seeded ``numpy.random.Generator``
  (:mod:`hmmgait.decode.particle`) against filterpy's (global generator),
  N = 1000, as a ratio.

Keys for the bench suite: ``pf_heading.particles_1000.frames_per_s``,
``pf.particles_1000.frames_per_s`` and ``resampling.<scheme>.speedup_vs_filterpy``.

Each figure is the best of ``--repeat`` runs (wall time of the inference,
scores precomputed).  Usage::

    python benchmarks/bench_particle.py [--json FILE] [--frames 1652] [--repeat 3]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import numpy as np
from scipy.special import log_softmax

from hmmgait.decode.particle.discrete import build_model, backward_sample, particle_filter
from hmmgait.decode.particle.heading import heading_filter
from hmmgait.decode.scores import ArrayScores
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS


def scripted_scores(T: int, seed: int = 0) -> ArrayScores:
    rng = np.random.default_rng(seed)
    t = np.arange(T)
    phase = (0.1 + t / 30.0) % 1.0
    heading = (-60.0 + 1.2 * t + 180.0) % 360.0 - 180.0
    s = np.arange(SS.n_states)
    dp = (8 * phase[:, None] - (s % 8)[None] + 4) % 8 - 4
    dv = (heading[:, None] / 45.0 - (s // 8 - 4)[None] + 4) % 8 - 4
    lp = -(dp ** 2 + dv ** 2) / (2 * 0.6 ** 2) + 0.3 * rng.normal(size=dp.shape)
    return ArrayScores(c64_log_proba=log_softmax(lp, axis=1))


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--frames", type=int, default=1652)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    T = args.frames
    scores = scripted_scores(T)
    E = scores.emission_log_probs()
    W, log_init, log_A, *_ = build_model(scores, SS)

    from hmmgait.graph import kernels
    kernels.forward_filter(SS.successors, log_A, E)          # compile (or load) the loops
    base_s = best_of(lambda: kernels.forward_filter(SS.successors, log_A, E, None,
                                                    np.full(SS.n_states, -np.log(SS.n_states))),
                     args.repeat)
    rows = [{"name": "exact forward filter (numpy kernels)", "seconds": base_s}]

    for n in (100, 1000, 10000):
        rows.append({"name": f"pf-heading N={n}", "particles": n, "seconds": best_of(
            lambda n=n: heading_filter(E, n_particles=n), args.repeat)})
    for r in ("stratified", "residual", "multinomial"):
        rows.append({"name": f"pf-heading N=1000 resampler={r}", "particles": 1000,
                     "seconds": best_of(lambda r=r: heading_filter(E, n_particles=1000,
                                                                   resampler=r), args.repeat)})
    res = heading_filter(E, n_particles=1000)
    pf_s = best_of(lambda: particle_filter(SS.successors, W, log_init, n_particles=1000),
                   args.repeat)
    rows.append({"name": "pf (discrete filter) N=1000", "particles": 1000, "seconds": pf_s})
    filt = particle_filter(SS.successors, W, log_init, n_particles=1000)
    bs = best_of(lambda: backward_sample(SS.successors, W, filt.marginals, n_trajectories=1000),
                 args.repeat)
    rows.append({"name": "pf smooth=True N=M=1000 (filter + backward sampling)",
                 "particles": 1000, "seconds": pf_s + bs})

    for row in rows:
        row["frames_per_second"] = T / row["seconds"]
        row["ratio_to_exact_filter"] = row["frames_per_second"] / (T / base_s)
    target = next(r for r in rows if r["name"] == "pf-heading N=1000")

    # resampling: ours (Generator) against filterpy's (global state), same weights
    import filterpy.monte_carlo as fmc
    from hmmgait.decode.particle import RESAMPLERS, resample_indices
    w = np.random.default_rng(1).random(1000)
    w /= w.sum()
    rng = np.random.default_rng(2)
    resampling = {}
    for name in RESAMPLERS:
        ours = best_of(lambda: [resample_indices(RESAMPLERS[name], w, rng)
                                for _ in range(200)], args.repeat)
        theirs = best_of(lambda: [getattr(fmc, f"{name}_resample")(w) for _ in range(200)],
                         args.repeat)
        resampling[name] = {"ours_us": ours / 200 * 1e6, "filterpy_us": theirs / 200 * 1e6,
                            "speedup_vs_filterpy": theirs / ours}
    out = {
        "benchmark": "particle filters", "frames": T, "repeat": args.repeat,
        "python": sys.version.split()[0], "numpy": np.__version__,
        "machine": platform.machine(), "processor": platform.processor(),
        "target": {"pf-heading N=1000 frames_per_second": 2000,
                   "measured": target["frames_per_second"],
                   "met": bool(target["frames_per_second"] >= 2000)},
        "pf-heading N=1000 resample fraction": float(res.resampled.mean()),
        "results": rows,
        "resampling": resampling,
        "pf_heading.particles_1000.frames_per_s": target["frames_per_second"],
        "pf.particles_1000.frames_per_s": next(
            r for r in rows if r["name"] == "pf (discrete filter) N=1000")["frames_per_second"],
    }
    for name, r in resampling.items():
        out[f"resampling.{name}.speedup_vs_filterpy"] = r["speedup_vs_filterpy"]
    for row in rows:
        print(f"{row['name']:<55s} {row['frames_per_second']:10.0f} frames/s "
              f"({row['ratio_to_exact_filter']:.3f}× exact filter)")
    for name, r in resampling.items():
        print(f"resampling {name:<12s} {r['ours_us']:7.1f} µs vs filterpy {r['filterpy_us']:7.1f} µs"
              f" ({r['speedup_vs_filterpy']:.2f}×)")
    print(f"target pf-heading N=1000 ≥ 2000 frames/s: "
          f"{'met' if out['target']['met'] else 'NOT met'}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
