"""The cadence-aware decoders at a low frame rate: every k-th frame of a 30 fps walk.

Question: the real clips of issue 19 are 10 fps, where a pose lasts 1.0–1.7
frames and the cadence chain of old (one sub-step a frame) refused them.
With several chain ticks a frame (graph/cadence.py, "Low frame rates"),
how close is a 10 fps decode to the 30 fps one of the same walk?

Set-up: scenario s2 (circle r = 5 m, h = 10 m, 800 frames at 30 fps) scored
once with the bank (``--models``, default: the default HOG bank), seeds as
given (default 0, 1, 2); frames 0, k, 2k, … kept (scores, missing flags,
boxes and ground truth alike) and decoded at 30 / k fps, k = 1 and 3;
decoders cadence-smooth, cadence-viterbi, cadence-lag, hmm-smooth.
Figures: e_pose / e_view with TE in % over the kept frames, mean ± sd
over seeds.

Answer (from the run, 48-a-class default HOG bank, 2026-12-24, e_pose /
e_view with TE %, mean over seeds 0–2): cadence-smooth 5.8 / 3.6 at 30 fps
and 8.4 / 3.4 at 10 fps (two ticks a frame): close; cadence-lag 7.7 / 3.9
and 11.0 / 4.9; hmm-smooth 15.1 / 4.0 and 12.0 / 4.2.  cadence-viterbi
degrades, 8.2 / 4.3 and 19.7 / 3.0 (15–24 % e_pose on every seed): a
single MAP path over the expanded chain is drawn to the near-deterministic
fast bins when a pose has only one or two frames of evidence (the weak-
evidence walk of tests/test_cadence_decode.py shows the same), so at low
frame rates use the smoother.

    python experiments/low_fps.py [--seeds 0,1,2] [--every 1,3] [--models DIR]
"""
from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments import _common as C                                   # noqa: E402

NAME = "low_fps"
DECODERS = ("cadence-smooth", "cadence-viterbi", "cadence-lag", "hmm-smooth")


def every_kth(prepared, k: int):
    """The prepared scenario with only frames 0, k, 2k, … (scores, boxes,
    ground truth) and its frame rate divided by k."""
    if k == 1:
        return prepared
    sc = prepared.scored
    a = sc.arrays
    T = a.n_frames
    idx = np.arange(0, T, k)

    def cut(x):
        return None if x is None else x[idx]

    a = replace(a, c4_loss=cut(a.c4_loss), c4_log_proba=cut(a.c4_log_proba),
                c64_loss=cut(a.c64_loss), c64_log_proba=cut(a.c64_log_proba),
                missing=a.missing[idx])
    sc = replace(sc, arrays=a, frame_numbers=sc.frame_numbers[idx],
                 reasons=[sc.reasons[i] for i in idx], bboxes=[sc.bboxes[i] for i in idx],
                 fps=(sc.fps or 30.0) / k, times_s=None, activity=None, inferred=None,
                 foot_xy=None)
    labels = {key: (v[idx] if np.ndim(v) and len(v) == T else v)
              for key, v in prepared.labels.items()}
    return replace(prepared, scored=sc, labels=labels)


def main(argv=None) -> int:
    p = C.parser(__doc__)
    p.add_argument("--every", default="1,3", help="keep every k-th frame, comma-separated k")
    p.add_argument("--models", help="bank folder (default: the default HOG bank)")
    args = p.parse_args(argv)
    bed = C.bed_args(args)
    ks = [int(x) for x in args.every.split(",") if x.strip()]
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.sweep.scored import default_models, scored_scenario

    models = None if args.models is None else str(Path(args.models).resolve())
    bank, _ = default_models("hog", models)
    t0 = time.perf_counter()
    records = []
    for seed in bed["seeds"]:
        full = scored_scenario("s2", height=10.0, seed=int(seed), models=models,
                               progress=not args.no_progress)
        for k in ks:
            recs, _, _ = decode_and_score(every_kth(full, k), bank, list(DECODERS), seed=0)
            for r in recs:
                r["every"], r["fps"] = k, 30.0 / k
            records += recs
    rows = []
    for k in ks:
        for d in DECODERS:
            rs = [r for r in records if r["every"] == k and r["decoder"] == d]
            rows.append({"fps": 30.0 / k, "decoder": d,
                         "e_pose_te": C.mean_spread([r["e_pose_te"] for r in rs]),
                         "e_view_te": C.mean_spread([r["e_view_te"] for r in rs])})
    answer = "; ".join(f"{r['decoder']} at {r['fps']:g} fps {r['e_pose_te']['mean']:.1f}/"
                       f"{r['e_view_te']['mean']:.1f}" for r in rows)
    C.finish(args.out, NAME, argv if argv is not None else sys.argv[1:],
             time.perf_counter() - t0, question=C.header_question(__doc__),
             setup=f"s2 h = 10 m seeds {','.join(map(str, bed['seeds']))}, every {args.every} "
                   f"frame(s); e_pose / e_view with TE %, mean ± sd over seeds",
             answer="e_pose / e_view with TE % — " + answer, rows=rows,
             columns=["fps", "decoder", "e_pose_te", "e_view_te"],
             headers=["fps", "decoder", "e_pose TE", "e_view TE"], extra={"records": records})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
