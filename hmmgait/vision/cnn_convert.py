"""Convert published AlexNet weights to hmmgait's weight file (``hmmgait convert``).

hmmgait cannot download ImageNet weights; a user who has them on disk in
one of these layouts converts them once::

    hmmgait convert alexnet.npz --out alexnet-hmmgait.npz            # layout detected
    hmmgait convert bvlc_alexnet.npy --allow-pickle --out alexnet-hmmgait.npz

=============  ===================================================  ==============
layout         what it is                                           arch written
=============  ===================================================  ==============
torchvision    ``torchvision.models.alexnet`` ``state_dict`` keys   alexnet-
               (``features.0.weight`` … ``features.10.*``,           torchvision
               ``classifier.1.*``, ``classifier.4.*``), as a .pth
               (needs PyTorch) or saved as .npz
               (``np.savez(f, **{k: v.numpy() for k, v in sd.items()})``);
               a ``module.`` prefix (DataParallel) is dropped
caffe          ``bvlc_alexnet`` blobs by layer name: ``conv1`` …     alexnet-caffe
               ``conv5``, ``fc6``, ``fc7`` with suffix ``_0``/``_1``,
               ``_w``/``_b``, ``.weight``/``.bias``, ``/weights``/
               ``/biases`` … (e.g. ``net.params['conv1'][0].data``
               saved as ``conv1_0``); Caffe's (out, in, kh, kw) and
               (out, in) shapes, BGR input
caffe-tf       the same network as converted for TensorFlow          alexnet-caffe
               (``bvlc_alexnet.npy``: a pickled dict ``{'conv1':
               [W, b], …}``, W (kh, kw, in, out), fc6 rows in
               pool5's (row, col, channel) order)
=============  ===================================================  ==============

Caffe's network was trained on BGR images: conv1's input channels are
reversed so the written file is RGB like every hmmgait weight file.
``fc8`` (the ImageNet classifier) is not needed and is dropped.  The mean
and std written are the layout's published ImageNet normalisation
(:mod:`hmmgait.vision.cnn`).  A layer whose array is missing or has the
wrong shape fails naming the layer, the source key and the expected shape.
"""
from __future__ import annotations

from pathlib import Path
import re
import zipfile

import numpy as np

from hmmgait.errors import ModelFileError
from hmmgait.vision.cnn import (CAFFE_MEAN, CAFFE_STD, POOL5, TORCH_MEAN, TORCH_STD,
                                alexnet_shapes, check_arrays)

LAYOUTS = ("torchvision", "caffe", "caffe-tf")
LAYERS = ("conv1", "conv2", "conv3", "conv4", "conv5", "fc6", "fc7")
TORCHVISION_KEYS = {"conv1": "features.0", "conv2": "features.3", "conv3": "features.6",
                    "conv4": "features.8", "conv5": "features.10", "fc6": "classifier.1",
                    "fc7": "classifier.4"}
_CAFFE_KEY = re.compile(r"^(conv[1-5]|fc[6-8])(?:[._/:-]?(0|1|w|b|W|weight|weights|bias|biases))?$")
_WEIGHT_SUFFIX = {"0", "w", "W", "weight", "weights"}


def read_source(path, allow_pickle: bool = False) -> dict:
    """Flat ``{key: ndarray}`` of a published weight file (.npz, .npy dict, .pth)."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: weight file not found")
    suffix = path.suffix.lower()
    if suffix in (".pth", ".pt"):
        return _read_torch(path)
    if suffix == ".npy":
        try:
            obj = np.load(path, allow_pickle=allow_pickle, encoding="latin1")
        except ValueError as exc:
            if "pickle" in str(exc).lower():
                raise ModelFileError(f"{path}: this .npy holds a pickled dictionary (as "
                                     f"bvlc_alexnet.npy does); pass --allow-pickle if you trust "
                                     f"the file") from None
            raise ModelFileError(f"{path}: unreadable .npy ({exc})") from None
        if obj.dtype != object or obj.shape != ():
            raise ModelFileError(f"{path}: a .npy weight file must hold a dictionary of "
                                 f"layers, got an array {obj.dtype} {obj.shape}")
        return _flatten(obj.item(), path)
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f"{path}: not an .npz, .npy or .pth file")
    try:
        with np.load(path, allow_pickle=False) as d:
            return {_strip(k): d[k] for k in d.files}
    except (OSError, ValueError) as exc:
        raise ModelFileError(f"{path}: unreadable .npz ({exc})") from None


def _read_torch(path: Path) -> dict:
    try:
        import torch
    except ImportError:
        raise ModelFileError(f"{path}: reading a .pth needs PyTorch, which is not installed; "
                             f"save the state_dict as .npz instead: np.savez('alexnet.npz', "
                             f"**{{k: v.numpy() for k, v in sd.items()}})") from None
    sd = torch.load(path, map_location="cpu", weights_only=True)
    for key in ("state_dict", "model"):
        if isinstance(sd, dict) and key in sd and isinstance(sd[key], dict):
            sd = sd[key]
    return {_strip(k): v.detach().cpu().numpy() for k, v in sd.items() if hasattr(v, "numpy")}


def _strip(key: str) -> str:
    return key[len("module."):] if key.startswith("module.") else key


def _flatten(obj, path) -> dict:
    """``{'conv1': [W, b]}`` / ``{'conv1': {'weights': W, …}}`` → ``{'conv1_0': W, …}``."""
    if not isinstance(obj, dict):
        raise ModelFileError(f"{path}: expected a dictionary of layers, got {type(obj).__name__}")
    out = {}
    for k, v in obj.items():
        if isinstance(v, (list, tuple)):
            for i, a in enumerate(v):
                out[f"{k}_{i}"] = np.asarray(a)
        elif isinstance(v, dict):
            for kk, a in v.items():
                out[f"{k}_{kk}"] = np.asarray(a)
        else:
            out[str(k)] = np.asarray(v)
    return out


def detect_layout(arrays: dict, source="<arrays>") -> str:
    """``torchvision``, ``caffe`` or ``caffe-tf`` from the key names (and conv1's shape)."""
    keys = list(arrays)
    if any(k.startswith(("features.", "classifier.")) for k in keys):
        return "torchvision"
    caffe = _caffe_blobs(arrays)
    if "conv1.weight" in caffe:
        shape = np.shape(caffe["conv1.weight"][1])
        if len(shape) == 4 and shape[0] == shape[1] == 11:
            return "caffe-tf"
        return "caffe"
    raise ModelFileError(f"{source}: cannot tell the layout: no torchvision keys "
                         f"(features.0.weight …) and no Caffe layer names (conv1_0, conv1_w, …);"
                         f" "
                         f"found {', '.join(keys[:8])}{' …' if len(keys) > 8 else ''}")


def _caffe_blobs(arrays: dict) -> dict:
    """``{'conv1.weight': (source key, array), …}`` from Caffe-style names."""
    out = {}
    for k, v in arrays.items():
        m = _CAFFE_KEY.match(k)
        if not m:
            continue
        layer, suffix = m.group(1), m.group(2)
        kind = "weight" if (suffix is None or suffix in _WEIGHT_SUFFIX) else "bias"
        out[f"{layer}.{kind}"] = (k, np.asarray(v))
    return out


def _source_arrays(arrays: dict, layout: str, source) -> dict:
    """``{'conv1.weight': (source key, array), …}`` for the 7 layers in the source layout."""
    if layout == "torchvision":
        out = {}
        for ours, theirs in TORCHVISION_KEYS.items():
            for kind in ("weight", "bias"):
                key = f"{theirs}.{kind}"
                if key in arrays:
                    out[f"{ours}.{kind}"] = (key, np.asarray(arrays[key]))
        return out
    return _caffe_blobs(arrays)


def convert(arrays: dict, layout: str = "auto", source="<arrays>") -> dict:
    """hmmgait weight-file arrays (:mod:`hmmgait.vision.cnn` layout) from published ones.

    Parameters
    ----------
    arrays : flat ``{key: ndarray}`` (:func:`read_source`)
    layout : "auto" or one of :data:`LAYOUTS`
    source : name used in error messages

    Raises
    ------
    ModelFileError naming the layer, the source key and the expected shape
    when an array is missing or misshapen.
    """
    if layout == "auto":
        layout = detect_layout(arrays, source)
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be 'auto' or one of {', '.join(LAYOUTS)}, got {layout!r}")
    arch = "alexnet-torchvision" if layout == "torchvision" else "alexnet-caffe"
    want = alexnet_shapes(arch)
    src = _source_arrays(arrays, layout, source)
    out = {}
    for name, shape in want.items():
        layer = name.split(".")[0]
        if name not in src:
            hint = (f"{TORCHVISION_KEYS[layer]}.{name.split('.')[1]}" if layout == "torchvision"
                    else f"{layer}_{'0' if name.endswith('weight') else '1'}")
            raise ModelFileError(f"{source}: layer {layer}: no {name.split('.')[1]} array "
                                 f"(expected key {hint!r} for the {layout} layout)")
        key, a = src[name]
        a = np.asarray(a, np.float32)
        expected = _source_shape(shape, layout, name)
        if a.shape != expected:
            raise ModelFileError(f"{source}: layer {layer}: {key} has shape {a.shape}, expected "
                                 f"{expected} ({layout} layout of {arch})")
        out[name] = _to_hmmgait(a, layout, name)
    if layout != "torchvision":                # Caffe was trained on BGR input
        out["conv1.weight"] = np.ascontiguousarray(out["conv1.weight"][:, ::-1])
    caffe = layout != "torchvision"
    out.update(arch=np.array(arch), mean=(CAFFE_MEAN if caffe else TORCH_MEAN).copy(),
               std=(CAFFE_STD if caffe else TORCH_STD).copy())
    check_arrays(out, want, source, arch)
    return out


def _source_shape(shape, layout, name):
    if layout != "caffe-tf" or name.endswith("bias"):
        return tuple(shape)
    if len(shape) == 4:                        # (out, in, kh, kw) → (kh, kw, in, out)
        o, i, kh, kw = shape
        return (kh, kw, i, o)
    return (shape[1], shape[0])                # (out, in) → (in, out)


def _to_hmmgait(a, layout, name):
    if layout != "caffe-tf" or name.endswith("bias"):
        return np.ascontiguousarray(a)
    if a.ndim == 4:
        return np.ascontiguousarray(a.transpose(3, 2, 0, 1))
    w = a.T                                    # (out, in)
    if name == "fc6.weight":                   # rows were pool5 in (row, col, channel) order
        c = w.shape[1] // (POOL5 * POOL5)
        w = w.reshape(w.shape[0], POOL5, POOL5, c).transpose(0, 3, 1, 2).reshape(w.shape[0], -1)
    return np.ascontiguousarray(w)


def convert_file(src, out, layout: str = "auto", allow_pickle: bool = False) -> dict:
    """Read ``src``, convert, write ``out`` (.npz); returns the written arrays."""
    from hmmgait.vision.cnn import load_weights, save_weights
    arrays = convert(read_source(src, allow_pickle=allow_pickle), layout, src)
    save_weights(out, arrays)
    load_weights(out)                          # what was written reads back and checks
    return arrays
