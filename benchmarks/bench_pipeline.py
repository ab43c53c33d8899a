"""Cost of the published pipeline per 1280×720 frame, as ratios in one run.

    python benchmarks/bench_pipeline.py [--json FILE] [--frames 30] [--repeat 3] [--hog 256]

Measured in the same process, each the median of ``--repeat`` passes:

* ``decode_jpeg``: reading and decoding the JPEG alone (the baseline);
* ``full``: JPEG decode + ROI crop + segmentation + HOG + one DCS step
  (one C4: 6 binary SVMs) per frame;
* ``segment`` and ``hog_one`` separately, per frame;
* ``hog_batch``: HOG alone on ``--hog`` silhouettes in one call
  (silhouettes per second).

Frames: the authors' 1280×720 JPEGs from ``../shared/reference`` (their
crop 100,50,950,660 and their 64 C4s) when present, else synthetic
1280×720 JPEGs of a dark figure on textured grass and a bank of random
linear C4s of the same size (the DCS cost does not depend on the weights).
The JSON holds the raw seconds per frame and the ratios full / decode_jpeg.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _synthetic_frames(folder: Path, n: int, seed: int = 0):
    from PIL import Image

    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        grass = np.clip(rng.normal([90, 140, 70], 18, size=(720, 1280, 3)), 0, 255)
        img = grass.astype(np.uint8)
        x0 = 500 + 4 * i
        img[530:640, x0:x0 + 30] = 25                    # body
        img[640:660, x0 - 10:x0 + 8] = 25                # legs apart
        img[640:660, x0 + 22:x0 + 40] = 25
        Image.fromarray(img).save(folder / f"frame{i + 1:04d}.jpg", quality=90)
    return sorted(folder.glob("*.jpg"))


def _random_bank(seed: int = 0):
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.ecoc import ECOCClassifier
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

    rng = np.random.default_rng(seed)
    coding = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                       [0, 0, -1, 0, -1, -1]])
    W = rng.normal(scale=0.01, size=(6, 32292))
    models = [ECOCClassifier.from_linear(np.sort(SS.successors[s]), coding, W,
                                         rng.normal(size=6)) for s in range(SS.n_states)]
    return ClassifierBank.from_models(models)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results here (also printed)")
    ap.add_argument("--frames", type=int, default=30, help="frames per pass")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--hog", type=int, default=256, help="silhouettes for the HOG batch")
    args = ap.parse_args(argv)

    from hmmgait.decode.scores import BankScores
    from hmmgait.util.reference import reference_dir
    from hmmgait.vision.frames import read_image
    from hmmgait.vision.hog import hog_matlab
    from hmmgait.vision.segment import SegmentParams, segment_frame

    ref = reference_dir()
    tmp = None
    if ref is not None and (ref / "uav-circle-h10" / "frames").is_dir():
        from hmmgait.classify.matlab import load_matlab_bank

        files = sorted((ref / "uav-circle-h10" / "frames").glob("*.jpg"))[:args.frames]
        bank = load_matlab_bank(ref / "uav-circle-h10" / "c4")
        params = SegmentParams(roi=(100, 50, 950, 660))
        source = "authors' reference frames and C4s"
    else:
        tmp = tempfile.TemporaryDirectory()
        files = _synthetic_frames(Path(tmp.name), args.frames)
        bank = _random_bank()
        params = SegmentParams()
        source = "synthetic 1280x720 JPEGs, random linear C4s"
    n = len(files)
    frames = [read_image(f) for f in files]
    segs = [segment_frame(f, params) for f in frames]
    sils = np.stack([s.image if s.image is not None else np.zeros((160, 96), np.uint8)
                     for s in segs])

    def decode_only():
        for f in files:
            read_image(f)

    def segment_only():
        for f in frames:
            segment_frame(f, params)

    def hog_one():
        for s in sils:
            hog_matlab(s)

    def full():
        state = 36
        for f in files:
            seg = segment_frame(read_image(f), params)
            if seg.silhouette is None:
                continue
            x = hog_matlab(seg.image)[None]
            sc = BankScores(bank, x)
            loss = sc.c4_loss_one(0, state)
            state = int(bank.state_space.successors[state, int(np.argmin(loss))])

    rng = np.random.default_rng(0)
    batch = sils[rng.integers(0, n, size=args.hog)]
    hog_matlab(batch[:4])                                         # warm-up
    t_decode = _median_time(decode_only, args.repeat) / n
    t_segment = _median_time(segment_only, args.repeat) / n
    t_hog_one = _median_time(hog_one, args.repeat) / n
    t_full = _median_time(full, args.repeat) / n
    t_batch = _median_time(lambda: hog_matlab(batch), args.repeat)
    result = {
        "benchmark": "pipeline per 1280x720 frame",
        "source": source, "frames": n, "repeat": args.repeat,
        "seconds_per_frame": {"decode_jpeg": t_decode, "segment": t_segment,
                              "hog_one": t_hog_one, "full": t_full},
        "ratio_full_over_decode_jpeg": t_full / t_decode,
        "full_frames_per_second": 1.0 / t_full,
        "hog_batch": {"silhouettes": int(args.hog), "seconds": t_batch,
                      "silhouettes_per_second": args.hog / t_batch},
        "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                    "numpy": np.__version__},
    }
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(text + "\n")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
