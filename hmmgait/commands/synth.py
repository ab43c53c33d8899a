"""``hmmgait synth``: render a synthetic aerial gait video with ground truth.

    hmmgait synth --scenario NAME [--height H] [--seed N] [--frames N] [--no-rgb|--rgb] --out DIR
    hmmgait synth --scenario train --sequences [--no-rgb] --out DIR
    hmmgait synth --motion FILE.npz [--height H] [--distance D] [--seed N] --out DIR
"""
from __future__ import annotations

import sys
from pathlib import Path

from hmmgait.commands._checks import output_folder
from hmmgait.evaluation.tables import format_height
from hmmgait.errors import HmmgaitError


def add_arguments(parser) -> None:
    from hmmgait.synth.scenarios import SCENARIOS
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", choices=sorted(SCENARIOS), help="a built-in scenario preset")
    src.add_argument("--motion", metavar="FILE.npz",
                     help="render a recorded motion: .npz with 'joints' (T, 13, 3) and 'fps'")
    parser.add_argument("--height", type=float, default=None,
                        help="camera height in metres (default: the scenario's; 10 for --motion)")
    parser.add_argument("--distance", type=float, default=30.0,
                        help="--motion only: ground distance of the camera from the path's centre (m)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--frames", type=int, default=None, help="render only the first N frames")
    col = parser.add_mutually_exclusive_group()
    col.add_argument("--no-rgb", dest="rgb", action="store_false", default=None,
                     help="masks only (much faster)")
    col.add_argument("--rgb", dest="rgb", action="store_true",
                     help="also RGB frames for 'train' (its default is masks only)")
    parser.set_defaults(rgb=None)
    parser.add_argument("--sequences", action="store_true",
                        help="with --scenario train: write its 72 source videos (≈ 44 000 frames: "
                             "the paper's circle walks and the varied walks, one synth folder "
                             "each, RGB unless --no-rgb) instead of the selection")
    parser.add_argument("--out", required=True, help="output folder")


def _warn_if_tiny(masks, height) -> None:
    """A walker too small for segmentation (e.g. a huge --height) renders 'fine'
    but every frame would decode as missing: say so rather than stay silent."""
    import numpy as np

    from hmmgait.vision.segment import SegmentParams

    if masks is None or not len(masks):
        return
    # per-frame areas without a full-frame (T, H, W) copy (masks are CroppedMasks)
    area = float(np.median(masks.sum(axis=(1, 2))))
    need = SegmentParams().min_person_pixels
    if area < need:
        print(f"hmmgait synth: warning: the walker covers only {area:.0f} pixels per frame "
              f"(median) at h={height} m; segmentation needs ≥ {need}, so its frames will "
              f"decode as missing", file=sys.stderr)


def run(args) -> int:
    from hmmgait.synth.scenarios import generate, generate_motion
    out = Path(args.out)
    output_folder(out, "--out")
    progress = sys.stderr.isatty()
    if args.motion:
        from hmmgait.synth.motion import load_motion
        joints, fps = load_motion(args.motion)
        if args.frames is not None:
            if args.frames < 1:
                raise HmmgaitError(f"--frames must be ≥ 1, got {args.frames}")
            joints = joints[:args.frames]
        h = 10.0 if args.height is None else args.height
        if not h > 0 or not args.distance >= 0:
            raise HmmgaitError(f"--height must be > 0 and --distance ≥ 0, got {h} and {args.distance}")
        result = generate_motion(joints, fps, height=h, distance=args.distance, seed=args.seed,
                                 out=out, progress=progress, rgb=args.rgb is not False,
                                 source=args.motion)
    elif args.sequences:
        from hmmgait.synth.scenarios import train_sequences
        if args.scenario != "train":
            raise HmmgaitError(f"--sequences needs --scenario train, got --scenario {args.scenario}")
        n = k = 0
        for result in train_sequences(seed=args.seed, height=10.0 if args.height is None else args.height,
                                      out=out, rgb=args.rgb is not False, progress=progress,
                                      frames=args.frames):
            n += len(result)
            k += 1
        print(f"wrote {out}: {k} training sequences, {n} frames")
        print(size_line(out))
        return 0
    else:
        result = generate(args.scenario, height=args.height, seed=args.seed, out=out,
                          progress=progress, frames=args.frames, rgb=args.rgb)
    info = result.info
    _warn_if_tiny(result.masks, info.get("height"))
    h = info.get("height")
    print(f"wrote {out}: {len(result)} frames ({'RGB + masks' if result.frames is not None else 'masks'}), "
          f"scenario {info.get('scenario')}, h={format_height(h)}")
    print(violation_verdict(info))
    print(size_line(out))
    return 0


def violation_verdict(info: dict) -> str:
    """One line saying what the ground truth's graph-violation rate means.

    A violation is a frame-to-frame change of the true state that is not an
    edge of the paper's transition graph (a view change while the pose stays,
    or a pose skipped).  No decoder that follows the graph can reproduce it, so
    the rate bounds the error the graph itself costs on these labels.
    """
    rate = 100.0 * float(info.get("graph_violation_rate", 0.0) or 0.0)
    if rate <= 2.0:
        verdict = "fine: the ground truth follows the paper's transition graph almost everywhere"
    elif rate <= 5.0:
        verdict = ("acceptable: some true transitions (a view change without a pose step, a "
                   "skipped pose) are off the graph; errors of that size are the graph's, not "
                   "the decoder's")
    else:
        verdict = ("HIGH: the walk changes state faster than the 64-state graph allows (a high "
                   "cadence or sharp turns); graph-following decoders will be wrong on at least "
                   "this share of frames")
    return (f"graph violations {rate:.2f} % of frame-to-frame transitions (not an edge of the "
            f"paper's graph) — {verdict}")


def size_line(out) -> str:
    """``disk: 61.3 MB in DIR (frames.avi 60.1 MB, …)``: what the folder takes."""
    out = Path(out)
    files = [p for p in out.rglob("*") if p.is_file()]
    total = sum(p.stat().st_size for p in files)
    big = sorted(((p.stat().st_size, p.relative_to(out).as_posix()) for p in files), reverse=True)[:3]
    parts = ", ".join(f"{name} {_mb(n)}" for n, name in big)
    return f"disk: {_mb(total)} in {out} ({parts})"


def _mb(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e5 else f"{n / 1e3:.0f} KB"
