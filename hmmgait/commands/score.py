"""``hmmgait score FRAMES --models … --out scores.npz``: score a video once
(segmentation → features → every classifier of the bank, in chunks; the
features are never stored), so that ``hmmgait decode --scores scores.npz``
can run any number of decoders on it."""
from __future__ import annotations

import os

from hmmgait.commands._checks import output_file, roi_arg, segment_params
from hmmgait.errors import FrameError, HmmgaitError
from hmmgait.sweep.args import add_workers_argument


def add_arguments(p) -> None:
    p.add_argument("frames", metavar="FRAMES",
                   help="video file, folder of images (natural order) or hmmgait synth folder")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--matlab-models", metavar="DIR",
                     help="the authors' classifier folder (classifier01.mat … classifier64.mat)")
    src.add_argument("--models", metavar="MODEL_DIR", help="a bank saved by 'hmmgait train'")
    p.add_argument("--out", required=True, metavar="SCORES.npz", help="the score file to write")
    p.add_argument("--roi", type=roi_arg, metavar="X,Y,W,H",
                   help="crop every frame first (MATLAB imcrop rectangle, 1-based)")
    p.add_argument("--threshold", type=float, metavar="LEVEL",
                   help="im2bw level in [0, 1] (default 95/255)")
    p.add_argument("--elevation", type=float, metavar="DEG",
                   help="undo vertical perspective for a camera elevation of DEG degrees")
    p.add_argument("--skip-bad-frames", action="store_true",
                   help="treat unreadable frames as missing observations instead of stopping")
    add_workers_argument(p, default=1,
                         help="processes that read, segment and featurise frames (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    import numpy as np

    from hmmgait.run import inputs
    from hmmgait.run.scorefile import bank_fingerprint, save_scores
    from hmmgait.run.streaming import score_frames
    from hmmgait.vision.frames import open_frames

    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "8")
    output_file(args.out, "--out")
    if args.threshold is not None and not 0.0 <= args.threshold <= 1.0:
        raise HmmgaitError(f"--threshold must be an im2bw level in [0, 1], got {args.threshold:g}")
    if args.elevation is not None and not (np.isfinite(args.elevation)
                                           and -89.0 < args.elevation < 89.0):
        raise HmmgaitError(f"--elevation must be a camera elevation in (−89°, 89°), got "
                           f"{args.elevation:g}")
    if args.workers < 1:
        raise HmmgaitError(f"--workers must be ≥ 1, got {args.workers}")
    params = segment_params(args)
    source = open_frames(args.frames, skip_bad_frames=args.skip_bad_frames)
    if args.roi is not None:
        inputs.check_roi(args.roi, source)
    bank = inputs.load_bank(args.models, args.matlab_models, progress=not args.quiet)
    H = inputs.homography(args.elevation, source, args.frames)
    try:
        scored = score_frames(source, bank, params, homography=H, workers=args.workers,
                              progress=not args.quiet, skip_bad_frames=args.skip_bad_frames)
    except FrameError as exc:
        if args.skip_bad_frames:
            raise
        raise FrameError(f"{exc} (--skip-bad-frames turns it into a missing frame)",
                         frame=exc.frame, path=exc.path) from None
    fp = bank_fingerprint(bank)
    save_scores(args.out, scored, bank_id=fp,
                info={"models": str(args.models or args.matlab_models),
                      "elevation": args.elevation})
    print(f"{scored.n_frames} frames, {int(scored.missing.sum())} missing, scored by bank "
          f"{fp} in {scored.info['scoring_seconds']:.1f} s → {args.out}")
    return 0
