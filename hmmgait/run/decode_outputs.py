"""What ``hmmgait decode`` writes and prints from a
:class:`~hmmgait.run.decode_video.VideoDecode`: one decode CSV per person
(DESIGN.md's header + ``inferred``), the tracks table, the decode figure(s),
the overlay video and the summary lines."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hmmgait.errors import HmmgaitError
from hmmgait.run.decode_video import DecodeRequest, PersonRun, VideoDecode

__all__ = ["decode_csv_paths", "write_outputs", "summary_lines"]


def _frames_at(frames, numbers) -> dict:
    """{frame number: rgb} for the wanted frame numbers, in one pass."""
    from hmmgait.vision.frames import open_frames, read_image

    want = set(int(n) for n in numbers)
    got = {}
    if not want or frames is None:
        return got
    src = open_frames(frames, skip_bad_frames=True)
    files = getattr(src, "files", None)
    if files is not None:                     # a folder: read just the frames shown
        for n in want:
            try:
                got[n] = read_image(files[n - 1])
            except (ValueError, IndexError):
                pass
        return got
    for n, rgb, _ in src:
        if n in want and rgb is not None:
            got[n] = rgb
            if len(got) == len(want):
                break
    return got


def _shown_index(p: PersonRun) -> int:
    present = np.flatnonzero(~p.sequence.missing)
    return int(present[-1]) if present.size else p.decoding.n_frames - 1


def decode_csv_paths(result: VideoDecode, out) -> list[Path]:
    """Where each selected person's decode CSV goes: ``out`` itself for a
    single-person run, else the folder ``out``, ``track-<id>.csv`` each."""
    out = Path(out)
    people = result.people
    req = result.request or DecodeRequest()
    if req.people in (None, 1):
        return [out]
    return [out / (f"track-{p.track_id}.csv" if p.track_id is not None else "decode.csv")
            for p in people]


def write_outputs(result: VideoDecode, *, out=None, plot=None, tracks=None,
                  overlay=None, progress: bool = False) -> list[str]:
    """Write the decode CSV(s), the tracks table, the figure(s) and the overlay.

    Returns the paths written (for the summary line)."""
    from hmmgait.report.decode_csv import write_decode_csv

    req = result.request or DecodeRequest()
    written = []
    if out is not None:
        for p, path in zip(result.people, decode_csv_paths(result, out)):
            write_decode_csv(path, p.decoding, p.trajectory,
                             frame_numbers=p.sequence.frame_numbers, inferred=p.inferred)
            written.append(str(path))
    if tracks is not None:
        from hmmgait.report.tracks_csv import write_tracks_csv

        write_tracks_csv(tracks, [(p.track_id if p.track_id is not None else 1, p.sequence,
                                   p.decoding, p.inferred) for p in result.decoded])
        written.append(str(tracks))
    figures = []
    if plot is not None and result.people:
        figures.append((result.people[0], Path(plot)))
    if out is not None and (result.request or DecodeRequest()).people not in (None, 1):
        figures += [(p, Path(out) / f"track-{p.track_id}.png") for p in result.people]
    if figures:
        from hmmgait.report.decode_figure import plot_decode

        shown = {id(p): _shown_index(p) for p, _ in figures}
        frames = ({} if result.source is None and req.frames is None else
                  _frames_at(req.frames, [p.sequence.frame_numbers[shown[id(p)]]
                                          for p, _ in figures]))
        name = Path(req.frames or req.scores or "video")
        label = f"{name.parent.name}/{name.name}" if name.name == "frames" else name.name
        start = f", from label {req.init_label}" if req.init_label is not None else ""
        for p, path in figures:
            t = shown[id(p)]
            seq = p.sequence
            who = "" if p.track_id is None else f", track {p.track_id}"
            plot_decode(path, p.decoding, p.trajectory,
                        frame=frames.get(int(seq.frame_numbers[t])),
                        silhouette=None if seq.missing[t] else seq.image(t),
                        bbox=seq.bboxes[t] if seq.bboxes else None, frame_index=t,
                        title=f"{label}{who}: {p.decoding.decoder}{start}")
            written.append(str(path))
    if overlay is not None:
        from hmmgait.report.overlay import write_overlay
        from hmmgait.vision.frames import open_frames

        if req.frames is None:
            raise HmmgaitError("--overlay needs FRAMES (the video to draw on)")
        src = open_frames(req.frames, skip_bad_frames=True)
        write_overlay(overlay, src, result.decoded or result.people, progress=progress)
        written.append(str(overlay))
    return written


def summary_lines(result: VideoDecode, quiet: bool = False) -> list[str]:
    """What ``hmmgait decode`` prints: pose/view strings and missing frames
    (unless quiet), then one summary line per person."""
    lines = list(result.notes)
    for p in result.people:
        dec, seq = p.decoding, p.sequence
        who = "" if p.track_id is None else f"track {p.track_id}: "
        if not quiet:
            lines.append(who + "pose: " + "".join(str(int(v)) for v in dec.poses))
            lines.append(who + "view: " + "".join(str(int(v)) for v in dec.views))
            for t in np.flatnonzero(seq.missing):
                lines.append(f"{who}frame {int(seq.frame_numbers[t])}: missing "
                             f"({seq.reasons[t]})")
        evals = dec.binary_evaluations
        extra = []
        if p.standing.any():
            extra.append(f"{int(p.standing.sum())} standing")
        if p.inferred.any():
            extra.append(f"{int(p.inferred.sum())} inferred (gaps > {result.request.gap_s:g} s)"
                         if result.request else f"{int(p.inferred.sum())} inferred")
        rate = f", {seq.fps:.3g} fps measured" if seq.fps and seq.times_s is not None else ""
        lines.append(f"{who}{dec.n_frames} frames, {int(dec.missing.sum())} missing"
                     + "".join(f", {e}" for e in extra)
                     + f", {dec.pose_changes} pose changes, {p.heel_strikes} heel strikes, "
                     f"{evals.mean():.2f} binary SVM evaluations per frame "
                     f"({int(evals.sum())} in total), decoder {dec.decoder}{rate}")
    return lines
