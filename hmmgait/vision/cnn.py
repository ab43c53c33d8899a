"""CNN features of the person's RGB crop (the paper's second variant).

The paper feeds AlexNet's 4096-d ``fc7`` layer (ImageNet weights, used as
a fixed feature extractor) to one-versus-all ECOC SVMs.  ImageNet weights
cannot be downloaded here, so this module provides

* :class:`AlexNet` — the network in JAX (equinox): 5 convolutions, 3 max
  pools and the first two fully connected layers, 227×227×3 in, fc7
  (4096) out; two published variants (``caffe``: the original
  ``bvlc_alexnet`` that MATLAB's ``alexnet`` is, with grouped convolutions
  and local response normalisation; ``torchvision``: the one-tower
  variant without LRN);
* a weight file format (below) with :func:`load_weights` /
  :func:`save_weights`; ``hmmgait convert`` (:mod:`hmmgait.vision.cnn_convert`)
  writes it from the layouts a user may already have;
* :class:`CNNExtractor` — crop → normalise → jit-compiled, batched forward
  pass; also used for the small CNN hmmgait trains itself
  (:mod:`hmmgait.vision.cnn_small`).

Weight file (``.npz``, read with ``allow_pickle=False``)
--------------------------------------------------------
``arch``            0-d str: ``"alexnet-caffe"`` or ``"alexnet-torchvision"``
                    (``"small-v1"``: :mod:`hmmgait.vision.cnn_small`)
``convK.weight``    (out, in / groups, kh, kw) float32, K = 1…5, input
                    channels in **RGB** order (the converter flips Caffe's BGR)
``convK.bias``      (out,)
``fc6.weight``      (4096, 256·6·6), input index = c·36 + row·6 + col
                    (pool5 flattened channel-major, as Caffe and PyTorch)
``fc6.bias``, ``fc7.weight`` (4096, 4096), ``fc7.bias``
``mean``, ``std``   (3,) RGB, in units of 0…1: the network sees
                    (rgb / 255 − mean) / std.  Caffe: mean = (123.68,
                    116.78, 103.94) / 255, std = 1/255 (pixels 0…255 minus
                    the ImageNet mean); torchvision: (0.485, 0.456, 0.406),
                    (0.229, 0.224, 0.225).

A file whose arrays are missing or of the wrong shape fails with a
:class:`~hmmgait.errors.ModelFileError` naming the file, the layer and the
expected shape.

The crop (:func:`person_crop`): the segmentation's person box (the largest
dark blob's, the same box the silhouette comes from), made square around
its centre and grown by 10 % on each side, edge-replicated where it leaves
the frame, and resized to the network input.  Square, so the person's
aspect ratio (which carries the pose) survives the resize.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import zipfile

import numpy as np

from hmmgait.errors import ModelFileError

#: (out, in, kernel, stride, padding, groups) of conv1…conv5 per variant
ALEXNET_VARIANTS = {
    "alexnet-caffe": {"conv": [(96, 3, 11, 4, 0, 1), (256, 96, 5, 1, 2, 2),
                               (384, 256, 3, 1, 1, 1), (384, 384, 3, 1, 1, 2),
                               (256, 384, 3, 1, 1, 2)], "lrn": True},
    "alexnet-torchvision": {"conv": [(64, 3, 11, 4, 2, 1), (192, 64, 5, 1, 2, 1),
                                     (384, 192, 3, 1, 1, 1), (256, 384, 3, 1, 1, 1),
                                     (256, 256, 3, 1, 1, 1)], "lrn": False},
}
ALEXNET_INPUT = (227, 227)
FC_WIDTH = 4096
POOL5 = 6                      # pool5 is 6×6 for a 227×227 input in both variants
CAFFE_MEAN = np.array([123.68, 116.779, 103.939]) / 255.0
CAFFE_STD = np.full(3, 1.0 / 255.0)
TORCH_MEAN = np.array([0.485, 0.456, 0.406])
TORCH_STD = np.array([0.229, 0.224, 0.225])
CROP_GROW = 0.10               # fraction of the box's long side added on each side


# ------------------------------------------------------------------ shapes
def alexnet_shapes(arch: str) -> dict:
    """Expected ``{array name: shape}`` of an AlexNet weight file (without mean/std)."""
    if arch not in ALEXNET_VARIANTS:
        raise ValueError(f"unknown AlexNet variant {arch!r}; choose from "
                         f"{', '.join(ALEXNET_VARIANTS)}")
    shapes = {}
    for k, (o, i, ks, _, _, g) in enumerate(ALEXNET_VARIANTS[arch]["conv"], 1):
        shapes[f"conv{k}.weight"] = (o, i // g, ks, ks)
        shapes[f"conv{k}.bias"] = (o,)
    c5 = ALEXNET_VARIANTS[arch]["conv"][-1][0]
    shapes.update({"fc6.weight": (FC_WIDTH, c5 * POOL5 * POOL5), "fc6.bias": (FC_WIDTH,),
                   "fc7.weight": (FC_WIDTH, FC_WIDTH), "fc7.bias": (FC_WIDTH,)})
    return shapes


def check_arrays(arrays: dict, shapes: dict, source, arch: str) -> None:
    """Raise :class:`ModelFileError` naming the first missing, misshapen or
    non-finite layer array of ``arrays`` against ``shapes``."""
    for name, shape in shapes.items():
        if name not in arrays:
            raise ModelFileError(f"{source}: layer {name.split('.')[0]}: array {name!r} is "
                                 f"missing (an {arch} weight file needs "
                                 f"{', '.join(shapes)})")
        got = tuple(np.shape(arrays[name]))
        if got != tuple(shape):
            raise ModelFileError(f"{source}: layer {name.split('.')[0]}: {name} has shape "
                                 f"{got}, expected {tuple(shape)} for {arch}")
        a = np.asarray(arrays[name])
        floating = np.issubdtype(a.dtype, np.floating)
        if not floating or not np.all(np.isfinite(a)):
            raise ModelFileError(f"{source}: layer {name.split('.')[0]}: {name} must hold "
                                 f"finite floats, got {a.dtype}"
                                 f"{' with NaN/inf' if floating else ''}")


def read_npz(path) -> dict:
    """All arrays of an .npz (no pickle), with errors naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: weight file not found")
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f"{path}: not an .npz archive (convert published weights with "
                             f"`hmmgait convert`)")
    try:
        with np.load(path, allow_pickle=False) as d:
            return {k: d[k] for k in d.files}
    except (OSError, ValueError) as exc:
        raise ModelFileError(f"{path}: unreadable .npz ({exc})") from None


def _arch_of(arrays: dict, path) -> str:
    if "arch" not in arrays or np.asarray(arrays["arch"]).dtype.kind != "U":
        raise ModelFileError(f"{path}: no 'arch' string array (expected one of "
                             f"{', '.join(list(ALEXNET_VARIANTS) + ['small-v1'])})")
    return str(arrays["arch"])


def _check_norm(arrays, path):
    for k in ("mean", "std"):
        v = np.asarray(arrays.get(k, np.zeros(0)), float)
        if v.shape != (3,) or not np.all(np.isfinite(v)) or (k == "std" and np.any(v <= 0)):
            raise ModelFileError(f"{path}: '{k}' must be 3 finite RGB values"
                                 f"{' > 0' if k == 'std' else ''} in units of 0…1, got "
                                 f"{arrays.get(k)!r}")


# ------------------------------------------------------------------ network
def _lrn(x, size=5, alpha=1e-4, beta=0.75, k=1.0):
    """Caffe's across-channel local response normalisation of (C, H, W)."""
    import jax.numpy as jnp
    sq = jnp.pad(x * x, ((size // 2, size // 2), (0, 0), (0, 0)))
    win = sum(sq[i:i + x.shape[0]] for i in range(size))
    return x / (k + alpha / size * win) ** beta


def _build_alexnet():
    import equinox as eqx
    import jax

    class AlexNet(eqx.Module):
        """AlexNet up to fc7: (3, 227, 227) normalised RGB → (4096,) fc7 (before its ReLU,
        as MATLAB's ``activations(net, I, 'fc7')``)."""

        convs: list
        fc6: eqx.nn.Linear
        fc7: eqx.nn.Linear
        arch: str = eqx.field(static=True)
        lrn: bool = eqx.field(static=True)

        def __init__(self, arch: str = "alexnet-caffe", *, key):
            spec = ALEXNET_VARIANTS[arch]
            keys = jax.random.split(key, 7)
            self.convs = [eqx.nn.Conv2d(i, o, ks, stride=s, padding=p, groups=g, key=kk)
                          for (o, i, ks, s, p, g), kk in zip(spec["conv"], keys)]
            c5 = spec["conv"][-1][0]
            self.fc6 = eqx.nn.Linear(c5 * POOL5 * POOL5, FC_WIDTH, key=keys[5])
            self.fc7 = eqx.nn.Linear(FC_WIDTH, FC_WIDTH, key=keys[6])
            self.arch, self.lrn = arch, bool(spec["lrn"])

        def __call__(self, x):
            pool = eqx.nn.MaxPool2d(3, 2)
            relu = jax.nn.relu
            x = relu(self.convs[0](x))
            x = pool(_lrn(x) if self.lrn else x)
            x = relu(self.convs[1](x))
            x = pool(_lrn(x) if self.lrn else x)
            x = relu(self.convs[2](x))
            x = relu(self.convs[3](x))
            x = pool(relu(self.convs[4](x)))
            return self.fc7(relu(self.fc6(x.reshape(-1))))

    return AlexNet


_ALEXNET_CLASS = None
_FORWARD = None


def AlexNet(arch: str = "alexnet-caffe", *, key):     # noqa: N802 — a class factory
    """A randomly initialised :class:`AlexNet` (equinox module) of variant ``arch``."""
    global _ALEXNET_CLASS
    if arch not in ALEXNET_VARIANTS:
        raise ValueError(f"unknown AlexNet variant {arch!r}; choose from "
                         f"{', '.join(ALEXNET_VARIANTS)}")
    if _ALEXNET_CLASS is None:        # equinox/jax imported only when a CNN is used
        _ALEXNET_CLASS = _build_alexnet()
    return _ALEXNET_CLASS(arch, key=key)


def skeleton(factory, *args):
    """The module ``factory(*args, key=…)`` builds, with shape-only leaves: no
    random initialisation of weights that are about to be replaced."""
    import equinox as eqx
    import jax
    return eqx.filter_eval_shape(lambda: factory(*args, key=jax.random.PRNGKey(0)))


def set_layer_arrays(model, arrays: dict, layers: dict):
    """A copy of equinox ``model`` with each ``layers[name]`` (a conv/linear
    module getter) set to ``arrays[name + '.weight' / '.bias']``."""
    import equinox as eqx
    import jax.numpy as jnp

    for name, get in layers.items():
        layer = get(model)
        w = jnp.asarray(arrays[f"{name}.weight"], jnp.float32)
        b = jnp.asarray(arrays[f"{name}.bias"], jnp.float32).reshape(tuple(layer.bias.shape))
        model = eqx.tree_at(lambda m, g=get: (g(m).weight, g(m).bias), model, (w, b))
    return model


def layer_arrays(model, layers: dict) -> dict:
    """``{name.weight, name.bias: ndarray}`` of an equinox model's layers (float32)."""
    out = {}
    for name, get in layers.items():
        layer = get(model)
        out[f"{name}.weight"] = np.asarray(layer.weight, np.float32)
        out[f"{name}.bias"] = np.asarray(layer.bias, np.float32).reshape(-1)
    return out


def _alexnet_layers() -> dict:
    layers = {f"conv{k}": (lambda m, i=k - 1: m.convs[i]) for k in range(1, 6)}
    layers.update(fc6=lambda m: m.fc6, fc7=lambda m: m.fc7)
    return layers


def alexnet_from_arrays(arrays: dict, source="<arrays>"):
    """An :class:`AlexNet` holding ``arrays`` (the weight-file layout), checked."""
    arch = _arch_of(arrays, source)
    if arch not in ALEXNET_VARIANTS:
        raise ModelFileError(f"{source}: arch {arch!r} is not an AlexNet variant "
                             f"({', '.join(ALEXNET_VARIANTS)})")
    check_arrays(arrays, alexnet_shapes(arch), source, arch)
    return set_layer_arrays(skeleton(AlexNet, arch), arrays, _alexnet_layers())


# ------------------------------------------- hmmgait's small CNN (training: cnn_small)
# its architecture and weight layout (``arch = "small-v1"``; see cnn_small's docstring)
SMALL_ARCH = "small-v1"
SMALL_INPUT = (64, 64)
SMALL_CONV = [(16, 3, 5, 2), (32, 16, 3, 1), (64, 32, 3, 1), (64, 64, 3, 1)]   # out, in, k, pad
SMALL_N_FEATURES = 256
SMALL_N_CLASSES = 64
SMALL_LAYERS = {**{f"conv{k}": (lambda m, i=k - 1: m.convs[i]) for k in range(1, 5)},
                "fc1": lambda m: m.fc1, "fc2": lambda m: m.fc2}


def small_shapes(n_classes: int = SMALL_N_CLASSES) -> dict:
    shapes = {}
    for k, (o, i, ks, _) in enumerate(SMALL_CONV, 1):
        shapes[f"conv{k}.weight"] = (o, i, ks, ks)
        shapes[f"conv{k}.bias"] = (o,)
    flat = SMALL_CONV[-1][0] * (SMALL_INPUT[0] // 16) * (SMALL_INPUT[1] // 16)
    shapes.update({"fc1.weight": (SMALL_N_FEATURES, flat), "fc1.bias": (SMALL_N_FEATURES,),
                   "fc2.weight": (n_classes, SMALL_N_FEATURES), "fc2.bias": (n_classes,)})
    return shapes


def check_small_arrays(arrays: dict, source) -> None:
    # the class count is read from fc2 itself (a network may be trained on views only)
    n = np.shape(arrays["fc2.bias"])[0] if "fc2.bias" in arrays else SMALL_N_CLASSES
    check_arrays(arrays, small_shapes(int(n)), source, SMALL_ARCH)


def _build_small():
    import equinox as eqx
    import jax

    class SmallCNN(eqx.Module):
        """(3, 64, 64) normalised RGB → (256,) features; :meth:`logits` for training."""

        convs: list
        fc1: eqx.nn.Linear
        fc2: eqx.nn.Linear

        def __init__(self, n_classes: int = SMALL_N_CLASSES, *, key):
            keys = jax.random.split(key, len(SMALL_CONV) + 2)
            self.convs = [eqx.nn.Conv2d(i, o, k, padding=p, key=kk)
                          for (o, i, k, p), kk in zip(SMALL_CONV, keys)]
            flat = SMALL_CONV[-1][0] * (SMALL_INPUT[0] // 16) * (SMALL_INPUT[1] // 16)
            self.fc1 = eqx.nn.Linear(flat, SMALL_N_FEATURES, key=keys[-2])
            self.fc2 = eqx.nn.Linear(SMALL_N_FEATURES, n_classes, key=keys[-1])

        def __call__(self, x):
            pool = eqx.nn.MaxPool2d(2, 2)
            for conv in self.convs:
                x = pool(jax.nn.relu(conv(x)))
            return jax.nn.relu(self.fc1(x.reshape(-1)))

        def logits(self, x):
            return self.fc2(self(x))

    return SmallCNN


_SMALL_CLASS = None


def SmallCNN(n_classes: int = SMALL_N_CLASSES, *, key):          # noqa: N802 — class factory
    global _SMALL_CLASS
    if _SMALL_CLASS is None:
        _SMALL_CLASS = _build_small()
    return _SMALL_CLASS(n_classes, key=key)


def small_extractor(arrays: dict, source="<arrays>", info: dict | None = None) -> CNNExtractor:
    """A :class:`CNNExtractor` over a small-CNN weight file's arrays."""
    if str(arrays.get("arch")) != SMALL_ARCH:
        raise ModelFileError(f"{source}: arch {arrays.get('arch')!r} is not {SMALL_ARCH!r}")
    check_small_arrays(arrays, source)
    n = int(np.shape(arrays["fc2.bias"])[0])
    model = set_layer_arrays(skeleton(SmallCNN, n), arrays, SMALL_LAYERS)
    return CNNExtractor(model, SMALL_ARCH, SMALL_INPUT, np.asarray(arrays["mean"], float),
                        np.asarray(arrays["std"], float),
                        info=dict(info or {"source": str(source)}), batch_size=128)


# ------------------------------------------------------------------ the crop
def person_crop(rgb: np.ndarray, bbox, size, grow: float = CROP_GROW) -> np.ndarray:
    """The square RGB crop around a person box, resized to ``size``.

    Parameters
    ----------
    rgb : (H, W, 3) uint8 frame (after any perspective warp: the frame the box came from)
    bbox : (x, y, w, h) — 0-based top-left pixel and size (Segmentation.bbox)
    size : (rows, cols) of the network input
    grow : fraction of the box's long side added on every side

    Returns
    -------
    (rows, cols, 3) uint8
    """
    import cv2

    x, y, w, h = (float(v) for v in bbox)
    side = max(w, h) * (1.0 + 2.0 * grow)
    cx, cy = x + w / 2.0, y + h / 2.0
    x0, y0 = int(np.floor(cx - side / 2.0)), int(np.floor(cy - side / 2.0))
    n = max(int(np.ceil(side)), 1)
    H, W = rgb.shape[:2]
    # pad only as much as the square leaves the frame (replicated edge pixels)
    pt, pl = max(0, -y0), max(0, -x0)
    pb, pr = max(0, y0 + n - H), max(0, x0 + n - W)
    src = rgb[max(y0, 0):min(y0 + n, H), max(x0, 0):min(x0 + n, W)]
    if pt or pl or pb or pr:
        src = cv2.copyMakeBorder(np.ascontiguousarray(src), pt, pb, pl, pr, cv2.BORDER_REPLICATE)
    rows, cols = int(size[0]), int(size[1])
    interp = cv2.INTER_AREA if n > max(rows, cols) else cv2.INTER_LINEAR
    return cv2.resize(np.ascontiguousarray(src), (cols, rows), interpolation=interp)


# ------------------------------------------------------------------ extractor
@dataclass(frozen=True, eq=False)
class CNNExtractor:
    """A fixed CNN feature extractor over person crops.

    Call it on a (N, rows, cols, 3) uint8 batch of crops (from
    :meth:`crop_rgb`) to get (N, D) float32 features; the forward pass is
    jit-compiled once and run in fixed-size batches (the last one padded),
    so any N reuses one compiled function.

    Attributes
    ----------
    model : equinox module, (3, rows, cols) float32 → (D,)
    arch : str — weight-file ``arch``
    input_size : (rows, cols)
    mean, std : (3,) RGB normalisation (units of 0…1)
    extra : dict — further arrays saved with the weights (e.g. training stats)
    info : dict — JSON-able description (training report, source file)
    batch_size : int
    """

    model: object
    arch: str
    input_size: tuple
    mean: np.ndarray
    std: np.ndarray
    extra: dict = None
    info: dict = None
    batch_size: int = 32
    name: str = "cnn"

    def crop_rgb(self, rgb: np.ndarray, bbox) -> np.ndarray:
        """(rows, cols, 3) uint8 crop of frame ``rgb`` around person box ``bbox``."""
        return person_crop(rgb, bbox, self.input_size)

    @property
    def n_features(self) -> int:
        return int(self._forward(np.zeros((1,) + tuple(self.input_size) + (3,), np.uint8))
                   .shape[1])

    def _compiled(self):
        global _FORWARD
        if _FORWARD is None:
            # one jit-compiled function for every extractor: equinox caches the
            # compilation per model structure and batch shape, so extractors of
            # the same architecture share it
            import equinox as eqx
            import jax
            import jax.numpy as jnp

            @eqx.filter_jit
            def forward(model, batch, mean, std):     # (B, rows, cols, 3) uint8
                x = jnp.transpose(batch.astype(jnp.float32) / 255.0, (0, 3, 1, 2))
                return jax.vmap(model)((x - mean[:, None, None]) / std[:, None, None])

            _FORWARD = forward
        return _FORWARD

    def _forward(self, crops: np.ndarray) -> np.ndarray:
        fn = self._compiled()
        mean = np.asarray(self.mean, np.float32)
        std = np.asarray(self.std, np.float32)
        B = int(self.batch_size)
        out = []
        for i in range(0, len(crops), B):
            chunk = crops[i:i + B]
            k = len(chunk)
            if k < B:                      # pad: one compiled shape for every batch
                chunk = np.concatenate([chunk, np.zeros((B - k,) + chunk.shape[1:], np.uint8)])
            out.append(np.asarray(fn(self.model, chunk, mean, std))[:k])
        return np.concatenate(out).astype(np.float32)

    def __call__(self, crops) -> np.ndarray:
        crops = np.asarray(crops)
        want = tuple(self.input_size) + (3,)
        if crops.ndim != 4 or crops.shape[1:] != want:
            raise ValueError(f"CNN input must be (N, {want[0]}, {want[1]}, 3) uint8 RGB crops "
                             f"(CNNExtractor.crop_rgb), got shape {crops.shape}")
        if crops.dtype != np.uint8:
            raise ValueError(f"CNN crops must be uint8 RGB, got {crops.dtype}")
        if len(crops) == 0:
            return np.zeros((0, 0), np.float32)
        return self._forward(crops)

    def weight_arrays(self) -> dict:
        """Everything :func:`save_extractor` writes to the .npz."""
        if self.arch in ALEXNET_VARIANTS:
            arrays = layer_arrays(self.model, _alexnet_layers())
        else:
            arrays = layer_arrays(self.model, SMALL_LAYERS)
        arrays.update({k: np.asarray(v) for k, v in (self.extra or {}).items()})
        arrays.update(arch=np.array(self.arch), mean=np.asarray(self.mean, np.float64),
                      std=np.asarray(self.std, np.float64))
        return arrays

    def describe(self) -> dict:
        """The feature description stored with a bank (``bank.json`` ``features``)."""
        return {"name": "cnn", "params": {"arch": self.arch,
                                          "input_size": [int(v) for v in self.input_size],
                                          "crop": {"square": True, "grow": CROP_GROW},
                                          "weights_sha1": self.fingerprint()}}

    def fingerprint(self) -> str:
        import hashlib
        h = hashlib.sha1()
        for k, v in sorted(self.weight_arrays().items()):
            h.update(k.encode())
            h.update(np.ascontiguousarray(v).tobytes())
        return h.hexdigest()[:12]


def alexnet_extractor(arrays: dict, source="<arrays>", batch_size: int = 16) -> CNNExtractor:
    """A :class:`CNNExtractor` for AlexNet weights in the weight-file layout."""
    model = alexnet_from_arrays(arrays, source)
    _check_norm(arrays, source)
    return CNNExtractor(model, str(arrays["arch"]), ALEXNET_INPUT,
                        np.asarray(arrays["mean"], float), np.asarray(arrays["std"], float),
                        info={"source": str(source)}, batch_size=batch_size)


def random_alexnet_arrays(arch: str = "alexnet-caffe", seed: int = 0) -> dict:
    """Weight-file arrays of a random AlexNet (He-scaled normal weights, zero
    biases; numpy, so no slow eager JAX initialisation of 60 M parameters)."""
    rng = np.random.default_rng(seed)
    arrays = {}
    for k, shape in alexnet_shapes(arch).items():
        if k.endswith("bias"):
            arrays[k] = np.zeros(shape, np.float32)
        else:
            fan_in = int(np.prod(shape[1:]))
            arrays[k] = (rng.standard_normal(shape) * np.sqrt(2.0 / fan_in)).astype(np.float32)
    caffe = arch == "alexnet-caffe"
    arrays.update(arch=np.array(arch), mean=CAFFE_MEAN if caffe else TORCH_MEAN,
                  std=CAFFE_STD if caffe else TORCH_STD)
    return arrays


def save_weights(path, arrays: dict) -> Path:
    """Write weight-file arrays to ``path`` (.npz, no pickle); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for k, v in arrays.items():
        if np.asarray(v).dtype == object:
            raise ValueError(f"array {k!r} is an object array: cannot be saved without pickle")
    with open(path, "wb") as f:       # a file object: np.savez must not append '.npz'
        np.savez(f, **arrays)
    return path


def load_weights(path) -> dict:
    """The checked arrays of a weight file (any ``arch``)."""
    arrays = read_npz(path)
    arch = _arch_of(arrays, path)
    if arch in ALEXNET_VARIANTS:
        check_arrays(arrays, alexnet_shapes(arch), path, arch)
    else:
        check_small_arrays(arrays, path)
    _check_norm(arrays, path)
    return arrays


def load_extractor(path) -> CNNExtractor:
    """A :class:`CNNExtractor` from a weight file (AlexNet or hmmgait's small CNN)."""
    import json
    arrays = load_weights(path)
    side = Path(path).with_suffix(".json")
    info = {"source": str(path)}
    if side.is_file():                 # the training report written by save_extractor
        try:
            info.update(json.loads(side.read_text()))
        except json.JSONDecodeError as exc:
            raise ModelFileError(f"{side}: not valid JSON ({exc})") from None
    if str(arrays["arch"]) in ALEXNET_VARIANTS:
        ext = alexnet_extractor(arrays, path)
        ext.info.update(info)
        return ext
    return small_extractor(arrays, path, info=info)


def save_extractor(extractor: CNNExtractor, path) -> Path:
    """Write ``extractor`` as weight file ``path`` (+ ``path`` with .json: its info)."""
    import json
    p = save_weights(path, extractor.weight_arrays())
    info = {"arch": extractor.arch, "input_size": list(extractor.input_size),
            "weights": p.name, "sha1": extractor.fingerprint(), **(extractor.info or {})}
    p.with_suffix(".json").write_text(json.dumps(info, indent=1, default=str))
    return p
