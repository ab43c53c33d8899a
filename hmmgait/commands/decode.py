"""``hmmgait decode FRAMES``: poses, views and a path from a video, an image
folder or a synth folder, for every person in it, with the default bank,
the authors' MATLAB classifiers or a saved hmmgait bank, and any registered
decoder.  Argument parsing and checks only: the work is one library call,
:func:`hmmgait.run.decode_video.decode_video` (then
:func:`hmmgait.run.decode_outputs.write_outputs`)."""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from hmmgait.commands._checks import (check_decode_numbers,
                                      decoder_configs, label_arg, output_file,
                                      output_folder, roi_arg, segment_params)
from hmmgait.errors import HmmgaitError
from hmmgait.sweep.args import add_dask_argument, add_workers_argument


def _roi(text: str):
    return roi_arg(text)


def _people(text: str):
    if text == "all":
        return "all"
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected 'all' or a number of people ≥ 1, got {text!r}")
    return n


def _epilog() -> str:
    from hmmgait.run.decode_video import DEFAULT_DECODER

    from hmmgait.decode import registry

    width = max(len(n) for n in registry.available())
    lines = [f"decoders (--decoder NAME, default {DEFAULT_DECODER}):"]
    lines += [f"  {n:<{width}}  {registry.describe(n)}" for n in registry.available()]
    return "\n".join(lines)


def _option(text: str):
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE (e.g. q=3), got {text!r}")
    key, value = text.split("=", 1)
    key = key.strip().replace("-", "_")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def add_arguments(p) -> None:
    from hmmgait.run.decode_video import DEFAULT_DECODER

    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = _epilog()
    p.add_argument("frames", metavar="FRAMES", nargs="*",
                   help="video file, folder of images (natural order) or hmmgait synth folder "
                        "(not needed with --scores); several, a folder of videos or a .txt "
                        "list of them decode a collection into --out DIR")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--matlab-models", metavar="DIR",
                     help="the authors' classifier folder (classifier01.mat … classifier64.mat)")
    src.add_argument("--models", metavar="MODEL_DIR",
                     help="a bank saved by 'hmmgait train' (default: the default bank, as "
                          "evaluate uses; trained on first use, then cached)")
    p.add_argument("--decoder", default=DEFAULT_DECODER,
                   help=f"decoder name (default: {DEFAULT_DECODER}; 'dcs' for the paper's; "
                        "list below)")
    p.add_argument("--init-label", type=label_arg, metavar="L",
                   help="MATLAB label (1…64) of the state before the first frame (DCS without "
                        "a C64, as the authors' release: 37)")
    p.add_argument("--segment", choices=("auto", "threshold"),
                   help="auto: people detected and tracked (default for a video without "
                        "--roi/--threshold); threshold: the authors' segmentation (default for "
                        "image and synth folders)")
    p.add_argument("--roi", type=_roi, metavar="X,Y,W,H",
                   help="crop every frame first (MATLAB imcrop rectangle, 1-based)")
    p.add_argument("--threshold", type=float, metavar="LEVEL",
                   help="im2bw level in [0, 1] (default 95/255)")
    p.add_argument("--people", type=_people, metavar="all|N",
                   help="whom to decode: every track, or the N longest walking ones "
                        "(default: the longest walking track)")
    p.add_argument("--person", type=int, metavar="ID", help="decode this track only")
    p.add_argument("--tracks", metavar="FILE.csv",
                   help="write one table for every person (track, frame, time, box, activity, "
                        "pose, view, heading, confidence, inferred)")
    p.add_argument("--overlay", metavar="FILE.mp4",
                   help="write the video with boxes, ids, pose/view and the path so far")
    p.add_argument("--out", metavar="FILE.csv|DIR",
                   help="write the decode CSV (a folder with several people: track-<id>.csv "
                        "and track-<id>.png each; a collection: the folder of per-video outputs)")
    p.add_argument("--plot", metavar="FILE.png", help="write the decode figure")
    p.add_argument("--skip-bad-frames", action="store_true",
                   help="treat unreadable frames as missing observations instead of stopping")
    p.add_argument("--elevation", type=float, metavar="DEG",
                   help="undo vertical perspective for a camera elevation of DEG degrees "
                        "(intrinsics from the synth folder's camera.json, else a 60° "
                        "horizontal field of view)")
    p.add_argument("--camera-height", type=float, metavar="M",
                   help="camera height above the ground (m; with --camera-elevation): the "
                        "path is drawn on the ground in metres")
    p.add_argument("--camera-elevation", type=float, metavar="DEG",
                   help="angle of the optical axis below the horizon (degrees; default "
                        "--elevation's): sets the walker's bearing and ground position")
    p.add_argument("--hfov", type=float, metavar="DEG",
                   help="horizontal field of view (degrees, default 60; a synth folder's "
                        "camera.json is used when no camera option is given); also the "
                        "camera the people front end's motion cue assumes")
    p.add_argument("--motion-cue", type=float, metavar="KAPPA",
                   help="weight κ of each tracked person's direction of motion as view "
                        "evidence (people front end; default 16, 0 turns it off: silhouettes "
                        "only)")
    p.add_argument("--decoder-option", action="append", default=[], type=_option,
                   metavar="KEY=VALUE", help="extra decoder option (repeatable), e.g. q=3")
    p.add_argument("--step", type=float, default=1.0, help="trajectory step length")
    p.add_argument("--quiet", action="store_true", help="print only the summary line")
    p.add_argument("--scores", metavar="SCORES.npz",
                   help="decode a score file written by `hmmgait score` (no frames are read; "
                        "--models/--matlab-models, if given, must be the bank that scored it)")
    add_workers_argument(p, default=1,
                         help="processes that read, segment and featurise frames (default 1); "
                              "for a collection: videos decoded in parallel")
    p.add_argument("--split-video", action="store_true",
                   help="with --workers N: each worker reads, segments, featurises and scores "
                        "its own parts of the video (only scores cross processes; the result "
                        "is the same)")
    add_dask_argument(p, help="a collection on Dask: a scheduler address (tcp://host:8786) or "
                              "'local' (a LocalCluster of --workers processes)")
    p.add_argument("--scores-dir", metavar="DIR",
                   help="a collection: keep every video's score file in DIR (<video>.npz) and "
                        "reuse them, so other decoders re-run without reading frames")


def run(args) -> int:
    from hmmgait.run.decode_outputs import summary_lines, write_outputs
    from hmmgait.run.decode_video import DecodeRequest, decode_video
    from hmmgait.sweep.collection import is_collection

    frames = args.frames if isinstance(args.frames, list) else [args.frames] * bool(args.frames)
    if is_collection(frames) or getattr(args, "dask", None) or getattr(args, "scores_dir", None):
        from hmmgait.commands.decode_collection import run as run_collection
        return run_collection(args, frames)
    args.frames = frames[0] if frames else None

    # ffmpeg (inside OpenCV) otherwise prints its own "[mov @ 0x…] moov atom not found"
    # lines around our one-line error; unreadable frames are reported by us.  Read when
    # the backend first opens a video, so setting it here is early enough.
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "8")      # AV_LOG_FATAL
    if args.scores is None and args.frames is None:
        raise HmmgaitError("give FRAMES (a video, an image folder or a synth folder) or "
                           "--scores SCORES.npz (see `hmmgait decode --help`)")
    if args.workers < 1:
        raise HmmgaitError(f"--workers must be ≥ 1, got {args.workers}")
    if args.out:
        # a folder only when several people may be decoded (one CSV each)
        if args.people not in (None, 1):
            if Path(args.out).suffix.lower() == ".csv":
                raise HmmgaitError(f"--out {args.out}: --people {args.people} decodes several "
                                   "people: give a folder (one track-<id>.csv each)")
            output_folder(args.out, "--out")
        else:
            output_file(args.out, "--out")
    if args.plot:
        output_file(args.plot, "--plot", image=True)
    if args.tracks:
        output_file(args.tracks, "--tracks")
    if args.overlay:
        output_file(args.overlay, "--overlay")
        if Path(args.overlay).suffix.lower() not in (".mp4", ".m4v", ".mov"):
            raise HmmgaitError(f"--overlay {args.overlay}: expected an .mp4 file (mp4v)")
    # everything that can be checked is checked before the (seconds-long) bank loading
    check_decode_numbers(args)
    if args.person is not None and args.people is not None:
        raise HmmgaitError("give --person ID or --people all|N, not both")
    # the decoder's configuration, built once (an unknown name lists the known ones)
    cfg, = decoder_configs([args.decoder], {args.decoder: dict(args.decoder_option)},
                           names_flag="--decoder")
    if args.motion_cue is not None and not (np.isfinite(args.motion_cue) and args.motion_cue >= 0):
        raise HmmgaitError(f"--motion-cue must be a weight ≥ 0, got {args.motion_cue:g}")
    if args.hfov is not None and not (np.isfinite(args.hfov) and 0 < args.hfov < 180):
        raise HmmgaitError(f"--hfov must be a field of view in (0°, 180°), got {args.hfov:g}")
    req = DecodeRequest(frames=args.frames, models=args.models, matlab_models=args.matlab_models,
                        decoder=cfg, init_label=args.init_label,
                        segment=args.segment, params=segment_params(args),
                        elevation=args.elevation, step=args.step, workers=args.workers,
                        split_video=bool(getattr(args, "split_video", False)),
                        skip_bad_frames=args.skip_bad_frames, progress=not args.quiet,
                        people=args.people, person=args.person, tracks=bool(args.tracks),
                        scores=args.scores, camera_height=args.camera_height,
                        camera_elevation=args.camera_elevation, hfov=args.hfov,
                        motion_cue=args.motion_cue)
    result = decode_video(req)
    written = write_outputs(result, out=args.out, plot=args.plot, tracks=args.tracks,
                            overlay=args.overlay, progress=not args.quiet)
    lines = summary_lines(result, quiet=args.quiet)
    if written:
        lines[-1] += ", wrote " + ", ".join(written)
    print("\n".join(lines))
    from hmmgait.sweep.collection import is_collection
    return 0
