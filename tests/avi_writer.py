"""A minimal MJPEG AVI writer for tests whose container metadata must lie.

OpenCV's VideoWriter always writes honest headers.  Real cameras and
editors write AVIs with empty ("dropped") index entries: the header then
announces a rate and a count that the decoded frames do not have (issue 19's
clip: 50 fps and 682 frames announced, 341 frames 40 ms apart).  This writer
lays out RIFF/AVI chunks by hand (avih, strh, strf, movi, idx1; the Microsoft
AVI RIFF reference) so a test can place real frames and empty chunks on a
nominal time base.
"""
from __future__ import annotations

import struct

import numpy as np


def _chunk(fcc: bytes, data: bytes) -> bytes:
    return fcc + struct.pack("<I", len(data)) + data + (b"\0" if len(data) % 2 else b"")


def _list(kind: bytes, data: bytes) -> bytes:
    return _chunk(b"LIST", kind + data)


def write_mjpeg_avi(path, frames, rate: int, slots=None, total: int | None = None):
    """Write ``frames`` (list of (H, W, 3) uint8 RGB) as an MJPEG AVI.

    ``rate`` : the header's frames per second (an integer).
    ``slots`` : one entry per tick of the nominal time base: an index into
        ``frames`` or None for an empty (dropped) chunk; default one frame a tick.
    ``total`` : the frame count written in the headers (default: the slots).
    """
    import cv2

    jpgs = [cv2.imencode(".jpg", cv2.cvtColor(np.asarray(f, np.uint8), cv2.COLOR_RGB2BGR))[1]
            .tobytes() for f in frames]
    slots = list(range(len(frames))) if slots is None else list(slots)
    h, w = frames[0].shape[:2]
    n = len(slots) if total is None else int(total)
    avih = struct.pack("<IIIIIIIIII16x", int(1e6 / rate), 0, 0, 0x10, n, 0, 1, 0, w, h)
    strh = b"vids" + b"MJPG" + struct.pack("<IHHIIIIIIiI4h", 0, 0, 0, 0, 1, int(rate), 0, n,
                                           0, -1, 0, 0, 0, w, h)
    strf = struct.pack("<IiiHH4sIiiII", 40, w, h, 1, 24, b"MJPG", w * h * 3, 0, 0, 0, 0)
    hdrl = _list(b"hdrl", _chunk(b"avih", avih)
                 + _list(b"strl", _chunk(b"strh", strh) + _chunk(b"strf", strf)))
    movi, idx, off = [], [], 4
    for s in slots:
        data = b"" if s is None else jpgs[s]
        c = _chunk(b"00dc", data)
        idx.append(b"00dc" + struct.pack("<III", 0x10 if data else 0, off, len(data)))
        movi.append(c)
        off += len(c)
    body = b"AVI " + hdrl + _list(b"movi", b"".join(movi)) + _chunk(b"idx1", b"".join(idx))
    with open(path, "wb") as fh:
        fh.write(b"RIFF" + struct.pack("<I", len(body)) + body)
    return path
