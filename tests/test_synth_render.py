"""Renderer geometry: pinhole size, perspective growth with camera height, RGB realism."""
import numpy as np
import pytest

from hmmgait.synth import camera as cam
from hmmgait.synth import paths
from hmmgait.synth.body import PART_NAMES, BodyShape
from hmmgait.synth.render import Renderer
from hmmgait.synth.walker import Subject, draw_subject, walk_path


def _shape(subj):
    return BodyShape.for_subject(subj.height, subj.thickness, subj.looseness, subj.foot_length)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_silhouette_height_matches_pinhole_projection(seed):
    subj = draw_subject(np.random.default_rng(seed))
    d = 15.0
    # a camera at mid-body height looking horizontally: no perspective tilt
    c = cam.hovering((0.0, 0.0), subj.height / 2, d, 1, target_height=subj.height / 2)
    m = walk_path(paths.straight(10.0, start=(-2.0, 0.0)), subj, 40, 30.0, start=2.0)
    r = Renderer(c, _shape(subj))
    f = c.K[1, 1]
    for t in range(0, 40, 3):
        mask = r.silhouette(m.joints[t], m.heading[t], 0)
        rows = np.flatnonzero(mask.any(1))
        h_px = rows[-1] - rows[0] + 1
        expected = f * subj.height / d                  # the subject's height at range d
        assert abs(h_px - expected) / expected < 0.05, (t, h_px, expected)


def test_head_to_foot_width_ratio_grows_with_camera_height():
    subj = Subject()
    m = walk_path(paths.straight(4.0, start=(-2.0, 0.0)), subj, 1, 30.0, start=2.0)
    head, foot = PART_NAMES.index("head"), PART_NAMES.index("r_foot")
    ratios, expected = {}, {}
    for h in (2.0, 40.0):
        c = cam.hovering((0.0, 0.0), h, 30.0, 1)
        r = Renderer(c, _shape(subj))
        hulls, depth = r.project_parts(m.joints[0], m.heading[0], 0)
        ratios[h] = np.ptp(hulls[head][:, 0]) / np.ptp(hulls[foot][:, 0])
        expected[h] = depth[foot] / depth[head]          # image width ∝ 1 / depth
    assert ratios[40.0] > ratios[2.0]
    # the growth is the pinhole depth ratio (≈ 2.5 % at d = 30 m), not noise
    growth = ratios[40.0] / ratios[2.0]
    np.testing.assert_allclose(growth, expected[40.0] / expected[2.0], rtol=0.01)
    assert growth > 1.015


def test_high_camera_shrinks_the_silhouette_vertically():
    subj = Subject()
    m = walk_path(paths.straight(4.0, start=(-2.0, 0.0)), subj, 1, 30.0, start=2.0)
    heights = []
    for h in (2.0, 40.0):
        c = cam.hovering((0.0, 0.0), h, 30.0, 1)
        mask = Renderer(c, _shape(subj)).silhouette(m.joints[0], m.heading[0], 0)
        rows = np.flatnonzero(mask.any(1))
        rng_m = np.hypot(30.0, h)
        heights.append((rows[-1] - rows[0] + 1) * rng_m / c.K[1, 1])   # metres at range
    # foreshortening: seen at elevation φ a body of height H and depth D along
    # the line of sight (here its width: it walks across the view) spans
    # H cos φ + D sin φ; from 2 m up (φ ≈ 4°) it spans ≈ H
    phi = np.arctan2(40.0, 30.0)
    depth = np.ptp(m.joints[0, :, 1]) + 2 * 0.08          # joints' spread + limb radii
    ratio = heights[1] / heights[0]
    assert np.cos(phi) - 0.03 < ratio < np.cos(phi) + depth / heights[0] * np.sin(phi)
    assert ratio < 0.75


def test_rgb_person_darker_than_grass_and_markers_bright():
    subj = Subject()
    p = paths.circle(5.0)
    m = walk_path(p, subj, 3, 30.0)
    c = cam.hovering((0.0, 0.0), 10.0, 30.0, 3)
    markers = p.point(np.arange(0, p.length, 2.6) + 1.3)
    r = Renderer(c, _shape(subj), seed=4, markers_xy=markers)
    img, mask = r.frame(m.joints[1], m.heading[1], 1)
    assert img.shape == (720, 1280, 3) and img.dtype == np.uint8
    lum = img @ np.array([0.299, 0.587, 0.114])
    ys, xs = np.nonzero(mask)
    person = lum[mask]
    ring = lum[max(ys.min() - 40, 0):ys.max() + 40, max(xs.min() - 40, 0):xs.max() + 40]
    grass = np.median(ring)
    assert np.median(person) < 0.5 * grass
    # a luminance threshold halfway separates person from grass (im2bw-like)
    thr = (np.median(person) + grass) / 2
    assert np.mean(person < thr) > 0.9
    assert np.mean(lum[~mask] < thr) < 0.01
    # the authors' fixed im2bw level (95/255) works too: grass stays above it
    # (their real frames: 1 % of the grass below 111), the person below it
    assert np.mean(lum[~mask] < 95.5) < 5e-4
    assert np.mean(person < 95.5) > 0.95
    # markers: far brighter than grass
    uv, _ = c.project(np.column_stack([markers, np.zeros(len(markers))]), 1)
    inside = [(int(v), int(u)) for u, v in uv if 0 <= u < 1280 and 0 <= v < 720]
    vals = [lum[v, u] for v, u in inside if not mask[v, u]]
    assert len(vals) >= 8 and np.median(vals) > grass + 60


def test_body_behind_camera_is_a_clear_error():
    subj = Subject()
    m = walk_path(paths.straight(4.0), subj, 1, 30.0)
    c = cam.hovering((0.0, -30.0), 1.0, 1.0, 1, azimuth_deg=90.0)   # looking away (−y)
    with pytest.raises(ValueError, match="behind the camera"):
        Renderer(c, _shape(subj)).silhouette(m.joints[0], m.heading[0], 0)


@pytest.mark.parametrize("name,height", [("s2", 10.0), ("s2", 40.0), ("s3", 10.0), ("s1", 2.0)])
def test_threshold_and_largest_blob_recover_the_ground_truth_mask(name, height):
    """The paper's segmentation (luminance threshold, largest blob) works on our frames."""
    import cv2
    from hmmgait.synth.scenarios import generate
    res = generate(name, height=height, seed=5, frames=3, progress=False)
    for t in range(3):
        img, gt = res.frames[t], res.masks[t]
        lum = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
        thr, _ = cv2.threshold(lum, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        dark = (lum < min(thr, 0.6 * np.median(lum))).astype(np.uint8)
        n, lab, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
        big = 1 + np.argmax(stats[1:, cv2.CC_STAT_AREA])
        seg = lab == big
        iou = np.sum(seg & gt) / np.sum(seg | gt)
        assert iou > 0.8, (name, height, t, iou)


def test_motion_blur_softens_the_person_but_not_the_mask():
    subj = Subject()
    m = walk_path(paths.straight(6.0, start=(-3.0, 0.0)), subj, 3, 30.0, start=3.0)
    c = cam.hovering((0.0, 0.0), 2.0, 5.0, 3)
    sharp = Renderer(c, _shape(subj), seed=1, noise_sigma=0)
    blur = Renderer(c, _shape(subj), seed=1, noise_sigma=0, motion_blur=True)
    a, ma = sharp.frame(m.joints[2], m.heading[2], 2)
    b, mb = blur.frame(m.joints[2], m.heading[2], 2, prev_joints=m.joints[1])
    np.testing.assert_array_equal(ma, mb)
    # blurred edges: less horizontal gradient energy on the person's outline
    # (image motion ≈ 10 px/frame to the right)
    import cv2
    k = np.ones((5, 5), np.uint8)
    band = (cv2.dilate(ma.astype(np.uint8), k) - cv2.erode(ma.astype(np.uint8), k)).astype(bool)

    def sharpness(img):
        gx = np.abs(np.diff(img.astype(float).mean(-1), axis=1))
        return gx[band[:, 1:]].sum()
    assert sharpness(b) < 0.7 * sharpness(a)
    assert not np.array_equal(a, b)


@pytest.mark.parametrize("height", [10.0, 40.0])
def test_legs_separate_at_double_support_and_pass_in_mid_swing(height):
    """Side view through the paper's UAV camera: at P1/P5 (double support) a
    row through the shins crosses two legs; at P3/P7 (legs passing) one."""
    subj = Subject()
    c = cam.hovering((0.0, 0.0), height, 30.0, 1)
    r = Renderer(c, _shape(subj))
    # the swing foot passes the stance foot at ≈ 75 % of its own cycle (end of
    # initial swing, Perry & Burnfield): ≈ 0.27 of a cycle after the other
    # foot's (furthest-ahead) heel strike
    for phase, n_legs in ((0.0, 2), (0.5, 2), (0.27, 1), (0.78, 1)):
        m = walk_path(paths.straight(6.0, start=(-3.0, 0.0)), subj, 1, 30.0, phase0=phase, start=3.0)
        mask = r.silhouette(m.joints[0], m.heading[0], 0)
        rows = np.flatnonzero(mask.any(1))
        row = mask[rows[-1] - int(0.15 * (rows[-1] - rows[0]))]   # ≈ shin height
        runs = np.count_nonzero(np.diff(row.astype(np.int8)) == 1)
        assert runs == n_legs, (height, phase, runs)


def test_front_foot_is_nearer_the_camera_at_p5_than_at_p1_walking_right():
    """DESIGN.md's left/right cue, the one the authors' classifiers read: walking
    right (V5) seen from the UAV, the walker shows the camera his right side;
    at P5 (right heel strike) the front foot is the right one, nearer the
    camera, so it ends lower in the image than the front (left) foot at P1."""
    from hmmgait.synth.groundtruth import labels_table
    subj = Subject()
    c = cam.hovering((0.0, 0.0), 10.0, 30.0, 1)
    r = Renderer(c, _shape(subj))
    bottoms, ankles = {}, {}
    for phase, pose in ((0.0, 1), (0.5, 5)):
        m = walk_path(paths.straight(6.0, start=(-3.0, 0.0)), subj, 1, 30.0, phase0=phase, start=3.0)
        lab = labels_table(m.phase, m.heading, m.position, c.positions[:1, :2])
        assert (lab["pose"][0], lab["view"][0]) == (pose, 5)
        mask = r.silhouette(m.joints[0], m.heading[0], 0)
        rows, cols = np.nonzero(mask)
        top, bottom = rows.min(), rows.max()
        feet = rows > bottom - 0.12 * (bottom - top)
        front = feet & (cols > np.percentile(cols[feet], 85))   # the leading foot: rightmost
        bottoms[pose] = rows[front].max()
        ankles[pose] = c.project(m.joints[0, [0, 1]], 0)[0][:, 1]   # image rows of (left, right) ankle
    # the projected leading ankle: left at P1, right at P5, lower at P5
    assert ankles[5][1] - ankles[1][0] > 1.0, ankles
    # and the rendered silhouette shows it (the feet are ≈ 0.14 m apart across
    # the walk: 2 px at this range)
    assert bottoms[5] > bottoms[1], bottoms
