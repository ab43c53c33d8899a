"""``hmmgait decode FRAMES``: poses, views and a path from a video, an image
folder or a synth folder, with the authors' MATLAB classifiers or a saved
hmmgait bank, and any registered decoder."""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from hmmgait.commands._checks import (check_label, decoder_options, input_folder, label_arg,
                                      output_file, roi_arg, segment_params)
from hmmgait.errors import FrameError, HmmgaitError


def _roi(text: str):
    return roi_arg(text)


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
    p.add_argument("frames", metavar="FRAMES", nargs="*",
                   help="video file, folder of images (natural order) or hmmgait synth folder "
                        "(not needed with --scores); several, a folder of videos or a .txt "
                        "list of them decode a collection into --out DIR")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--matlab-models", metavar="DIR",
                     help="the authors' classifier folder (classifier01.mat … classifier64.mat)")
    src.add_argument("--models", metavar="MODEL_DIR", help="a bank saved by 'hmmgait train'")
    p.add_argument("--decoder", default="dcs", help="decoder name (default: dcs)")
    p.add_argument("--init-label", type=label_arg, metavar="L",
                   help="MATLAB label (1…64) of the state before the first frame (DCS without "
                        "a C64, as the authors' release: 37)")
    p.add_argument("--roi", type=_roi, metavar="X,Y,W,H",
                   help="crop every frame first (MATLAB imcrop rectangle, 1-based)")
    p.add_argument("--threshold", type=float, metavar="LEVEL",
                   help="im2bw level in [0, 1] (default 95/255)")
    p.add_argument("--out", metavar="FILE.csv|DIR",
                   help="write the decode CSV (a collection: the folder of per-video outputs)")
    p.add_argument("--plot", metavar="FILE.png", help="write the decode figure")
    p.add_argument("--skip-bad-frames", action="store_true",
                   help="treat unreadable frames as missing observations instead of stopping")
    p.add_argument("--elevation", type=float, metavar="DEG",
                   help="undo vertical perspective for a camera elevation of DEG degrees "
                        "(intrinsics from the synth folder's camera.json, else a 60° "
                        "horizontal field of view)")
    p.add_argument("--decoder-option", action="append", default=[], type=_option,
                   metavar="KEY=VALUE", help="extra decoder option (repeatable), e.g. q=3")
    p.add_argument("--step", type=float, default=1.0, help="trajectory step length")
    p.add_argument("--quiet", action="store_true", help="print only the summary line")
    p.add_argument("--scores", metavar="SCORES.npz",
                   help="decode a score file written by `hmmgait score` (no frames are read; "
                        "--models/--matlab-models, if given, must be the bank that scored it)")
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="processes that read, segment and featurise frames (default 1); "
                        "for a collection: videos decoded in parallel")
    p.add_argument("--split-video", action="store_true",
                   help="with --workers N: each worker reads, segments, featurises and scores "
                        "its own parts of the video (only scores cross processes; the result "
                        "is the same)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="a collection on Dask: a scheduler address (tcp://host:8786) or "
                        "'local' (a LocalCluster of --workers processes)")
    p.add_argument("--scores-dir", metavar="DIR",
                   help="a collection: keep every video's score file in DIR (<video>.npz) and "
                        "reuse them, so other decoders re-run without reading frames")


def _load_bank(args):
    if args.matlab_models:
        from hmmgait.classify.matlab import load_matlab_bank

        input_folder(args.matlab_models, "--matlab-models",
                     "the authors' classifier01.mat … classifier64.mat")
        return load_matlab_bank(args.matlab_models)
    input_folder(args.models, "--models", "a bank saved by `hmmgait train`")
    from hmmgait.classify.store import load_bank
    bank = load_bank(args.models)
    if (getattr(bank, "feature_info_", None) or {}).get("name") == "cnn":
        from hmmgait.run.cnn_workflow import load_cnn_models
        bank = load_cnn_models(args.models)[0]       # carries its CNN as bank.cnn_extractor_
    return bank


def _homography(args, source):
    if args.elevation is None:
        return None
    from hmmgait.vision.frames import SynthFolderSource
    from hmmgait.vision.perspective import default_intrinsics, homography_from_elevation

    K = None
    if isinstance(source, SynthFolderSource):
        try:
            K = np.asarray(source.camera()["K"], float)
        except (FileNotFoundError, KeyError):
            K = None
    if K is None:
        for _, rgb, _ in source:
            if rgb is not None:
                K = default_intrinsics(rgb.shape[1], rgb.shape[0])
                break
    if K is None:
        raise ValueError(f"{args.frames}: no readable frame to size the camera intrinsics")
    return homography_from_elevation(args.elevation, K)


def _check_roi(roi, source) -> None:
    """The crop must overlap the frames: checked on the first readable frame
    (an unreadable one is reported by the decode itself)."""
    from hmmgait.vision.segment import imcrop

    for number, rgb, _ in source:
        if rgb is None:
            continue
        crop, _, _ = imcrop(np.asarray(rgb), roi)
        if crop.size == 0:
            x, y, w, h = roi
            raise HmmgaitError(f"--roi {x},{y},{w},{h} lies outside the frames (frame {number} "
                               f"is {rgb.shape[1]}×{rgb.shape[0]} pixels; X,Y are 1-based "
                               f"column, row of the top-left corner)")
        return


def _decode_score_file(args, options):
    """``--scores``: decode a score file (checked against the bank when one is named)."""
    from hmmgait.run.scorefile import load_scores
    from hmmgait.graph.states import DEFAULT_STATE_SPACE
    from hmmgait.run.streaming import decode_scored

    bank = _load_bank(args) if (args.models or args.matlab_models) else None
    scored = load_scores(args.scores, bank=bank)
    init_state = None
    if args.init_label is not None:
        init_state = args.init_label - 1
    space = bank.state_space if bank is not None else DEFAULT_STATE_SPACE
    return decode_scored(scored, args.decoder, state_space=space, init_state=init_state,
                         options=options, step=args.step)


def run(args) -> int:
    from hmmgait.run.collection import is_collection
    from hmmgait.vision.frames import open_frames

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
    if args.scores is None and not (args.models or args.matlab_models):
        raise HmmgaitError("one of --models MODEL_DIR or --matlab-models DIR is required "
                           "(or --scores SCORES.npz; see `hmmgait decode --help`)")
    if args.workers < 1:
        raise HmmgaitError(f"--workers must be ≥ 1, got {args.workers}")
    if args.out:
        output_file(args.out, "--out")
    if args.plot:
        output_file(args.plot, "--plot", image=True)
    # everything that can be checked is checked before the (seconds-long) bank loading
    check_label(args.init_label)
    if args.threshold is not None and not 0.0 <= args.threshold <= 1.0:
        raise HmmgaitError(f"--threshold must be an im2bw level in [0, 1], got {args.threshold:g}")
    if not (np.isfinite(args.step) and args.step > 0):
        raise HmmgaitError(f"--step must be a positive trajectory step length, got {args.step:g}")
    if args.elevation is not None and not (np.isfinite(args.elevation)
                                           and -89.0 < args.elevation < 89.0):
        raise HmmgaitError(f"--elevation must be a camera elevation in (−89°, 89°), got "
                           f"{args.elevation:g}")
    from hmmgait.decode.registry import get as get_decoder

    try:
        get_decoder(args.decoder)
    except ValueError as exc:                # unknown name: the list of known ones
        raise HmmgaitError(f"--decoder: {exc}") from None
    options = dict(args.decoder_option)
    decoder_options(args.decoder, options)
    params = segment_params(args)
    from hmmgait.run.streaming import decode_scored, score_frames

    if args.scores is not None:
        run_, source = _decode_score_file(args, options), None
        if args.frames is not None:          # only to show a frame in --plot
            source = open_frames(args.frames, skip_bad_frames=True)
    else:
        source = open_frames(args.frames, skip_bad_frames=args.skip_bad_frames)
        if args.roi is not None:
            _check_roi(args.roi, source)
        bank = _load_bank(args)
        init_state = None
        if args.init_label is not None:
            check_label(args.init_label, n=bank.state_space.n_states)
            init_state = args.init_label - 1
        H = _homography(args, source)
        cnn = getattr(bank, "cnn_extractor_", None)
        try:
            if cnn is not None:
                # the CNN reads the person's RGB crops: the in-memory path
                # (streaming covers HOG banks)
                from hmmgait.run.pipeline import decode_frames
                run_ = decode_frames(source, bank, args.decoder, params,
                                     init_state=init_state, homography=H, options=options,
                                     step=args.step, progress=not args.quiet,
                                     skip_bad_frames=args.skip_bad_frames)
            else:
                from hmmgait.run.pipeline import check_bank_features
                from hmmgait.run.streaming import needs_c4
                from hmmgait.vision.hog import hog_length

                check_bank_features(bank, "hog", hog_length(params.out_shape))
                # streaming: features are dropped once scored (memory flat in the
                # frames); an HMM decoder needs only the C64: the C4s are neither
                # run nor kept
                if getattr(args, "split_video", False) and args.workers > 1:
                    from hmmgait.run.parallel import score_frames_parallel as score_frames
                scored = score_frames(source, bank, params, homography=H,
                                      workers=args.workers, progress=not args.quiet,
                                      skip_bad_frames=args.skip_bad_frames,
                                      c4=needs_c4(args.decoder)
                                      or not getattr(bank, "has_c64", False))
                run_ = decode_scored(scored, args.decoder, state_space=bank.state_space,
                                     init_state=init_state, options=options, step=args.step)
        except FrameError as exc:
            if args.skip_bad_frames:
                raise
            raise FrameError(f"{exc} (--skip-bad-frames turns it into a missing frame)",
                             frame=exc.frame, path=exc.path) from None
    dec, traj, fs = run_.decoding, run_.trajectory, run_.feature_set
    if args.out:
        from hmmgait.report.decode_csv import write_decode_csv

        write_decode_csv(args.out, dec, traj, frame_numbers=fs.frame_numbers)
    if args.plot:
        from hmmgait.report.decode_figure import plot_decode
        from hmmgait.vision.frames import open_frames as _open

        t = dec.n_frames - 1
        present = np.flatnonzero(~fs.missing)
        if present.size:
            t = int(present[-1])
        frame = None
        files = getattr(source, "files", None)
        if source is None:
            pass                          # --scores without FRAMES: no frame to show
        elif files is not None:           # a folder: read just the frame shown
            from hmmgait.vision.frames import read_image

            try:
                frame = read_image(files[int(fs.frame_numbers[t]) - 1])
            except ValueError:
                frame = None
        else:
            for n, rgb, _ in _open(args.frames, skip_bad_frames=True):
                if n == fs.frame_numbers[t]:
                    frame = rgb
                    break
        name = Path(args.frames or args.scores)
        label = f"{name.parent.name}/{name.name}" if name.name == "frames" else name.name
        start = f", from label {args.init_label}" if args.init_label is not None else ""
        plot_decode(args.plot, dec, traj, frame=frame,
                    silhouette=None if fs.missing[t] else fs.image(t),
                    bbox=fs.bboxes[t] if fs.bboxes else None, frame_index=t,
                    title=f"{label}: {dec.decoder}{start}")
    evals = dec.binary_evaluations
    if not args.quiet:
        print("pose: " + "".join(str(int(v)) for v in dec.poses))
        print("view: " + "".join(str(int(v)) for v in dec.views))
        for t in np.flatnonzero(fs.missing):
            print(f"frame {int(fs.frame_numbers[t])}: missing ({fs.reasons[t]})")
    print(f"{dec.n_frames} frames, {int(dec.missing.sum())} missing, {dec.pose_changes} pose "
          f"changes, {evals.mean():.2f} binary SVM evaluations per frame "
          f"({int(evals.sum())} in total), decoder {dec.decoder}"
          + (f", CSV {args.out}" if args.out else "") + (f", plot {args.plot}" if args.plot else ""))
    return 0

