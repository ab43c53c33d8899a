"""Decoders by name (DESIGN.md: ``c64``, ``dcs``, ``hmm-viterbi`` …).

Each name maps to a configuration class (:mod:`hmmgait.decode.base`) and the
fields the name fixes (``"hmm-viterbi"`` → ``HMM(mode="viterbi")``).
:func:`config` builds a configuration from options (unknown ones are refused
with the list of the decoder's fields; values are checked by the class);
:func:`decode` builds one and runs it.
"""
from __future__ import annotations

import dataclasses

from hmmgait.errors import HmmgaitError

DECODER_NAMES = ("c64", "dcs", "hmm-viterbi", "hmm-smooth", "hmm-filter", "hmm-lag",
                 "cond-viterbi", "cond-smooth", "beam", "pf", "pf-heading", "pf-heading-lag",
                 "cadence-viterbi", "cadence-smooth", "cadence-lag")

_REGISTRY: dict[str, tuple[type, dict]] = {}


def register(name: str, cls: type, **fixed) -> None:
    """Make configuration class ``cls`` (with ``fixed`` fields) decoder ``name``."""
    if name in _REGISTRY and _REGISTRY[name] != (cls, fixed):
        raise ValueError(f"decoder {name!r} registered twice")
    _REGISTRY[name] = (cls, fixed)


def _load():
    # importing the decoder modules registers them (they import this module)
    from hmmgait.decode import cadence, conditional, dcs, hmm, particle  # noqa: F401


def available() -> list[str]:
    """Registered decoder names, in DESIGN.md's order."""
    _load()
    return [n for n in DECODER_NAMES if n in _REGISTRY] + sorted(set(_REGISTRY) - set(DECODER_NAMES))


def get(name: str) -> type:
    """The configuration class of decoder ``name`` (``ValueError`` if unknown)."""
    _load()
    if name not in _REGISTRY:
        raise ValueError(f"unknown decoder {name!r}; available: {', '.join(available())}")
    return _REGISTRY[name][0]


def options_of(name: str) -> list[str]:
    """The option names decoder ``name`` accepts."""
    get(name)
    cls, fixed = _REGISTRY[name]
    hidden = set(fixed) | set(getattr(cls, "hidden_fields", {}).get(fixed.get("mode"), ()))
    return [f for f in cls.field_names() if f not in hidden]


def config(name: str, **options):
    """Configuration of decoder ``name`` from its options.

    Raises :class:`~hmmgait.errors.HmmgaitError` naming the bad option and
    listing the decoder's options, or the class's own message for a bad value.
    """
    cls = get(name)
    _, fixed = _REGISTRY[name]
    allowed = options_of(name)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise HmmgaitError(f"decoder {name!r} got unknown option(s) {unknown}; its options are "
                           f"{allowed}")
    return cls(**fixed, **options)


def with_source_rate(cfg, fps):
    """``cfg`` with the source's frame rate where the decoder uses one and was
    not told another."""
    if fps is None or not any(f.name == "fps" for f in dataclasses.fields(cfg)):
        return cfg
    return cfg if cfg.fps is not None else dataclasses.replace(cfg, fps=float(fps))


def decode(name: str, scores, *, state_space=None, init_state=None, seed=None, fps=None,
           **options):
    """Run decoder ``name`` on a score source; returns a :class:`Decoding`.

    ``seed`` goes to the decoders that draw random numbers (ignored by the
    others), ``fps`` to those that use the frame rate (unless an option sets
    it); ``state_space`` must match the scores'.
    """
    cls = get(name)
    if seed is not None and "seed" in cls.field_names() and "seed" not in options:
        options["seed"] = seed
    cfg = with_source_rate(config(name, **options), fps)
    if state_space is not None and scores.state_space != state_space:
        raise HmmgaitError(f"scores use {scores.state_space}, the decoder was given "
                           f"{state_space}")
    return cfg.decode(scores, init_state=init_state)
