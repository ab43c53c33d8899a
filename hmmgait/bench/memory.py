"""Peak memory of whole commands, each run as a child process:

* ``long_video.frames_N.peak_mb``: ``hmmgait decode FOLDER --decoder
  hmm-smooth`` with the default bank on a looped folder of N frames
  (symbolic links to a few hundred synthetic JPEGs), N = 1 000 and
  100 000 (the latter at 320×180 to keep the run under an hour on 2 cores;
  memory per frame does not depend on the resolution once scored);
* ``demo_quick.peak_mb``: ``hmmgait demo --quick``.

The figure is the peak of the summed resident set of the command and its
worker processes (polled every 0.2 s).  ``--quick`` skips the runs (they
take minutes) and reports the keys as null with a reason.
"""
from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time


def tree_rss_kb(pid: int) -> int:
    """Summed VmRSS (kB) of ``pid`` and its descendants (Linux /proc)."""
    total, stack = 0, [pid]
    while stack:
        p = stack.pop()
        try:
            with open(f"/proc/{p}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1])
            for t in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{t}/children") as f:
                    stack += [int(c) for c in f.read().split()]
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            pass
    return total


def peak_mb(cmd, env=None) -> tuple[float, float, int]:
    """(peak MB of the process tree, wall seconds, exit code) of ``cmd``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, tree_rss_kb(proc.pid))
        time.sleep(0.2)
    proc.wait()
    return peak / 1024.0, time.perf_counter() - t0, proc.returncode


def _looped(folder: Path, frames, n: int) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(n):
        os.symlink(frames[k % len(frames)], folder / f"frame{k + 1:06d}.jpg")
    return folder


def run(quick: bool = False) -> dict:
    keys = ["long_video.frames_1000.peak_mb", "long_video.frames_100000.peak_mb",
            "demo_quick.peak_mb"]
    if quick:
        out = {k: None for k in keys}
        out["memory.reason"] = "not run with --quick (each run takes minutes)"
        return out
    import cv2

    from hmmgait.bench._timing import synthetic_jpegs
    from hmmgait.run.workflow import default_bank, default_cache_dir, code_fingerprint

    default_bank(progress=False, log=lambda *a: None)       # trained once, cached
    models = default_cache_dir() / f"bank-hog-seed0-{code_fingerprint()}"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parents[2])]
                                        + [p for p in [env.get("PYTHONPATH")] if p])
    py = [sys.executable, "-m", "hmmgait"]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        big = synthetic_jpegs(tmp / "720p", 200)
        small = []
        (tmp / "180p").mkdir()
        for p in big:
            q = tmp / "180p" / p.name
            cv2.imwrite(str(q), cv2.resize(cv2.imread(str(p)), (320, 180),
                                           interpolation=cv2.INTER_AREA))
            small.append(q)
        for n, frames, tag in ((1000, big, "1280x720"), (100000, small, "320x180")):
            folder = _looped(tmp / f"loop{n}", frames, n)
            mb, sec, rc = peak_mb(py + ["decode", str(folder), "--models", str(models),
                                        "--decoder", "hmm-smooth", "--quiet", "--workers", "2"],
                                  env)
            out[f"long_video.frames_{n}.peak_mb"] = mb if rc == 0 else None
            out[f"long_video.frames_{n}.seconds"] = sec
            out[f"long_video.frames_{n}.resolution"] = tag
        mb, sec, rc = peak_mb(py + ["demo", "--quick", "--no-progress", "--out",
                                    str(tmp / "demo")], env)
        out["demo_quick.peak_mb"] = mb if rc == 0 else None
        out["demo_quick.seconds"] = sec
    return out
