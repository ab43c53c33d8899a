"""Image points → bearings and ground positions (DESIGN.md, Conventions).

A decoder's view is a *line-of-sight* heading ψ: measured from axes whose
y is the ground direction ℓ from the camera to the walker.  To draw a path
in one fixed ground frame the integrator adds the walker's **bearing** β,
the angle (counter-clockwise seen from above, degrees) from the frame's
reference direction to ℓ: ground heading = ψ + β.

* A camera given by its elevation and height (``--camera-elevation``,
  ``--camera-height``, ``--hfov``) has the ground frame
  x = image right, y = the optical axis on the ground, origin on the ground
  below the camera; β = 0 on the optical axis, negative on the image's
  right.  An image point on the ground maps to metres.
* A synth ``camera.json`` (K, position/rotation per frame) gives the world
  frame itself: β = azimuth(ℓ) − 90°, so ψ + β is the world heading, and
  the ground positions are the world's (also for a moving camera).
* Nothing known: the intrinsics of a 60° horizontal field of view
  (:func:`hmmgait.vision.perspective.default_intrinsics`) and a level
  camera give β from the image column alone; no metres.

Pixels are (x right, y down); a bearing needs only the point's column when
the elevation is unknown.  The walker's image point is its foot point (the
silhouette's bottom centre) — on the ground, where the ray is cast.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DEFAULT_HFOV_DEG", "GroundCamera", "GroundTrack", "foot_points", "ground_track"]

#: Horizontal field of view assumed for a video without calibration (DESIGN.md).
DEFAULT_HFOV_DEG = 60.0


def _level_rotation(elevation_deg: float) -> np.ndarray:
    """World → camera rotation of a zero-roll camera looking along +y, pitched
    ``elevation_deg`` below the horizon (rows: camera x right, y down, z forward)."""
    e = np.radians(float(elevation_deg))
    return np.array([[1.0, 0.0, 0.0],
                     [0.0, -np.sin(e), -np.cos(e)],
                     [0.0, np.cos(e), -np.sin(e)]])


@dataclass(frozen=True)
class GroundCamera:
    """A pinhole camera over the ground plane z = 0.

    Attributes
    ----------
    K : (3, 3) intrinsics (pixels).
    rotations : (F, 3, 3) world → camera rotation per frame (F = 1: fixed).
    positions : (F, 3) camera centre (m) per frame, or None when the height
        is unknown (bearings only, no metres).
    frame : "camera" (x image right, y optical axis, origin below the camera)
        or "world" (a synth camera.json's world frame).
    """

    K: np.ndarray
    rotations: np.ndarray
    positions: np.ndarray | None = None
    frame: str = "camera"

    # ------------------------------------------------------------ builders
    @classmethod
    def from_view(cls, width: int, height: int, *, hfov_deg: float | None = None,
                  elevation_deg: float | None = None,
                  height_m: float | None = None) -> "GroundCamera":
        """A user's camera: image size (pixels), horizontal field of view
        (default 60°), elevation of the optical axis below the horizon
        (degrees; unknown → level) and height above the ground (m; unknown →
        no metres).  A height needs an elevation > 0 (a level camera never
        sees the ground it stands over at a finite distance on its axis)."""
        from hmmgait.vision.perspective import default_intrinsics

        hfov = DEFAULT_HFOV_DEG if hfov_deg is None else float(hfov_deg)
        if not (np.isfinite(hfov) and 0.0 < hfov < 179.0):
            raise ValueError(f"--hfov must be in (0, 179) degrees, got {hfov_deg!r}")
        if int(width) < 1 or int(height) < 1:
            raise ValueError(f"image size must be positive, got {width}×{height}")
        e = 0.0 if elevation_deg is None else float(elevation_deg)
        if not (np.isfinite(e) and -89.0 < e < 90.0):
            raise ValueError(f"--camera-elevation must be in (−89, 90) degrees, got "
                             f"{elevation_deg!r}")
        pos = None
        if height_m is not None:
            h = float(height_m)
            if not (np.isfinite(h) and h > 0):
                raise ValueError(f"--camera-height must be a positive number of metres, got "
                                 f"{height_m!r}")
            if elevation_deg is None or e <= 0:
                raise ValueError("--camera-height needs --camera-elevation > 0 (the angle of "
                                 "the optical axis below the horizon)")
            pos = np.array([[0.0, 0.0, h]])
        K = default_intrinsics(int(width), int(height), hfov)
        return cls(K=K, rotations=_level_rotation(e)[None], positions=pos, frame="camera")

    @classmethod
    def from_camera_json(cls, d: dict) -> "GroundCamera":
        """A synth folder's ``camera.json`` (or a SynthResult's camera dict):
        K with one ``position``/``rotation`` or per-frame ``positions``/``rotations``."""
        try:
            K = np.asarray(d["K"], float)
            if "rotations" in d:
                R, C = np.asarray(d["rotations"], float), np.asarray(d["positions"], float)
            else:
                R, C = np.asarray(d["rotation"], float)[None], np.asarray(d["position"], float)[None]
        except KeyError as exc:
            raise ValueError(f"camera.json has no {exc.args[0]!r} (expected K and "
                             "position/rotation or positions/rotations)") from None
        if K.shape != (3, 3) or R.ndim != 3 or R.shape[1:] != (3, 3) or C.shape != (R.shape[0], 3):
            raise ValueError(f"camera.json: K must be 3×3, rotations (F, 3, 3) and positions "
                             f"(F, 3), got {K.shape}, {R.shape}, {C.shape}")
        return cls(K=K, rotations=R, positions=C, frame="world")

    # ------------------------------------------------------------ geometry
    @property
    def metric(self) -> bool:
        """Whether image points map to ground positions in metres."""
        return self.positions is not None

    def _index(self, n: int, frames) -> np.ndarray:
        F = self.rotations.shape[0]
        if frames is None:
            if F == 1 or n == F:
                return np.zeros(n, np.int64) if F == 1 else np.arange(n)
            raise ValueError(f"the camera has {F} poses and {n} points: pass the 0-based "
                             "frame of each point")
        f = np.asarray(frames, np.int64).reshape(-1)
        if f.shape != (n,):
            raise ValueError(f"frames must have one entry per point ({n}), got {f.shape}")
        return np.zeros(n, np.int64) if F == 1 else np.clip(f, 0, F - 1)

    def rays(self, uv, frames=None) -> np.ndarray:
        """(N, 3) world directions of the rays through pixels ``uv`` (N, 2);
        ``frames`` (N,) 0-based frame of each point (a moving camera)."""
        p = np.asarray(uv, float).reshape(-1, 2)
        idx = self._index(p.shape[0], frames)
        d = np.linalg.solve(self.K, np.c_[p, np.ones(len(p))].T).T        # camera coordinates
        return np.einsum("nij,ni->nj", self.rotations[idx], d)             # Rᵀ d

    def bearing_deg(self, uv, frames=None) -> np.ndarray:
        """(N,) bearing β (degrees, counter-clockwise from above, in (−180, 180])
        of the ground direction of each pixel's ray: ground heading = ψ + β."""
        r = self.rays(uv, frames)
        b = np.degrees(np.arctan2(r[:, 1], r[:, 0])) - 90.0
        return np.mod(b + 180.0, 360.0) - 180.0

    def ground_xy(self, uv, frames=None) -> np.ndarray:
        """(N, 2) ground positions (m) of pixels ``uv`` (N, 2); NaN for rays
        at or above the horizon, and everywhere when the height is unknown."""
        p = np.asarray(uv, float).reshape(-1, 2)
        out = np.full((p.shape[0], 2), np.nan)
        if not self.metric:
            return out
        r = self.rays(p, frames)
        C = self.positions[self._index(p.shape[0], frames)]
        down = r[:, 2] < -1e-12
        t = np.where(down, -C[:, 2] / np.where(down, r[:, 2], -1.0), np.nan)
        out[down] = C[down, :2] + t[down, None] * r[down, :2]
        return out


def foot_points(bboxes, homography=None) -> np.ndarray:
    """(T, 2) bottom centres (pixels) of the person's boxes (x, y, w, h) — the
    foot point of a single-person run — NaN where a box is None.

    ``homography`` (3, 3): the perspective correction the boxes were found
    after (original → corrected); the points are mapped back to the
    original image, where the camera model holds."""
    T = len(bboxes)
    out = np.full((T, 2), np.nan)
    for t, b in enumerate(bboxes):
        if b is not None:
            x, y, w, h = (float(v) for v in b)
            out[t] = (x + w / 2.0, y + h)
    if homography is not None:
        from hmmgait.vision.perspective import apply_homography
        ok = np.all(np.isfinite(out), axis=1)
        if ok.any():
            out[ok] = apply_homography(np.linalg.inv(np.asarray(homography, float)), out[ok])
    return out


@dataclass(frozen=True)
class GroundTrack:
    """Where a person is, frame by frame, for the integrator.

    bearing_deg : (T,) float — bearing β of every row (interpolated across
        rows with no foot point; 0 where none has one: today's behaviour).
    ground_xy : (T, 2) float or None — ground positions (m), NaN where
        unseen; None when the camera is not metric.
    frame : the ground frame ("camera" / "world").
    """

    bearing_deg: np.ndarray
    ground_xy: np.ndarray | None = None
    frame: str = "camera"

    @property
    def unit(self) -> str:
        return "m" if self.ground_xy is not None and np.isfinite(self.ground_xy).any() else "step"


def _fill(values: np.ndarray) -> np.ndarray:
    """Interpolate NaNs in a (T,) angle series (unwrapped), holding the ends."""
    v = np.asarray(values, float)
    ok = np.isfinite(v)
    if not ok.any():
        return np.zeros_like(v)
    idx = np.flatnonzero(ok)
    un = np.degrees(np.unwrap(np.radians(v[idx])))
    return np.interp(np.arange(v.size), idx, un)


def ground_track(camera: GroundCamera | None, foot_xy, frames=None) -> GroundTrack:
    """Bearings (and ground positions when the camera is metric) of a
    person's foot points ``foot_xy`` (T, 2) pixels, NaN where unseen;
    ``frames`` (T,) 0-based frame of each row for a moving camera.  No camera
    or no point: bearing 0 on every row (the line-of-sight path of old)."""
    p = np.asarray(foot_xy, float).reshape(-1, 2)
    T = p.shape[0]
    if camera is None:
        return GroundTrack(np.zeros(T))
    ok = np.all(np.isfinite(p), axis=1)
    b = np.full(T, np.nan)
    xy = np.full((T, 2), np.nan) if camera.metric else None
    if ok.any():
        f = None if frames is None else np.asarray(frames, np.int64)[ok]
        if frames is None and camera.rotations.shape[0] > 1:
            f = np.flatnonzero(ok)
        b[ok] = camera.bearing_deg(p[ok], f)
        if xy is not None:
            xy[ok] = camera.ground_xy(p[ok], f)
    return GroundTrack(_fill(b), xy, camera.frame)
