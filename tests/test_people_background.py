"""Background models: colour (not luminance) difference, shadows, stabilisation."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from hmmgait.vision.background import (BackgroundModel, BackgroundParams, corner_motion,
                                       frame_homography, median_stack, shadow_mask)


def _floor(rng, shape=(120, 200), colour=(200, 198, 192), grain=2.0):
    img = np.asarray(colour, float) + rng.normal(0, grain, shape + (1,))
    return np.clip(img, 0, 255).astype(np.uint8)


def _clip(rng, n, person_colour, floor_colour=(200, 198, 192), grain=2.0, shadow=None):
    """Frames of a 20×60 px person walking right across a floor; returns frames, masks."""
    base = _floor(rng, colour=floor_colour, grain=grain)
    frames, masks = [], []
    for t in range(n):
        f = base.copy()
        noise = rng.normal(0, 1.0, f.shape)
        x = 10 + 6 * t
        m = np.zeros(f.shape[:2], bool)
        m[40:100, x:x + 20] = True
        if shadow is not None:
            s = np.zeros_like(m)
            s[92:104, x + 20:x + 50] = True         # cast to the right of the feet
            f[s] = (f[s] * shadow).astype(np.uint8)
        f[m] = person_colour
        frames.append(np.clip(f + noise, 0, 255).astype(np.uint8))
        masks.append(m)
    return frames, masks


def _model(frames, mode="median"):
    bm = BackgroundModel(mode, fps=30.0, params=BackgroundParams(scale=1.0, warmup_s=1.0,
                                                                  n_keyframes=9))
    assert bm.warm_up(iter(frames), len(frames)) == mode
    return bm


def test_median_stack_is_the_median():
    rng = np.random.default_rng(0)
    for n in (1, 3, 5, 7, 9):
        a = [rng.integers(0, 256, (7, 5, 3), dtype=np.uint8) for _ in range(n)]
        np.testing.assert_array_equal(median_stack(a), np.median(np.stack(a), 0).astype(np.uint8))


def test_light_clothing_on_light_floor_is_foreground():
    rng = np.random.default_rng(1)
    # 20 grey levels above the floor: a luminance threshold for dark people sees nothing
    frames, masks = _clip(rng, 30, (224, 222, 218))
    bm = _model(frames)
    for t in (5, 15, 25):
        fg = bm.foreground(frames[t])
        assert fg[masks[t]].mean() > 0.95
        assert fg[~masks[t]].mean() < 0.01


def test_colour_not_luminance():
    rng = np.random.default_rng(2)
    grey = (150, 150, 150)
    person = (196, 132, 120)          # rgb2gray ≈ 150: the same luminance as the floor
    lum = 0.2989 * person[0] + 0.587 * person[1] + 0.114 * person[2]
    assert abs(lum - 150) < 2
    frames, masks = _clip(rng, 30, person, floor_colour=grey)
    bm = _model(frames)
    fg = bm.foreground(frames[12])
    assert fg[masks[12]].mean() > 0.95


@pytest.mark.parametrize("grain", [1.0, 8.0])           # flat floor, textured asphalt
def test_shadow_is_not_the_person(grain):
    rng = np.random.default_rng(3)
    frames, masks = _clip(rng, 30, (40, 42, 60), floor_colour=(110, 110, 112), grain=grain,
                          shadow=0.55)
    bm = _model(frames)
    t = 14
    fg = bm.foreground(frames[t])
    x = 10 + 6 * t
    shadow = np.zeros_like(masks[t])
    shadow[92:104, x + 20:x + 50] = True
    shadow &= ~masks[t]
    assert fg[masks[t]].mean() > 0.9
    assert fg[shadow].mean() < 0.1
    # and without the shadow test the same pixels would have been foreground
    small = bm._cur_small
    d = np.abs(small.astype(int) - bm._bg_small.astype(int)).max(-1)
    assert (d[shadow] > bm._thr).mean() > 0.9


def test_shadow_mask_keeps_a_dark_person_of_the_grounds_colour():
    # a darker pixel whose colour is the ground's, but with none of its texture, is not a shadow
    rng = np.random.default_rng(4)
    bg = _floor(rng, (40, 40), (110, 110, 112), grain=10.0)
    img = bg.copy()
    img[10:30, 10:30] = 55                       # flat, half as bright, same grey
    cand = np.zeros((40, 40), bool)
    cand[10:30, 10:30] = True
    s = shadow_mask(img, bg, cand)
    assert s[13:27, 13:27].mean() < 0.1
    img2 = (bg * 0.55).astype(np.uint8)           # a real shadow: texture shows through
    s2 = shadow_mask(img2, bg, cand)
    assert s2[13:27, 13:27].mean() > 0.9


def _texture(rng, shape=(240, 320)):
    t = cv2.GaussianBlur(rng.normal(128, 40, shape).astype(np.float32), (0, 0), 1.5)
    return np.clip(t, 0, 255).astype(np.uint8)


def test_frame_homography_recovers_a_known_homography():
    rng = np.random.default_rng(5)
    big = _texture(rng, (400, 500))
    a = big[80:320, 90:410].copy()
    H = np.array([[1.01, 0.004, 3.2], [-0.003, 0.995, -2.1], [1e-5, -2e-5, 1.0]])
    # b(x) = a(H^-1 x): points of a move by H
    b = cv2.warpPerspective(a, H, (320, 240), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    est, inl = frame_homography(a, b, seed=0)
    assert inl > 50
    assert corner_motion(np.linalg.inv(H) @ est, (320, 240)) < 0.3
    # repeatable for a seed
    est2, _ = frame_homography(a, b, seed=0)
    np.testing.assert_array_equal(est, est2)


def test_stabilised_background_follows_a_moving_camera():
    rng = np.random.default_rng(6)
    world = cv2.cvtColor(_texture(rng, (400, 600)), cv2.COLOR_GRAY2RGB)
    frames, masks = [], []
    for t in range(40):
        ox, oy = 100 + 2 * t, 60 + int(round(3 * np.sin(t / 3)))   # drift and shake
        f = world[oy:oy + 240, ox:ox + 320].copy()
        m = np.zeros((240, 320), bool)
        m[100:160, 20 + 5 * t:40 + 5 * t] = True
        f[m] = (200, 40, 40)
        frames.append(f)
        masks.append(m)
    bm = BackgroundModel("auto", fps=30.0, params=BackgroundParams(scale=1.0,
                                                                    stabilised_span_s=0.5))
    assert bm.warm_up(iter(frames), len(frames)) == "stabilised"
    assert bm.motion_px > 10
    for t in range(30):
        fg = bm.foreground(frames[t])
        bm.update(frames[t], [])
    inner = np.zeros_like(fg)
    inner[10:-10, 10:-10] = True
    assert fg[masks[29]].mean() > 0.9
    assert fg[inner & ~masks[29]].mean() < 0.02
    # the same frames seen as a fixed camera: the moving texture differs everywhere
    # (the adaptive threshold then rises above the person's contrast)
    bm2 = BackgroundModel("median", fps=30.0, params=BackgroundParams(scale=1.0, warmup_s=1.0))
    bm2.warm_up(iter(frames), len(frames))
    for t in range(30):
        bm2.foreground(frames[t])
    assert bm2._thr > 1.8 * bm._thr


def test_a_still_camera_is_seen_still():
    rng = np.random.default_rng(7)
    frames, _ = _clip(rng, 40, (30, 30, 30), grain=8.0)
    bm = BackgroundModel("auto", fps=30.0, params=BackgroundParams(scale=1.0, warmup_s=1.0))
    assert bm.warm_up(iter(frames), len(frames)) == "median"
    assert bm.motion_px < 1.0


def test_bad_mode_is_refused():
    with pytest.raises(ValueError, match="background must be one of"):
        BackgroundModel("magic")


def _drifting_clip(n=61, size=(320, 240), noise=2.0, seed=8):
    """Frames of a textured plane seen by a camera that drifts a fraction of a pixel
    a frame and turns slowly; (frames, H_t) with H_t mapping the plane onto frame t."""
    rng = np.random.default_rng(seed)
    world = cv2.cvtColor(_texture(rng, (480, 640)), cv2.COLOR_GRAY2RGB)
    frames, Hs = [], []
    for t in range(n):
        a = np.deg2rad(0.02 * t)
        H = np.array([[np.cos(a), -np.sin(a), -120 - 0.43 * t],
                      [np.sin(a), np.cos(a), -100 - 0.21 * t + 1.5 * np.sin(t / 4)],
                      [1e-6 * t, 0.0, 1.0]])
        f = cv2.warpPerspective(world, H, size, flags=cv2.INTER_LINEAR).astype(float)
        f += rng.normal(0, noise, f.shape)
        frames.append(np.clip(f, 0, 255).astype(np.uint8))
        Hs.append(H)
    return frames, Hs


@pytest.mark.parametrize("rounds, ok", [(2, True), (0, False)])
def test_warm_up_keyframes_are_registered_to_the_first(monkeypatch, rounds, ok):
    # every keyframe's homography to the first frame within half a pixel of the
    # true one (the chain of frame-to-frame estimates alone drifts further; the
    # second case shows the test can fail)
    frames, Hs = _drifting_clip()
    orig = BackgroundModel._register_keys
    monkeypatch.setattr(BackgroundModel, "_register_keys",
                        lambda self, keys: orig(self, keys, rounds=rounds))
    p = BackgroundParams(scale=0.5, stabilised_span_s=2.0)
    bm = BackgroundModel("stabilised", fps=30.0, params=p)
    bm.warm_up(iter(frames), len(frames))
    idx = np.linspace(0, 59, p.stabilised_keyframes).round().astype(int)
    assert len(bm.keys) == len(idx)
    errs = [corner_motion(np.linalg.inv(Hs[0] @ np.linalg.inv(Hs[t])) @ k["G"], (320, 240))
            for t, k in zip(idx, bm.keys)]
    assert (max(errs) < 0.5) == ok, errs


def _old_chain(frames, n_stab, scale, seed=0):
    """The warm-up's frame → first-frame homographies as the warm-up chained them
    before it deferred them (kept as the reference): frame by frame as read."""
    from hmmgait.vision.background import _scale_h

    G, prev = [np.eye(3)], None
    for i, rgb in enumerate(frames[:n_stab]):
        if rgb is None:
            if i > 0:
                G.append(G[-1])
            continue
        small = cv2.resize(rgb, (int(round(rgb.shape[1] * scale)), int(round(rgb.shape[0] * scale))),
                           interpolation=cv2.INTER_AREA)
        grey = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY)
        if i > 0:
            H = np.eye(3)
            if prev is not None:
                H, _ = frame_homography(prev, grey, seed=seed)
            G.append(G[-1] @ np.linalg.inv(_scale_h(H, 1.0 / scale)))
        prev = grey
    return G


def test_deferred_warm_up_chain_is_the_chain_read_frame_by_frame(monkeypatch):
    # unreadable frames inside the span too; registration off so that the warm-up's
    # predictions are the chain itself
    frames, _ = _drifting_clip(n=31)
    frames[7] = None
    frames[8] = None
    monkeypatch.setattr(BackgroundModel, "_register_keys", lambda self, keys: keys)
    p = BackgroundParams(scale=0.5, stabilised_span_s=1.0, stabilised_keyframes=5)
    bm = BackgroundModel("auto", fps=30.0, params=p)
    assert bm.warm_up(iter(frames), len(frames)) == "stabilised"
    ref = _old_chain(frames, 30, 0.5)
    assert len(bm._warm_H) == len(ref) == 30
    for a, b in zip(bm._warm_H, ref):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    for k in bm.keys:
        np.testing.assert_array_equal(k["G"], ref[k["index"]])


def test_a_still_camera_warm_up_estimates_only_the_motion_test(monkeypatch):
    import hmmgait.vision.background as bgm

    calls = []
    orig = bgm.frame_homography
    monkeypatch.setattr(bgm, "frame_homography", lambda *a, **k: calls.append(1) or orig(*a, **k))
    rng = np.random.default_rng(7)
    frames, _ = _clip(rng, 40, (30, 30, 30), grain=8.0)
    bm = BackgroundModel("auto", fps=30.0, params=BackgroundParams(scale=1.0, warmup_s=1.0))
    assert bm.warm_up(iter(frames), len(frames)) == "median"
    assert len(calls) == 1          # first frame → last frame of the span; no chain


def _old_shadow_mask(rgb, bg, candidates, params=BackgroundParams(), gain=1.0):
    """shadow_mask as first written ((k, 3) ratios, NCC maps over the whole region),
    kept as the reference of the faster one."""
    out = np.zeros(candidates.shape, bool)
    idx = np.flatnonzero(candidates)
    if idx.size == 0:
        return out
    I = rgb.reshape(-1, 3)[idx].astype(np.float32)
    B = bg.reshape(-1, 3)[idx].astype(np.float32) * np.float32(gain) + 1.0
    r = (I + 1.0) / B
    lum = r.mean(1)
    lo, hi = params.shadow_ratio
    ok = ((lum >= lo) & (lum <= hi)
          & (np.abs(r - lum[:, None]).max(1) <= params.shadow_chroma * lum))
    if not ok.any():
        return out
    rows, cols = np.unravel_index(idx[ok], candidates.shape)
    r0, r1 = max(rows.min() - 3, 0), min(rows.max() + 4, candidates.shape[0])
    c0, c1 = max(cols.min() - 3, 0), min(cols.max() + 4, candidates.shape[1])
    gi = cv2.cvtColor(np.ascontiguousarray(rgb[r0:r1, c0:c1]), cv2.COLOR_RGB2GRAY).astype(np.float32)
    gb = cv2.cvtColor(np.ascontiguousarray(bg[r0:r1, c0:c1]), cv2.COLOR_RGB2GRAY).astype(np.float32)
    k = (5, 5)
    mi, mb = cv2.blur(gi, k), cv2.blur(gb, k)
    vi = np.maximum(cv2.blur(gi * gi, k) - mi * mi, 0)
    vb = np.maximum(cv2.blur(gb * gb, k) - mb * mb, 0)
    cov = cv2.blur(gi * gb, k) - mi * mb
    ncc = cov / np.sqrt(vi * vb + 1e-3)
    rr, cc = rows - r0, cols - c0
    sb = np.sqrt(vb[rr, cc])
    si = np.sqrt(vi[rr, cc])
    flat = (sb < params.flat_std) & (si < params.flat_std * 1.5 + 1.0)
    textured = ncc[rr, cc] >= params.shadow_ncc
    out.reshape(-1)[idx[ok][flat | textured]] = True
    weak = np.zeros_like(out)
    weak.reshape(-1)[idx[ok]] = True
    grown = cv2.dilate(out.view(np.uint8), np.ones((3, 3), np.uint8), iterations=2).view(bool)
    return out | (weak & grown)


@pytest.mark.parametrize("seed", range(6))
def test_shadow_mask_is_the_reference_one(seed):
    # random textured ground, a darkened (shadow) patch, a coloured (person) patch,
    # flat regions and noise; gains around 1; candidates a random subset
    rng = np.random.default_rng(seed)
    h, w = rng.integers(20, 90, 2)
    bg = _floor(rng, (int(h), int(w)), colour=tuple(rng.integers(60, 220, 3)),
                grain=float(rng.choice([0.5, 2.0, 12.0])))
    rgb = bg.astype(float)
    rgb[h // 4:3 * h // 4, : w // 2] *= rng.uniform(0.4, 0.9)           # shadow
    rgb[h // 3:h // 2, w // 2:] = rng.integers(0, 256, 3)               # a person
    rgb += rng.normal(0, 2.0, rgb.shape)
    rgb = np.clip(rgb, 0, 255).astype(np.uint8)
    cand = rng.random((int(h), int(w))) < rng.uniform(0.2, 1.0)
    gain = float(rng.choice([1.0, rng.uniform(0.8, 1.25)]))
    p = BackgroundParams()
    ref = _old_shadow_mask(rgb, bg, cand, p, gain)
    got = shadow_mask(rgb, bg, cand, p, gain)
    assert ref.any() and (cand & ~ref).any()          # both outcomes present
    np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize("gain", [1.0, 0.83, 1.2])
def test_colour_difference_is_the_largest_channel_difference(gain):
    from hmmgait.vision.background import colour_difference

    rng = np.random.default_rng(3)
    a = rng.integers(0, 256, (37, 53, 3), dtype=np.uint8)
    b = rng.integers(0, 256, (37, 53, 3), dtype=np.uint8)
    # by hand: |a − round(gain·b) saturated| per channel, the largest
    gb = np.clip(np.rint(b * gain), 0, 255) if gain != 1.0 else b.astype(float)
    ref = np.abs(a.astype(float) - gb).max(-1)
    np.testing.assert_array_equal(colour_difference(a, b, gain), ref.astype(np.uint8))


def test_fixed_keyframes_past_the_motion_test_are_the_frames_themselves():
    # keyframes drawn after the motion test's span (frames in between are only read)
    rng = np.random.default_rng(9)
    frames, _ = _clip(rng, 60, (30, 30, 30), grain=8.0)
    p = BackgroundParams(scale=0.5, warmup_s=1.5, stabilised_span_s=0.5, n_keyframes=15)
    bm = BackgroundModel("auto", fps=30.0, params=p)
    assert bm.warm_up(iter(frames), len(frames)) == "median"
    idx = np.linspace(0, 44, 15).round().astype(int)
    assert len(bm.keys) == 15
    for i, k in zip(idx, bm.keys):
        np.testing.assert_array_equal(k["full"], frames[i])
        np.testing.assert_array_equal(k["small"], cv2.resize(frames[i], (100, 60),
                                                             interpolation=cv2.INTER_AREA))


@pytest.mark.parametrize("n", [3, 5, 7, 9, 11, 13, 15])
def test_median_network_selects_the_median_of_every_binary_input(n):
    # the 0-1 principle: a comparator network that puts the median in the middle for
    # every 0/1 input does so for every input
    from hmmgait.vision.background import _median_network

    bits = ((np.arange(2 ** n)[None, :] >> np.arange(n)[:, None]) & 1).astype(np.uint8)
    a = list(bits)
    for i, j, lo, hi in _median_network(n):
        x, y = a[i], a[j]
        if hi:
            a[j] = np.maximum(x, y)
        if lo:
            a[i] = np.minimum(x, y)
    np.testing.assert_array_equal(a[n // 2], (bits.sum(0) > n // 2).astype(np.uint8))


def test_median_stack_of_many_and_of_an_even_number():
    rng = np.random.default_rng(4)
    for n in (2, 4, 17, 21):
        a = [rng.integers(0, 256, (9, 4, 3), dtype=np.uint8) for _ in range(n)]
        ref = np.median(np.stack(a[1:] if n % 2 == 0 else a), 0).astype(np.uint8)
        np.testing.assert_array_equal(median_stack(a), ref)
