"""A collection of videos decoded serially, in local processes and on Dask
(issue 23): wall times, identical outputs, and a killed run resumed.

Renders ``--videos`` short synthetic scenes (the test scenarios s1, s2 at
10–40 m, s3, toward, away, crowd; ``--frames`` frames each, seeds varied) to
MP4 (1280×720, mp4v, 30 fps), then runs ``hmmgait decode DIR --out OUT``
(the default bank and decoder, the people front end, every person) as a
separate process four times:

* ``serial``: ``--workers 1``;
* ``workers2``: ``--workers 2`` (local processes);
* ``dask``: ``--dask local --workers 2`` (a LocalCluster);
* ``resumed``: ``--workers 2``, killed (SIGKILL to its process group: the
  driver and its workers) once ``--kill-after`` videos are done, then run
  again: the second run must decode exactly the videos the first left
  undone.

and compares the SHA-256 of every per-video output (``summary.*`` left out:
they hold timings) with the serial run's.  Prints one JSON record (and
writes it to ``--json``).

    nice -n 10 python3 experiments/collection_runs.py --work /tmp/coll \\
        --json /work/notes/s4/collect/collection_runs.json
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parent.parent

#: (scenario, height m or None) cycled over the videos
#: (s2 at 40 m is left out: the people front end finds no walker that small
#: in 45 frames; the run then reports the video failed, alone)
SCENES = (("s1", None), ("s2", 10.0), ("s2", 20.0), ("s2", 30.0), ("s2", 25.0), ("s3", None),
          ("toward", None), ("away", None), ("crowd", None), ("humaneva", None))


def render(folder: Path, n_videos: int, frames: int) -> list[Path]:
    """``n_videos`` MP4s of the scenes above (skipped when already there)."""
    import cv2

    from hmmgait.synth.scenarios import generate
    from hmmgait.vision.frames import open_frames

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for k in range(n_videos):
        name, height = SCENES[k % len(SCENES)]
        seed = k // len(SCENES)
        tag = f"{k:02d}-{name}" + (f"-h{int(height)}" if height else "") + f"-seed{seed}"
        mp4 = folder / f"{tag}.mp4"
        out.append(mp4)
        if mp4.is_file():
            continue
        synth = folder / ".synth" / tag
        generate(name, height=height, seed=seed, frames=frames, out=synth, progress=False)
        src = open_frames(synth)
        tmp = mp4.with_name(f".{mp4.name}.tmp.mp4")
        vw = None
        for _, rgb, _ in src:
            if vw is None:
                h, w = rgb.shape[:2]
                vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (w, h))
            vw.write(rgb[..., ::-1].copy())
        vw.release()
        os.replace(tmp, mp4)
    return out


def digests(out: Path) -> dict:
    """SHA-256 of every per-video output (summary.* and the state folder left out)."""
    return {p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.glob("*/*")) if not p.parent.name.startswith(".")}


def command(videos: Path, out: Path, extra) -> list[str]:
    return [sys.executable, "-m", "hmmgait", "decode", str(videos), "--out", str(out),
            "--quiet", *extra]


def env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def timed_run(videos: Path, out: Path, extra) -> dict:
    t0 = time.perf_counter()
    p = subprocess.run(command(videos, out, extra), env=env(), capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0 and not (out / "summary.json").is_file():
        raise RuntimeError(f"{' '.join(extra)}: exit {p.returncode}\n{p.stderr[-2000:]}")
    summary = json.loads((out / "summary.json").read_text())["rows"]
    return {"args": extra, "wall_s": round(wall, 2), "exit": p.returncode,
            "stdout": p.stdout.strip() or p.stderr.strip().splitlines()[-1],
            "failed": sorted(r["video"] for r in summary if r["status"].startswith("failed")),
            "statuses": sorted({r["status"] for r in summary}),
            "rows": len(summary), "videos": len({r["video"] for r in summary}),
            "task_seconds_sum": round(sum(r["seconds"] or 0 for r in
                                          {r["video"]: r for r in summary}.values()), 2)}


def killed_and_resumed(videos: Path, out: Path, n_videos: int, kill_after: int) -> dict:
    extra = ["--workers", "2"]
    t0 = time.perf_counter()
    p = subprocess.Popen(command(videos, out, extra), env=env(), stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
    while len(list(out.glob("*/result.json"))) < kill_after:
        if p.poll() is not None:
            raise RuntimeError(f"the run to be killed ended first (exit {p.returncode})")
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGKILL)                    # the driver and its workers
    p.wait()
    killed_at = time.perf_counter() - t0
    time.sleep(1.0)
    done = sorted(q.parent.name for q in out.glob("*/result.json"))
    second = timed_run(videos, out, extra)
    rows = json.loads((out / "summary.json").read_text())["rows"]
    status = {r["video"]: r["status"] for r in rows}
    decoded = sorted(v for v, s in status.items() if s == "decoded")
    cached = sorted(v for v, s in status.items() if s == "cached")
    return {"killed_after_s": round(killed_at, 2), "done_when_killed": len(done),
            "second_run": second, "second_run_decoded": len(decoded),
            "second_run_cached": len(cached),
            "cached_are_the_ones_done": cached == done,
            "decoded_are_the_missing_ones": len(decoded) + len(done) == n_videos
            and not set(decoded) & set(done)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/hmmgait-collection-runs"))
    ap.add_argument("--videos", type=int, default=20)
    ap.add_argument("--frames", type=int, default=45)
    ap.add_argument("--kill-after", type=int, default=6)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    work = args.work
    t0 = time.perf_counter()
    paths = render(work / "videos", args.videos, args.frames)
    record = {"videos": len(paths), "frames_each": args.frames, "size": "1280x720 mp4v 30 fps",
              "render_s": round(time.perf_counter() - t0, 1),
              "command": "hmmgait decode VIDEOS --out OUT --quiet (default bank, default "
                         "decoder, people front end, every person)",
              "cpus": os.cpu_count(), "load_avg_1min_at_start": os.getloadavg()[0]}
    runs = {}
    for name, extra in (("serial", ["--workers", "1"]), ("workers2", ["--workers", "2"]),
                        ("dask_local", ["--dask", "local", "--workers", "2"])):
        out = work / name
        if out.exists():
            import shutil
            shutil.rmtree(out)
        runs[name] = timed_run(work / "videos", out, extra)
        runs[name]["load_avg_1min_after"] = os.getloadavg()[0]
    ref = digests(work / "serial")
    for name in ("workers2", "dask_local"):
        runs[name]["outputs_identical_to_serial"] = digests(work / name) == ref
    out = work / "resumed"
    if out.exists():
        import shutil
        shutil.rmtree(out)
    resumed = killed_and_resumed(work / "videos", out, len(paths), args.kill_after)
    resumed["outputs_identical_to_serial"] = digests(out) == ref
    record.update(runs=runs, resumed=resumed, outputs_compared=len(ref),
                  csv_outputs=sum(k.endswith(".csv") for k in ref))
    text = json.dumps(record, indent=1)
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
