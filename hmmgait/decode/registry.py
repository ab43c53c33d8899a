"""Decoders by name (DESIGN.md: ``c64``, ``dcs``, ``hmm-viterbi`` …).

:data:`DECODERS` is the one table: each name maps to a configuration class
(:mod:`hmmgait.decode.base`) and the fields the name fixes (``"hmm-viterbi"`` →
``HMM(mode="viterbi")``); what scores a decoder needs is declared by its
configuration (``needs``), never read from its name.
:func:`config` builds a configuration from options (unknown ones are refused
with the list of the decoder's fields; values are checked by the class);
:func:`decode` builds one and runs it.
"""
from __future__ import annotations

import dataclasses
import json

from hmmgait.decode.base import DecoderConfig
from hmmgait.decode.cadence import Cadence
from hmmgait.decode.conditional import Beam, Conditional
from hmmgait.decode.dcs import C64, DCS
from hmmgait.decode.hmm import HMM
from hmmgait.decode.particle.discrete import ParticleFilter
from hmmgait.decode.particle.heading import HeadingFilter, HeadingSmoother
from hmmgait.errors import HmmgaitError

#: name → (configuration class, the fields the name fixes), in DESIGN.md's order;
#: the one list of decoders (a new decoder is one row here)
DECODERS: dict[str, tuple[type, dict]] = {
    "c64": (C64, {}),
    "dcs": (DCS, {}),
    "hmm-viterbi": (HMM, {"mode": "viterbi"}),
    "hmm-smooth": (HMM, {"mode": "smooth"}),
    "hmm-filter": (HMM, {"mode": "filter"}),
    "hmm-lag": (HMM, {"mode": "lag"}),
    "cond-viterbi": (Conditional, {"mode": "viterbi"}),
    "cond-smooth": (Conditional, {"mode": "smooth"}),
    "beam": (Beam, {}),
    "pf": (ParticleFilter, {}),
    "pf-heading": (HeadingFilter, {}),
    "pf-heading-lag": (HeadingSmoother, {}),
    "cadence-viterbi": (Cadence, {"mode": "viterbi"}),
    "cadence-smooth": (Cadence, {"mode": "smooth"}),
    "cadence-lag": (Cadence, {"mode": "lag"}),
}
DECODER_NAMES = tuple(DECODERS)

#: one line per decoder (``decode --help``, ``evaluate --help``)
DESCRIPTIONS: dict[str, str] = {
    "c64": "per-frame C64, no temporal model",
    "dcs": "the paper's Algorithm 1: C64 (or --init-label) first, then the C4 of the previous "
           "state (reentry=auto: C64 re-entry when the C4 margin collapses)",
    "hmm-viterbi": "masked HMM on calibrated C64 posteriors, most likely path",
    "hmm-smooth": "masked HMM, per-frame smoothed posteriors (offline)",
    "hmm-filter": "masked HMM, filtered posteriors (online, no look-ahead)",
    "hmm-lag": "masked HMM, fixed-lag smoothing (online, 4/15 s late: 8 frames at 30 fps)",
    "cond-viterbi": "conditional model over the C4 bank (DCS's model, decoded exactly) + C64",
    "cond-smooth": "conditional model over the C4 bank, smoothed posteriors",
    "beam": "beam search of the conditional model (width 1 = DCS)",
    "pf": "particle filter over the 64 states",
    "pf-heading": "particle filter over phase, continuous heading and cadence (smooth path)",
    "pf-heading-lag": "pf-heading reported ⅔ s late (20 frames at 30 fps) from its particles' ancestors "
                      "(decode's default: best on every table)",
    "cadence-viterbi": "cadence-aware exact HMM (Erlang pose durations), most likely path",
    "cadence-smooth": "cadence-aware exact HMM, smoothed posteriors and a cadence estimate",
    "cadence-lag": "cadence-aware exact HMM, fixed-lag smoothing (online, 2/15 s late: 4 "
                   "frames at 30 fps)",
}


def describe(name: str) -> str:
    """One line about decoder ``name``."""
    get(name)
    return DESCRIPTIONS[name]


def available() -> list[str]:
    """Decoder names, in DESIGN.md's order."""
    return list(DECODER_NAMES)


def get(name: str) -> type:
    """The configuration class of decoder ``name`` (``ValueError`` if unknown)."""
    if name not in DECODERS:
        raise ValueError(f"unknown decoder {name!r}; available: {', '.join(available())}")
    return DECODERS[name][0]


def needs(decoder, options: dict | None = None) -> frozenset:
    """The scores a decoder may ask for (``{"c64"}``, ``{"c64", "c4"}``): what its
    configuration declares (``needs``, which may depend on its fields, e.g.
    ``cadence-* c4_weight=3`` needs the C4s); ``decoder`` is a configuration or
    a registry name (with its ``options``)."""
    if isinstance(decoder, DecoderConfig):
        if options:
            raise ValueError("give options or a ready configuration, not both")
        return decoder.needs
    return config(decoder, **dict(options or {})).needs


def options_of(name: str) -> list[str]:
    """The option names decoder ``name`` accepts."""
    cls, fixed = get(name), DECODERS[name][1]
    hidden = set(fixed) | set(getattr(cls, "hidden_fields", {}).get(fixed.get("mode"), ()))
    return [f for f in cls.field_names() if f not in hidden]


def config(name: str, **options):
    """Configuration of decoder ``name`` from its options.

    Raises :class:`~hmmgait.errors.HmmgaitError` naming the bad option and
    listing the decoder's options, or the class's own message for a bad value.
    """
    cls = get(name)
    fixed = DECODERS[name][1]
    allowed = options_of(name)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise HmmgaitError(f"decoder {name!r} got unknown option(s) {unknown}; its options are "
                           f"{allowed}")
    return cls(**fixed, **options)


def spec(cfg) -> tuple[str, dict]:
    """``(name, options)`` of a configuration: its registry name and the options
    set away from that name's defaults, so that ``config(name, **options) == cfg``.
    This is how a configuration crosses a JSON boundary (a sweep task's
    arguments, a collection's cache key) and only there; everywhere else the
    configuration itself travels.

    Raises :class:`~hmmgait.errors.HmmgaitError` for an option that JSON
    cannot carry (an array, a :class:`Transitions`): run such a configuration
    in this process.
    """
    name = cfg.name
    default = config(name)
    options = {}
    for f in options_of(name):
        v, d = getattr(cfg, f), getattr(default, f)
        if v is d or (type(v) is type(d) and v == d):
            continue
        options[f] = v
    try:
        json.dumps(options)
    except TypeError:
        raise HmmgaitError(f"decoder {name!r}: options {sorted(options)} cannot be sent to a "
                           f"task as JSON (arrays or objects): run it in this process") from None
    return name, options


def with_source_rate(cfg, fps):
    """``cfg`` with the source's frame rate where the decoder uses one and was
    not told another."""
    if fps is None or not any(f.name == "fps" for f in dataclasses.fields(cfg)):
        return cfg
    return cfg if cfg.fps is not None else dataclasses.replace(cfg, fps=float(fps))


def run_config(decoder, options: dict | None = None, *, seed=None, fps=None):
    """The configuration a run decodes with — the one place where a run's seed and
    the source's frame rate reach a decoder: ``decoder`` is a name (built from
    ``options``) or a ready configuration; ``seed`` goes to the decoders that
    draw random numbers unless an option sets it, ``fps`` to those that use the
    frame rate unless the configuration sets it."""
    if isinstance(decoder, DecoderConfig):
        if options:
            raise ValueError("give options or a ready configuration, not both")
        cfg = decoder
    else:
        opts = dict(options or {})
        if seed is not None and "seed" in options_of(decoder):
            opts.setdefault("seed", seed)
        cfg = config(decoder, **opts)
    return with_source_rate(cfg, fps)


def decode(name: str, scores, *, state_space=None, init_state=None, seed=None, fps=None,
           **options):
    """Run decoder ``name`` on a score source; returns a :class:`Decoding`.

    ``seed`` and ``fps`` as :func:`run_config`; ``state_space`` must match the scores'.
    """
    cfg = run_config(name, options, seed=seed, fps=fps)
    if state_space is not None and scores.state_space != state_space:
        raise HmmgaitError(f"scores use {scores.state_space}, the decoder was given "
                           f"{state_space}")
    return cfg.decode(scores, init_state=init_state)
