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

# the architecture, its weight layout and its extractor are in cnn.py (beside AlexNet's),
# so that cnn.py reads every weight file without importing this module
from hmmgait.vision.cnn import (CNNExtractor, SMALL_ARCH as ARCH, SMALL_CONV as CONV,  # noqa: F401
                                SMALL_INPUT as INPUT, SMALL_LAYERS, SMALL_N_CLASSES as N_CLASSES,
                                SMALL_N_FEATURES as N_FEATURES, SmallCNN, check_small_arrays,
                                small_extractor, small_shapes)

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
