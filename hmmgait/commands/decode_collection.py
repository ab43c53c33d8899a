"""``hmmgait decode V1 V2 … --out DIR`` (or a folder of videos, or a .txt list):
the collection path of ``decode`` — argument checks, then
:func:`hmmgait.sweep.collection.run_collection` and a one-line summary."""
from __future__ import annotations

from pathlib import Path

from hmmgait.commands._checks import (check_decode_numbers,
                                      decoder_configs, input_folder,
                                      output_folder, segment_params)
from hmmgait.errors import HmmgaitError


def run(args, frames) -> int:
    import os

    import numpy as np

    from hmmgait.sweep.collection import expand_inputs, run_collection

    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "8")    # our errors, not ffmpeg's lines

    if args.scores is not None:
        raise HmmgaitError("--scores decodes one score file; for a collection give the videos "
                           "and --scores-dir DIR")
    if not frames:
        raise HmmgaitError("give the collection's videos (paths, a folder of videos or a .txt "
                           "list) with --dask / --scores-dir")
    videos = expand_inputs(frames)             # every listed input checked before any work
    if not args.out:
        raise HmmgaitError("a collection needs --out DIR (one folder per video is written "
                           "under it, plus summary.csv and summary.json)")
    if Path(args.out).suffix.lower() == ".csv":
        raise HmmgaitError(f"--out {args.out}: a collection writes a folder (DIR/<video>/"
                           "decode.csv, DIR/summary.csv), not one CSV")
    output_folder(args.out, "--out")
    if args.scores_dir:
        output_folder(args.scores_dir, "--scores-dir")
    for flag, value in (("--plot", args.plot), ("--tracks", args.tracks),
                        ("--overlay", args.overlay)):
        if value:
            raise HmmgaitError(f"{flag} writes one video's file; it is not available for a "
                               "collection (decode the video on its own for it)")
    if args.workers < 1:
        raise HmmgaitError(f"--workers must be ≥ 1, got {args.workers}")
    check_decode_numbers(args)
    if args.matlab_models:
        input_folder(args.matlab_models, "--matlab-models",
                     "the authors' classifier01.mat … classifier64.mat")
    if args.models:
        input_folder(args.models, "--models", "a bank saved by `hmmgait train`")
    cfg, = decoder_configs([args.decoder], {args.decoder: dict(args.decoder_option)},
                           names_flag="--decoder")
    params = segment_params(args)
    segment = {}
    if args.roi is not None:
        segment["roi"] = list(params.roi)
    if args.threshold is not None:
        segment["threshold"] = params.threshold
    result = run_collection(
        videos, args.out, models=args.models, matlab_models=args.matlab_models,
        decoder=cfg,
        init_state=None if args.init_label is None else args.init_label - 1,
        segment=segment, elevation=args.elevation, step=args.step,
        skip_bad_frames=args.skip_bad_frames, scores_dir=args.scores_dir,
        # what `decode VIDEO` is told (people: every person unless --people/--person)
        request={k: getattr(args, k, None) for k in ("segment", "people", "person",
                                                     "camera_height", "camera_elevation",
                                                     "hfov", "motion_cue")},
        workers=args.workers, dask=args.dask, progress=not args.quiet)
    frames_total = sum(int(r["frames"] or 0) for r in result.rows)
    print(f"{len(videos)} videos ({len(result.decoded)} decoded, {len(result.cached)} already "
          f"done), {frames_total} frames, decoder {args.decoder}, {result.seconds:.1f} s; "
          f"summary {Path(args.out) / 'summary.csv'}")
    return 0
