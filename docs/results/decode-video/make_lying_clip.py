"""The lying-header clip of docs/results/decode-video/README.md: s2 (h = 10 m,
seed 0, first 300 frames, 30 fps) written as an MJPEG AVI whose header says
60 fps and 600 frames (every second index entry an empty chunk, as issue
19's clip), and an honest 30 fps copy.

    hmmgait synth --scenario s2 --height 10 --seed 0 --frames 300 --out s2
    python docs/results/decode-video/make_lying_clip.py s2 .
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests"))

from avi_writer import write_mjpeg_avi          # noqa: E402
from hmmgait.vision.frames import open_frames   # noqa: E402

src, out = Path(sys.argv[1]), Path(sys.argv[2])
frames = [rgb for _, rgb, _ in open_frames(src)]
slots = [k for i in range(len(frames)) for k in (i, None)]
write_mjpeg_avi(out / "lie.avi", frames, rate=60, slots=slots)
write_mjpeg_avi(out / "honest.avi", frames, rate=30)
print(f"{len(frames)} frames → {out / 'lie.avi'} (60 fps / {len(slots)} announced), "
      f"{out / 'honest.avi'} (30 fps)")
