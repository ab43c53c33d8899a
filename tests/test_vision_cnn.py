"""AlexNet in JAX, its weight file, the converter from published layouts, and
the person crop (hmmgait.vision.cnn, cnn_convert)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hmmgait.errors import ModelFileError
from hmmgait.vision import cnn
from hmmgait.vision.cnn_convert import TORCHVISION_KEYS, convert, detect_layout, read_source


def _random_arrays(arch, seed=0):
    """Weight-file arrays of ``arch`` filled with small numpy random numbers
    (independent of the equinox initialiser, and fast)."""
    rng = np.random.default_rng(seed)
    out = {k: (rng.standard_normal(s).astype(np.float32) * (0.02 if k.endswith("weight") else 0.1))
           for k, s in cnn.alexnet_shapes(arch).items()}
    caffe = arch == "alexnet-caffe"
    out.update(arch=np.array(arch), mean=cnn.CAFFE_MEAN if caffe else cnn.TORCH_MEAN,
               std=cnn.CAFFE_STD if caffe else cnn.TORCH_STD)
    return out


@pytest.fixture(scope="module")
def caffe_arrays():
    return _random_arrays("alexnet-caffe")


@pytest.fixture(scope="module")
def crops():
    return np.random.default_rng(1).integers(0, 256, (3, 227, 227, 3), dtype=np.uint8)


# ---------------------------------------------------------------- shapes
@pytest.mark.parametrize("arch,conv1_side,conv1_ch", [("alexnet-caffe", 55, 96),
                                                      ("alexnet-torchvision", 56, 64)])
def test_alexnet_layer_shapes_from_random_weights(arch, conv1_side, conv1_ch):
    import equinox as eqx
    import jax.numpy as jnp

    arrays = cnn.random_alexnet_arrays(arch, seed=2)
    assert {k: v.shape for k, v in arrays.items() if "." in k} == cnn.alexnet_shapes(arch)
    model = cnn.alexnet_from_arrays(arrays)
    # conv1: (227 + 2·pad − 11) / 4 + 1 → 55 (Caffe, pad 0) or 56 (torchvision, pad 2)
    c1 = eqx.filter_jit(lambda m, x: m.convs[0](x))(model, jnp.zeros((3, 227, 227)))
    assert c1.shape == (conv1_ch, conv1_side, conv1_side)
    # the weights went where they belong (and back out unchanged)
    back = cnn.layer_arrays(model, cnn._alexnet_layers())
    for k, v in back.items():
        np.testing.assert_array_equal(v, arrays[k], err_msg=k)
    # 227×227×3 → 4096: pool5 must be C5×6×6 = 9216 for fc6 to accept it
    x = np.random.default_rng(0).integers(0, 256, (2, 227, 227, 3), dtype=np.uint8)
    out = cnn.alexnet_extractor(arrays, batch_size=2)(x)
    assert out.shape == (2, 4096) and np.all(np.isfinite(out)) and np.any(out != 0)


def test_lrn_matches_the_caffe_formula():
    x = np.random.default_rng(0).uniform(0, 50, (7, 3, 2)).astype(np.float32)
    got = np.asarray(cnn._lrn(x))
    want = np.empty_like(x)
    for c in range(7):                      # b_c = a_c / (1 + α/n Σ_{|j−c|≤2} a_j²)^β
        s = sum(x[j] ** 2 for j in range(max(0, c - 2), min(7, c + 3)))
        want[c] = x[c] / (1.0 + 1e-4 / 5 * s) ** 0.75
    np.testing.assert_allclose(got, want, rtol=1e-5)


# ---------------------------------------------------------------- weight file
def test_weight_file_round_trip(tmp_path, caffe_arrays, crops):
    ext = cnn.alexnet_extractor(caffe_arrays, batch_size=3)
    p = cnn.save_extractor(ext, tmp_path / "alexnet.npz")
    back = cnn.load_weights(p)
    for k, v in caffe_arrays.items():
        np.testing.assert_array_equal(back[k], v, err_msg=k)
    again = dataclasses.replace(cnn.load_extractor(p), batch_size=3)
    assert again.arch == "alexnet-caffe" and again.input_size == (227, 227)
    f1, f2 = ext(crops), again(crops)
    assert f1.shape == (3, 4096) and f1.dtype == np.float32
    np.testing.assert_array_equal(f1, f2)
    assert again.fingerprint() == ext.fingerprint()


def test_wrong_shape_names_the_layer(tmp_path, caffe_arrays):
    bad = dict(caffe_arrays)
    bad["conv3.weight"] = np.zeros((384, 192, 3, 3), np.float32)     # groups=2 shape on conv3
    cnn.save_weights(tmp_path / "bad.npz", bad)
    with pytest.raises(ModelFileError, match=r"bad\.npz: layer conv3: conv3\.weight has shape "
                                             r"\(384, 192, 3, 3\), expected \(384, 256, 3, 3\)"):
        cnn.load_extractor(tmp_path / "bad.npz")
    missing = {k: v for k, v in caffe_arrays.items() if k != "fc7.bias"}
    cnn.save_weights(tmp_path / "missing.npz", missing)
    with pytest.raises(ModelFileError, match="layer fc7: array 'fc7.bias' is missing"):
        cnn.load_weights(tmp_path / "missing.npz")
    nan = dict(caffe_arrays)
    nan["fc6.bias"] = np.full(4096, np.nan, np.float32)
    cnn.save_weights(tmp_path / "nan.npz", nan)
    with pytest.raises(ModelFileError, match="layer fc6.*NaN"):
        cnn.load_weights(tmp_path / "nan.npz")
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(ModelFileError, match="text.npz: not an .npz"):
        cnn.load_weights(tmp_path / "text.npz")
    noarch = {k: v for k, v in caffe_arrays.items() if k != "arch"}
    cnn.save_weights(tmp_path / "noarch.npz", noarch)
    with pytest.raises(ModelFileError, match="no 'arch'"):
        cnn.load_weights(tmp_path / "noarch.npz")


# ---------------------------------------------------------------- converter
def _torchvision_state_dict(ours):
    """What torchvision's alexnet().state_dict() holds, by its key names (+ fc8)."""
    sd = {}
    for layer, key in TORCHVISION_KEYS.items():
        sd[f"module.{key}.weight"] = ours[f"{layer}.weight"]
        sd[f"module.{key}.bias"] = ours[f"{layer}.bias"]
    sd["module.classifier.6.weight"] = np.zeros((1000, 4096), np.float32)
    sd["module.classifier.6.bias"] = np.zeros(1000, np.float32)
    return sd


def test_convert_torchvision_state_dict(tmp_path):
    ours = _random_arrays("alexnet-torchvision", seed=3)
    sd = _torchvision_state_dict(ours)
    np.savez(tmp_path / "alexnet-tv.npz", **sd)
    src = read_source(tmp_path / "alexnet-tv.npz")
    assert detect_layout(src) == "torchvision"
    got = convert(src, source="alexnet-tv.npz")
    assert str(got["arch"]) == "alexnet-torchvision"
    for k in cnn.alexnet_shapes("alexnet-torchvision"):
        np.testing.assert_array_equal(got[k], ours[k], err_msg=k)   # torchvision is already RGB
    np.testing.assert_allclose(got["mean"], [0.485, 0.456, 0.406])
    assert "fc8.weight" not in got
    bad = dict(sd)
    bad["module.features.3.weight"] = np.zeros((192, 64, 3, 3), np.float32)
    with pytest.raises(ModelFileError, match=r"layer conv2: features\.3\.weight has shape "
                                             r"\(192, 64, 3, 3\), expected \(192, 64, 5, 5\)"):
        convert({k[7:]: v for k, v in bad.items()}, source="x")
    del bad["module.features.3.weight"]
    with pytest.raises(ModelFileError, match="layer conv2: no weight array.*features.3.weight"):
        convert({k[7:]: v for k, v in bad.items()}, source="x")


def _caffe_blobs(ours_bgr):
    """Caffe blob names as pycaffe's net.params dumps them: conv1_0 (weights), conv1_1 (bias)."""
    blobs = {}
    for layer in ("conv1", "conv2", "conv3", "conv4", "conv5", "fc6", "fc7"):
        blobs[f"{layer}_0"] = ours_bgr[f"{layer}.weight"]
        blobs[f"{layer}_1"] = ours_bgr[f"{layer}.bias"]
    blobs["fc8_0"] = np.zeros((1000, 4096), np.float32)
    blobs["fc8_1"] = np.zeros(1000, np.float32)
    return blobs


def test_convert_caffe_blobs_flips_bgr_to_rgb(caffe_arrays, crops):
    """A Caffe net sees BGR: the converted (RGB) net on an image must equal the
    raw Caffe net on the same image with its channels reversed."""
    blobs = _caffe_blobs(caffe_arrays)                  # caffe_arrays play the BGR-trained net
    assert detect_layout(blobs) == "caffe"
    got = convert(blobs, source="bvlc_alexnet.npz")
    assert str(got["arch"]) == "alexnet-caffe"
    np.testing.assert_array_equal(got["conv1.weight"], caffe_arrays["conv1.weight"][:, ::-1])
    np.testing.assert_array_equal(got["conv2.weight"], caffe_arrays["conv2.weight"])
    raw = dict(caffe_arrays)
    raw["mean"] = cnn.CAFFE_MEAN[::-1].copy()           # Caffe's mean is BGR-ordered too
    f_rgb = cnn.alexnet_extractor(got, batch_size=3)(crops)
    f_bgr = cnn.alexnet_extractor(raw, batch_size=3)(np.ascontiguousarray(crops[..., ::-1]))
    np.testing.assert_allclose(f_rgb, f_bgr, rtol=1e-4, atol=1e-4 * np.abs(f_bgr).max())
    # other published spellings of the blob names give the same file
    alt = {k.replace("_0", "/weights").replace("_1", "/biases"): v for k, v in blobs.items()}
    got2 = convert(alt, source="x")
    for k in cnn.alexnet_shapes("alexnet-caffe"):
        np.testing.assert_array_equal(got2[k], got[k])
    blobs["conv4_0"] = np.zeros((384, 384, 3, 3), np.float32)    # a one-tower conv4
    with pytest.raises(ModelFileError, match=r"layer conv4: conv4_0 has shape \(384, 384, 3, 3\), "
                                             r"expected \(384, 192, 3, 3\)"):
        convert(blobs, source="x")


def test_convert_caffe_tensorflow_npy(tmp_path, caffe_arrays):
    """bvlc_alexnet.npy (the TensorFlow port): pickled {layer: [W, b]}, W (kh, kw, in, out),
    fc6 rows in pool5's (row, col, channel) order."""
    tf = {}
    for layer in ("conv1", "conv2", "conv3", "conv4", "conv5"):
        tf[layer] = [caffe_arrays[f"{layer}.weight"].transpose(2, 3, 1, 0),
                     caffe_arrays[f"{layer}.bias"]]
    w6 = caffe_arrays["fc6.weight"]                      # (4096, c·36 + row·6 + col)
    rows = np.empty((9216, 4096), np.float32)
    for r in range(6):                                   # TF row index: (row·6 + col)·256 + c
        for c_ in range(6):
            for ch in (0, 1, 255):                       # spot rows, then all by the same rule
                rows[(r * 6 + c_) * 256 + ch] = w6[:, ch * 36 + r * 6 + c_]
    idx = np.arange(9216)
    rc, ch = np.divmod(idx, 256)
    rows[idx] = w6[:, ch * 36 + rc].T
    tf["fc6"] = [rows, caffe_arrays["fc6.bias"]]
    tf["fc7"] = [caffe_arrays["fc7.weight"].T, caffe_arrays["fc7.bias"]]
    tf["fc8"] = [np.zeros((4096, 1000), np.float32), np.zeros(1000, np.float32)]
    path = tmp_path / "bvlc_alexnet.npy"
    with open(path, "wb") as f:
        np.save(f, np.array(tf, dtype=object), allow_pickle=True)
    with pytest.raises(ModelFileError, match="pickled dictionary.*--allow-pickle"):
        read_source(path)
    src = read_source(path, allow_pickle=True)
    assert detect_layout(src) == "caffe-tf"
    got = convert(src, source=path)
    want = convert(_caffe_blobs(caffe_arrays), source="x")
    for k in cnn.alexnet_shapes("alexnet-caffe"):
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)


def test_convert_command(tmp_path, capsys):
    from hmmgait.cli import main

    np.savez(tmp_path / "tv.npz", **_torchvision_state_dict(_random_arrays("alexnet-torchvision")))
    rc = main(["convert", str(tmp_path / "tv.npz"), "--out", str(tmp_path / "w.npz")])
    assert rc == 0 and "alexnet-torchvision" in capsys.readouterr().out
    assert str(cnn.load_weights(tmp_path / "w.npz")["arch"]) == "alexnet-torchvision"
    np.savez(tmp_path / "junk.npz", a=np.zeros(3))
    rc = main(["convert", str(tmp_path / "junk.npz"), "--out", str(tmp_path / "w2.npz")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "cannot tell the layout" in err and len(err.splitlines()) == 1


# ---------------------------------------------------------------- the crop
def test_person_crop_is_square_around_the_box():
    frame = np.zeros((100, 200, 3), np.uint8)
    frame[40:60, 90:100] = 255                      # a 10 wide × 20 tall "person"
    crop = cnn.person_crop(frame, (90, 40, 10, 20), (48, 48), grow=0.1)
    # square side 20·1.2 = 24 px centred on (95, 50): the person spans 10/24 of the width
    cols = np.flatnonzero(crop[24, :, 0] > 127)
    rows = np.flatnonzero(crop[:, 24, 0] > 127)
    assert abs(len(cols) - 48 * 10 / 24) <= 1.5 and abs(len(rows) - 48 * 20 / 24) <= 1.5
    assert abs(cols.mean() - 23.5) <= 1 and abs(rows.mean() - 23.5) <= 1
    # near the frame edge the square is filled by replicating the border pixels
    edge = np.full((50, 50, 3), 7, np.uint8)
    c = cnn.person_crop(edge, (0, 0, 10, 30), (32, 32))
    assert c.shape == (32, 32, 3) and np.all(c == 7)


def test_extraction_is_deterministic_and_batch_independent(caffe_arrays, crops):
    ext = cnn.alexnet_extractor(caffe_arrays, batch_size=2)
    a = ext(crops)
    np.testing.assert_array_equal(a, ext(crops))
    one = ext(crops[1:2])                            # a padded batch of 1
    np.testing.assert_allclose(one[0], a[1], rtol=1e-5, atol=1e-5 * np.abs(a).max())
    with pytest.raises(ValueError, match=r"\(N, 227, 227, 3\) uint8"):
        ext(crops[:, :100])
