"""The small CNN hmmgait trains itself, used as a fixed feature extractor.

ImageNet AlexNet weights cannot be downloaded here, so hmmgait ships the
paper's *transfer-learning recipe* with a network it trains on its own
synthetic data: a 4-convolution CNN trained (optax, seeded) to classify
the 64 states from the person's RGB crop, whose penultimate layer
(``fc1``, 256 values after ReLU) is then frozen and feeds the
one-versus-all ECOC SVMs exactly as AlexNet's fc7 does in the paper.

Architecture (``arch = "small-v1"``), input 64×64 RGB:

=======  ==========================================  ============
layer    operation                                   output
=======  ==========================================  ============
conv1    5×5, 16 channels, pad 2, ReLU, max-pool 2   16×32×32
conv2    3×3, 32, pad 1, ReLU, max-pool 2            32×16×16
conv3    3×3, 64, pad 1, ReLU, max-pool 2            64×8×8
conv4    3×3, 64, pad 1, ReLU, max-pool 2            64×4×4
fc1      1024 → 256, ReLU  (the features)            256
fc2      256 → 64 (state logits; training only)      64
=======  ==========================================  ============

The weight file has the layout of :mod:`hmmgait.vision.cnn` (``convK.*``,
``fc1.*``, ``fc2.*``, ``arch``, ``mean``, ``std``) plus ``train_states``
(the class count, for checking) — .npz, and a JSON sidecar with the
training report.  No pickle.
"""
from __future__ import annotations

import time

import numpy as np

from hmmgait.errors import ModelFileError
from hmmgait.vision.cnn import CNNExtractor, check_arrays, set_layer_arrays

ARCH = "small-v1"
INPUT = (64, 64)
CONV = [(16, 3, 5, 2), (32, 16, 3, 1), (64, 32, 3, 1), (64, 64, 3, 1)]   # out, in, k, pad
N_FEATURES = 256
N_CLASSES = 64
SMALL_LAYERS = {**{f"conv{k}": (lambda m, i=k - 1: m.convs[i]) for k in range(1, 5)},
                "fc1": lambda m: m.fc1, "fc2": lambda m: m.fc2}


def small_shapes(n_classes: int = N_CLASSES) -> dict:
    shapes = {}
    for k, (o, i, ks, _) in enumerate(CONV, 1):
        shapes[f"conv{k}.weight"] = (o, i, ks, ks)
        shapes[f"conv{k}.bias"] = (o,)
    flat = CONV[-1][0] * (INPUT[0] // 16) * (INPUT[1] // 16)
    shapes.update({"fc1.weight": (N_FEATURES, flat), "fc1.bias": (N_FEATURES,),
                   "fc2.weight": (n_classes, N_FEATURES), "fc2.bias": (n_classes,)})
    return shapes


def check_small_arrays(arrays: dict, source) -> None:
    # the class count is read from fc2 itself (a network may be trained on views only)
    n = np.shape(arrays["fc2.bias"])[0] if "fc2.bias" in arrays else N_CLASSES
    check_arrays(arrays, small_shapes(int(n)), source, ARCH)


def _build():
    import equinox as eqx
    import jax

    class SmallCNN(eqx.Module):
        """(3, 64, 64) normalised RGB → (256,) features; :meth:`logits` for training."""

        convs: list
        fc1: eqx.nn.Linear
        fc2: eqx.nn.Linear

        def __init__(self, n_classes: int = N_CLASSES, *, key):
            keys = jax.random.split(key, len(CONV) + 2)
            self.convs = [eqx.nn.Conv2d(i, o, k, padding=p, key=kk)
                          for (o, i, k, p), kk in zip(CONV, keys)]
            flat = CONV[-1][0] * (INPUT[0] // 16) * (INPUT[1] // 16)
            self.fc1 = eqx.nn.Linear(flat, N_FEATURES, key=keys[-2])
            self.fc2 = eqx.nn.Linear(N_FEATURES, n_classes, key=keys[-1])

        def __call__(self, x):
            pool = eqx.nn.MaxPool2d(2, 2)
            for conv in self.convs:
                x = pool(jax.nn.relu(conv(x)))
            return jax.nn.relu(self.fc1(x.reshape(-1)))

        def logits(self, x):
            return self.fc2(self(x))

    return SmallCNN


_CLASS = None


def SmallCNN(n_classes: int = N_CLASSES, *, key):          # noqa: N802 — class factory
    global _CLASS
    if _CLASS is None:
        _CLASS = _build()
    return _CLASS(n_classes, key=key)


def small_extractor(arrays: dict, source="<arrays>", info: dict | None = None) -> CNNExtractor:
    """A :class:`CNNExtractor` over a small-CNN weight file's arrays."""
    from hmmgait.vision.cnn import skeleton
    if str(arrays.get("arch")) != ARCH:
        raise ModelFileError(f"{source}: arch {arrays.get('arch')!r} is not {ARCH!r}")
    check_small_arrays(arrays, source)
    n = int(np.shape(arrays["fc2.bias"])[0])
    model = set_layer_arrays(skeleton(SmallCNN, n), arrays, SMALL_LAYERS)
    return CNNExtractor(model, ARCH, INPUT, np.asarray(arrays["mean"], float),
                        np.asarray(arrays["std"], float),
                        info=dict(info or {"source": str(source)}), batch_size=128)


def _augment(key, x):
    """Random shift (±4 px, edge-replicated) and brightness/contrast jitter of one
    (3, H, W) normalised crop: the test subjects differ in build, clothes and
    where the box lands."""
    import jax
    import jax.numpy as jnp
    k1, k2, k3 = jax.random.split(key, 3)
    pad = 4
    xp = jnp.pad(x, ((0, 0), (pad, pad), (pad, pad)), mode="edge")
    dy, dx = jax.random.randint(k1, (2,), 0, 2 * pad + 1)
    x = jax.lax.dynamic_slice(xp, (0, dy, dx), x.shape)
    gain = jax.random.uniform(k2, (), minval=0.8, maxval=1.2)
    bias = jax.random.uniform(k3, (3, 1, 1), minval=-0.2, maxval=0.2)
    return x * gain + bias


def train_small_cnn(crops: np.ndarray, states: np.ndarray, *, seed: int = 0, epochs: int = 15,
                    batch_size: int = 64, learning_rate: float = 2e-3,
                    weight_decay: float = 1e-4, n_classes: int = N_CLASSES,
                    log=print) -> CNNExtractor:
    """Train the small CNN on person crops; return it as a frozen extractor.

    Parameters
    ----------
    crops : (N, 64, 64, 3) uint8 RGB (:meth:`CNNExtractor.crop_rgb` / :func:`person_crop`)
    states : (N,) int 0-based states (the classification target)
    seed : int — initialisation, batch order and augmentation: same seed, same weights
    epochs, batch_size, learning_rate, weight_decay : AdamW with a cosine schedule

    Returns
    -------
    CNNExtractor whose ``info`` holds the training report (loss and accuracy
    per epoch on the training crops, seconds).
    """
    import equinox as eqx
    import jax
    import jax.numpy as jnp
    import optax

    crops = np.asarray(crops)
    y = np.asarray(states, np.int64)
    if crops.ndim != 4 or crops.shape[1:] != INPUT + (3,) or crops.dtype != np.uint8:
        raise ValueError(f"crops must be (N, {INPUT[0]}, {INPUT[1]}, 3) uint8, got "
                         f"{crops.dtype} {crops.shape}")
    if len(y) != len(crops) or len(y) < batch_size:
        raise ValueError(f"need ≥ {batch_size} crops with one state each, got {len(crops)} "
                         f"crops and {len(y)} states")
    if y.min() < 0 or y.max() >= n_classes:
        raise ValueError(f"states must be in 0…{n_classes - 1}")
    t0 = time.perf_counter()
    x01 = crops.astype(np.float32) / 255.0
    mean = x01.mean(axis=(0, 1, 2)).astype(np.float64)
    std = x01.std(axis=(0, 1, 2)).astype(np.float64) + 1e-3
    X = jnp.asarray(np.transpose((x01 - mean) / std, (0, 3, 1, 2)), jnp.float32)
    Y = jnp.asarray(y, jnp.int32)
    del x01

    key = jax.random.PRNGKey(int(seed))
    key, kinit = jax.random.split(key)
    model = SmallCNN(n_classes, key=kinit)
    steps_per_epoch = len(y) // batch_size
    sched = optax.cosine_decay_schedule(learning_rate, max(1, int(epochs) * steps_per_epoch))
    opt = optax.adamw(sched, weight_decay=weight_decay)
    state = opt.init(eqx.filter(model, eqx.is_array))

    def loss_fn(m, xb, yb):
        logits = jax.vmap(m.logits)(xb)
        loss = optax.softmax_cross_entropy_with_integer_labels(logits, yb).mean()
        return loss, jnp.mean(jnp.argmax(logits, 1) == yb)

    @eqx.filter_jit
    def step(m, s, idx, k):
        xb = jax.vmap(_augment)(jax.random.split(k, idx.shape[0]), X[idx])
        (loss, acc), g = eqx.filter_value_and_grad(loss_fn, has_aux=True)(m, xb, Y[idx])
        upd, s = opt.update(g, s, eqx.filter(m, eqx.is_array))
        return eqx.apply_updates(m, upd), s, loss, acc

    rng = np.random.default_rng(int(seed))
    history = []
    for ep in range(int(epochs)):
        order = rng.permutation(len(y))
        losses, accs = [], []
        for b in range(steps_per_epoch):
            key, kb = jax.random.split(key)
            idx = jnp.asarray(order[b * batch_size:(b + 1) * batch_size])
            model, state, loss, acc = step(model, state, idx, kb)
            losses.append(float(loss))
            accs.append(float(acc))
        history.append({"epoch": ep + 1, "loss": float(np.mean(losses)),
                        "train_accuracy": float(np.mean(accs))})
        if (ep + 1) % 5 == 0 or ep == 0:
            log(f"[cnn] epoch {ep + 1}/{epochs}: loss {history[-1]['loss']:.3f}, "
                f"training accuracy {100 * history[-1]['train_accuracy']:.1f} % "
                f"({time.perf_counter() - t0:.0f} s)")
    seconds = time.perf_counter() - t0
    info = {"trained_by": "hmmgait.vision.cnn_small.train_small_cnn", "seed": int(seed),
            "epochs": int(epochs), "batch_size": int(batch_size),
            "learning_rate": float(learning_rate), "weight_decay": float(weight_decay),
            "n_samples": int(len(y)), "seconds_train": seconds, "history": history}
    return CNNExtractor(model, ARCH, INPUT, mean, std, info=info, batch_size=128)
