"""Real clips: do the decoded views, headings and cadence agree with each walker's own motion?

Question: On real footage (stock clips from public repositories, never
trained on) there are no labels, but each tracked walker's direction of
motion is in its track.  Through the whole front end (people detection,
tracking, silhouettes, the default HOG bank), does each walking track's
decoded heading agree with that direction (mean absolute error ≤ 25°, the
view within one bin), is its cadence in the human range (1.4–2.4 steps/s),
and are standing people reported standing and not decoded as steps?

Set-up: every video in ``--clips`` (default ``$HMMGAIT_CLIPS``); the front
end of ``hmmgait decode VIDEO`` (``run.people.score_people``, default
parameters) scored once per clip; each decoder of ``--decoders`` then runs
through ``run.decode_video.decode_people`` (the measured rate, the standing
and gap rules of ``run/holds.py``), as ``hmmgait decode VIDEO --people all``
does.  The reference heading of a track is its ground direction of motion
relative to the line of sight (DESIGN.md), from its foot points back-
projected on the ground of a tilted pinhole camera
(``path.los.assumed_camera``, a ``path.camera.GroundCamera``: elevation
and horizontal field of view per clip from :data:`CAMERAS`, or a
``<clip>.camera.json`` beside it, else 45° and 60°).  Scored rows: walking, observed, not inferred,
reference defined.  Tracks counted as walkers: median box height ≥ 60 px
and walking on ≥ half of their rows.

Outputs (``--out``, default docs/results/real_clips/): ``tracks.csv`` /
``tracks.json`` (one row per clip, decoder and track: frames, height px,
walking fraction, heading MAE vs motion, view agreement within one bin,
cadence steps/s, standing fraction and steps decoded while standing),
``summary.md`` (per clip and decoder, and this docstring's answer).

Answer: see ``summary.md`` (written by the run; the figures are pasted
in the issue's closing note).

    HMMGAIT_CLIPS=DIR python experiments/real_clips.py [--clips DIR]
        [--decoders pf-heading-lag,cadence-smooth] [--frames N] [--out DIR]
        [--models MODEL_DIR]
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from hmmgait.evaluation.real_clips import (DEFAULT_ELEVATION_DEG, DEFAULT_HFOV_DEG,  # noqa: E402
                                           score_person_run)

DEFAULT_OUT = ROOT / "docs" / "results" / "real_clips"
VIDEO_EXT = (".mp4", ".avi", ".mov", ".mkv", ".m4v")
#: camera assumptions of the clips this was run on, and how each was measured
CAMERAS = {
    # github.com/anubhav666/Distance-Check---People-Counter @1bbc165, videos/
    "example_02.mp4": {"elevation_deg": 30.0, "hfov_deg": 60.0,
                       "how": "the floor's round markers: minor/major axis 0.42–0.50 "
                              "(= sin of the ray's elevation) in rows 250–350 of 720"},
}
COLUMNS = ("clip", "decoder", "motion_cue", "track", "frames", "height_px", "walking_fraction",
           "standing_fraction", "scored", "heading_mae_deg", "view_within_one",
           "cadence_steps_per_s", "standing_steps", "walker")


def camera_of(clip: Path) -> dict:
    side = clip.with_suffix(".camera.json")
    if side.is_file():
        cam = json.loads(side.read_text())
        cam.setdefault("how", f"{side.name}")
        return cam
    return dict(CAMERAS.get(clip.name, {"elevation_deg": DEFAULT_ELEVATION_DEG,
                                        "hfov_deg": DEFAULT_HFOV_DEG,
                                        "how": "not measured: defaults"}))


class _Head:
    """The first ``n`` frames of a source (a quick run)."""

    def __init__(self, src, n):
        self.src, self.n = src, int(n)
        self.fps = getattr(src, "fps", None)

    def __len__(self):
        return min(len(self.src), self.n)

    def iter_timed(self):
        for k, item in enumerate(self.src.iter_timed()):
            if k >= self.n:
                break
            yield item

    def __iter__(self):
        for k, item in enumerate(self.src):
            if k >= self.n:
                break
            yield item


def _reclassified(seq):
    """``seq`` with its activity classified again by today's
    :func:`hmmgait.vision.activity.classify_activity` (a cached front end's
    output; from the sequence's own foot points and boxes, where the tracker
    used its records: 95-97 % of rows agree when the code is the same)."""
    import dataclasses

    from hmmgait.vision.activity import classify_activity

    h = np.array([np.nan if b is None else float(b[3]) for b in
                  (seq.bboxes or [None] * seq.n_frames)])
    if seq.foot_xy is None or seq.times_s is None:
        return seq
    act = classify_activity(seq.times_s, seq.foot_xy, h, ~np.asarray(seq.missing, bool))
    return dataclasses.replace(seq, activity=act)


def _save_cache(folder: Path, seqs, tracks, bank) -> None:
    """The front end's scored tracks as score files (.npz + JSON, no pickle:
    :func:`hmmgait.run.scorefile.save_person_scores`) and ``tracks.json``."""
    from hmmgait.run.scorefile import bank_fingerprint, save_person_scores

    folder.mkdir(parents=True, exist_ok=True)
    walking = {t.track_id: t.walking_frames for t in tracks}
    bank_id = bank_fingerprint(bank)
    files = []
    for i, q in enumerate(seqs):
        files.append(f"person-{i}.npz")
        save_person_scores(folder / files[-1], q, bank_id, walking.get(q.track_id))
    (folder / "tracks.json").write_text(json.dumps({"files": files}))


def _load_cache(folder: Path, bank):
    """``(sequences, tracks)`` from :func:`_save_cache`'s folder, or None (absent,
    or scored by another bank or code: scored again)."""
    from types import SimpleNamespace

    from hmmgait.run.scorefile import ScoreFileError, bank_fingerprint, load_person_scores

    try:
        files = json.loads((folder / "tracks.json").read_text())["files"]
        got = [load_person_scores(folder / f, bank_id=bank_fingerprint(bank)) for f in files]
    except (OSError, ValueError, KeyError, ScoreFileError):
        return None
    # decode_people reads a track's walking frames from its summary
    tracks = [SimpleNamespace(track_id=q.track_id, walking_frames=w) for q, w in got
              if w is not None]
    return [q for q, _ in got], tracks


def run_clip(clip: Path, decoders, cues, bank, features, frames=None, log=print,
             cache=None, reclassify=False):
    from hmmgait.errors import HmmgaitError
    from hmmgait.run.decode_video import DecodeRequest, decode_people
    from hmmgait.run.people import score_people
    from hmmgait.vision.frames import open_frames
    from hmmgait.vision.people import PeopleParams

    cam = camera_of(clip)
    src = open_frames(str(clip))
    if frames:
        src = _Head(src, frames)
    size = None
    for _, rgb, _ in src:
        if rgb is not None:
            size = (rgb.shape[1], rgb.shape[0])
            break
    t0 = time.perf_counter()
    cached = None if cache is None else Path(cache) / f"{clip.name}-{frames or 'all'}"
    got = None if cached is None else _load_cache(cached, bank)
    if got is not None:
        # a throw-away local cache of the front end's output (never shared or committed):
        # re-decoding a clip with other decoder settings need not re-run the tracker
        seqs, tracks = got
        if reclassify:
            seqs = [_reclassified(q) for q in seqs]
    else:
        seqs, tracks = score_people(src, bank, people_params=PeopleParams(), features=features,
                                    progress=False)
        seqs, tracks = list(seqs), list(tracks)
        if cached is not None:
            _save_cache(cached, seqs, tracks, bank)
    log(f"{clip.name}: {len(seqs)} tracks scored in {time.perf_counter() - t0:.0f} s, "
        f"{seqs[0].fps if seqs else float('nan'):.3g} fps measured; camera {cam}")
    rows, refused = [], []
    for name in decoders:
        for kappa in cues:
            req = DecodeRequest(frames=str(clip), decoder=name, people="all", tracks=True,
                                progress=False, motion_cue=float(kappa),
                                elevation=cam["elevation_deg"], hfov=cam["hfov_deg"])
            try:
                runs = decode_people(seqs, tracks, range(len(seqs)), req, bank.state_space,
                                     label=clip.name, image_size=size)
            except HmmgaitError as exc:          # e.g. a rate the decoder refuses
                log(f"{clip.name}: {name} κ={kappa:g} refused: {exc}")
                refused.append({"clip": clip.name, "decoder": name, "motion_cue": float(kappa),
                                "error": str(exc)})
                continue
            for i in sorted(runs, key=lambda i: seqs[i].track_id):
                r = score_person_run(runs[i], size, elevation_deg=cam["elevation_deg"],
                                     hfov_deg=cam["hfov_deg"])
                walker = bool(r["height_px"] >= 60 and r["walking_fraction"] >= 0.5)
                rows.append({"clip": clip.name, "decoder": name, "motion_cue": float(kappa),
                             "track": int(seqs[i].track_id), **r, "walker": walker})
    cam = dict(cam, refused=refused)
    return rows, cam


def _fmt(v):
    if isinstance(v, (float, np.floating)):
        return "" if not np.isfinite(v) else f"{v:.3g}"
    return str(v)


def summarise(rows) -> list[dict]:
    out = []
    keys = sorted({(r["clip"], r["decoder"], r["motion_cue"]) for r in rows})
    for clip, dec, cue in keys:
        rs = [r for r in rows if (r["clip"], r["decoder"], r["motion_cue"]) == (clip, dec, cue)]
        w = [r for r in rs if r["walker"] and r["scored"] > 0]
        mae = np.array([r["heading_mae_deg"] for r in w], float)
        cad = np.array([r["cadence_steps_per_s"] for r in w], float)
        scored = np.array([r["scored"] for r in w], float)
        agree = np.array([r["view_within_one"] for r in w], float)
        st = [r for r in rs if r["standing_fraction"] >= 0.5]
        out.append({
            "clip": clip, "decoder": dec, "motion_cue": cue, "tracks": len(rs),
            "walkers": len(w),
            "heading_mae_deg_median": float(np.median(mae)) if mae.size else float("nan"),
            "heading_mae_deg_pooled": (float(np.sum(mae * scored) / scored.sum())
                                       if scored.sum() else float("nan")),
            "walkers_mae_le_25": int(np.sum(mae <= 25)),
            "view_within_one_pooled": (float(np.sum(agree * scored) / scored.sum())
                                       if scored.sum() else float("nan")),
            "cadence_median": float(np.nanmedian(cad)) if np.isfinite(cad).any() else float("nan"),
            "walkers_cadence_in_range": int(np.sum((cad >= 1.4) & (cad <= 2.4))),
            "standing_tracks": len(st),
            "standing_steps": float(sum(r["standing_steps"] for r in st))})
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__)
    p.add_argument("--clips", default=os.environ.get("HMMGAIT_CLIPS"),
                   help="folder of videos (default $HMMGAIT_CLIPS)")
    p.add_argument("--decoders", default="pf-heading-lag,cadence-smooth")
    p.add_argument("--motion-cues", default="0,8,16",
                   help="κ of the motion cue to run each decoder with (0: silhouettes only; "
                        "16: decode's default)")
    p.add_argument("--only", default=None, help="comma-separated clip file names")
    p.add_argument("--frames", type=int, default=None, help="first N frames of each clip")
    p.add_argument("--out", default=str(DEFAULT_OUT))
    p.add_argument("--cache", default=None,
                   help="local folder for the front end's scored tracks (re-runs skip the tracker)")
    p.add_argument("--reclassify", action="store_true",
                   help="with --cache: classify walking/standing again with today's code")
    p.add_argument("--models", default=None,
                   help="model folder (default: the default bank, as `hmmgait decode` uses)")
    args = p.parse_args(argv)
    if not args.clips or not Path(args.clips).is_dir():
        raise SystemExit("no clips: set $HMMGAIT_CLIPS or pass --clips DIR (a folder of videos)")
    clips = sorted(f for f in Path(args.clips).iterdir() if f.suffix.lower() in VIDEO_EXT)
    if args.only:
        want = set(args.only.split(","))
        clips = [c for c in clips if c.name in want]
    clips.sort(key=lambda c: c.stat().st_size)
    if not clips:
        raise SystemExit(f"{args.clips}: no videos ({', '.join(VIDEO_EXT)})")
    from hmmgait.run.inputs import load_models

    bank, features = load_models(args.models, None, progress=False)
    decoders = [d for d in args.decoders.split(",") if d]
    cues = [float(k) for k in args.motion_cues.split(",") if k]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, cams = [], {}
    for clip in clips:
        got, cam = run_clip(clip, decoders, cues, bank, features, frames=args.frames,
                            cache=args.cache, reclassify=args.reclassify)
        rows += got
        cams[clip.name] = cam
        _write(out, rows, cams, args)          # after every clip: a long run keeps its part
    print((out / "summary.md").read_text())


def _write(out: Path, rows, cams, args):
    with open(out / "tracks.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([_fmt(r[c]) for c in COLUMNS])
    summ = summarise(rows)
    (out / "tracks.json").write_text(json.dumps(
        {"cameras": cams, "frames": args.frames, "rows": rows, "summary": summ},
        indent=1, default=float))
    lines = ["# Real clips: decoded heading and cadence against each walker's motion", "",
             "`python experiments/real_clips.py " + " ".join(
                 a for a in sys.argv[1:]) + "`", "",
             "| clip | decoder | motion cue κ | tracks | walkers | heading MAE median (°) | pooled (°) | "
             "walkers ≤ 25° | view within one | cadence median (steps/s) | "
             "walkers 1.4–2.4 | standing tracks | steps while standing |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summ:
        lines.append("| " + " | ".join(_fmt(s[k]) for k in (
            "clip", "decoder", "motion_cue", "tracks", "walkers", "heading_mae_deg_median",
            "heading_mae_deg_pooled", "walkers_mae_le_25", "view_within_one_pooled",
            "cadence_median", "walkers_cadence_in_range", "standing_tracks",
            "standing_steps")) + " |")
    lines += ["", "Cameras assumed: " + "; ".join(
        f"{k}: elevation {v['elevation_deg']:g}°, HFOV {v['hfov_deg']:g}° ({v['how']})"
        for k, v in cams.items()), ""]
    for k, v in cams.items():
        for r in v.get("refused", ()):
            lines.append(f"- {k}: `{r['decoder']}` (κ {r['motion_cue']:g}) refused: {r['error']}")
    (out / "summary.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
