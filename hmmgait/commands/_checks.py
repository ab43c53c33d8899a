"""Argument checks shared by the subcommands: bad input fails before any
slow work, with one line naming the argument and what was expected.

The ``*_arg`` functions are argparse ``type=`` callables (they raise
``argparse.ArgumentTypeError``, whose message argparse prints); the others
raise :class:`~hmmgait.errors.HmmgaitError` from ``run``.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from hmmgait.errors import HmmgaitError

N_LABELS = 64


def label_arg(text: str) -> int:
    """An integer MATLAB state label (``--init-label``); the range is checked
    by :func:`check_label` in ``run`` (an out-of-range label is a run error)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a MATLAB label 1…{N_LABELS} "
                                         f"(label 37 = P5 V5), got {text!r}") from None


def check_label(value, flag: str = "--init-label", n: int = N_LABELS) -> None:
    if value is not None and not 1 <= value <= n:
        raise HmmgaitError(f"{flag} must be a MATLAB label 1…{n} (label 37 = P5 V5), "
                           f"got {value}")


def roi_arg(text: str):
    """``X,Y,W,H`` (MATLAB imcrop rectangle, 1-based) with W, H > 0."""
    parts = text.split(",")
    try:
        vals = [float(v) for v in parts]
    except ValueError:
        vals = None
    if vals is None or len(vals) != 4:
        raise argparse.ArgumentTypeError(f"expected four numbers X,Y,W,H (MATLAB imcrop "
                                         f"rectangle, 1-based pixels), got {text!r}")
    if not all(v == v and abs(v) != float("inf") for v in vals) or vals[2] <= 0 or vals[3] <= 0:
        raise argparse.ArgumentTypeError(f"width W and height H must be > 0 pixels, got {text!r}")
    return tuple(int(v) if v == int(v) else v for v in vals)


def _first_existing(p: Path) -> Path:
    p = p.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_writable_parent(path: Path, flag: str) -> None:
    anc = _first_existing(path.parent)
    if not anc.is_dir():
        raise HmmgaitError(f"{flag} {path}: cannot create it, {anc} is a file, not a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise HmmgaitError(f"{flag} {path}: cannot write into {anc} (permission denied)")


def output_file(path, flag: str, image: bool = False) -> None:
    """Fail early if ``path`` cannot be written as a file (missing parents are created later)."""
    p = Path(path)
    if p.is_dir():
        raise HmmgaitError(f"{flag} {p}: is a folder, expected a file name")
    if image and p.suffix:
        from matplotlib.backend_bases import FigureCanvasBase

        formats = FigureCanvasBase.get_supported_filetypes()
        if p.suffix[1:].lower() not in formats:
            raise HmmgaitError(f"{flag} {p}: unsupported image format {p.suffix!r} (expected "
                               f"one of {', '.join('.' + f for f in sorted(formats))})")
    if p.exists():
        if not os.access(p, os.W_OK):
            raise HmmgaitError(f"{flag} {p}: file is not writable (permission denied)")
        return
    _check_writable_parent(p, flag)


def output_folder(path, flag: str) -> None:
    """Fail early if ``path`` cannot be (created and) written as a folder."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise HmmgaitError(f"{flag} {p}: exists and is not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise HmmgaitError(f"{flag} {p}: folder is not writable (permission denied)")
        return
    _check_writable_parent(p, flag)


def input_folder(path, flag: str, expected: str) -> Path:
    """``path`` must be an existing folder; ``expected`` says what it should hold."""
    p = Path(path)
    if not p.exists():
        raise HmmgaitError(f"{flag} {p}: folder not found (expected {expected})")
    if not p.is_dir():
        raise HmmgaitError(f"{flag} {p}: is a file, expected a folder ({expected})")
    return p


def decoder_configs(decoders, options: dict | None = None, *, names_flag: str = "--decoders",
                    flag: str = "--decoder-option", seed: int | None = None) -> list:
    """The commands' one place that builds decoder configurations: one frozen
    configuration per name in ``decoders``, from ``options`` (``{name: {option:
    value}}``, as :func:`parse_decoder_options` reads ``--decoder-option``) and
    the run's ``seed`` (:func:`hmmgait.decode.registry.run_config`: it reaches
    the decoders that draw random numbers unless an option sets it).

    Everything fails here, before any slow work, with one line naming the flag:
    an unknown decoder (``names_flag``), options for a decoder not run, an
    unknown option or a bad value (each configuration checks its own fields).
    What the library receives is the configurations; it never sees the options.
    """
    from hmmgait.decode import registry

    options = dict(options or {})
    for name in decoders:
        try:
            registry.get(name)                  # unknown names fail before any work
        except ValueError as exc:
            raise HmmgaitError(f"{names_flag}: {exc}") from None
    for name, opts in options.items():
        if name not in decoders:
            raise HmmgaitError(f"{flag} {name}.{next(iter(opts))}: decoder {name!r} "
                               f"is not among the decoders run ({', '.join(decoders)})")
    configs = []
    for name in decoders:
        try:
            configs.append(registry.run_config(name, options.get(name, {}), seed=seed))
        except HmmgaitError as exc:
            raise HmmgaitError(f"{flag} for {name}: {exc}") from None
    return configs


def segment_params(args):
    """:class:`~hmmgait.vision.segment.SegmentParams` from ``--roi`` / ``--threshold``
    (the authors' defaults for what is not given)."""
    from hmmgait.vision.segment import SegmentParams
    kw = {}
    if args.roi is not None:
        kw["roi"] = args.roi
    if args.threshold is not None:
        kw["threshold"] = args.threshold
    return SegmentParams(**kw)


def parse_decoder_options(items) -> dict:
    """``["beam.width=4", "hmm-lag.lag=10"]`` → ``{"beam": {"width": 4}, …}``."""
    out: dict = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        name, dot, opt = key.rpartition(".")
        if not sep or not dot or not name or not opt:
            raise ValueError(f"--decoder-option must look like DECODER.NAME=VALUE, got {item!r}")
        try:
            parsed = json.loads(value)
        except json.JSONDecodeError:
            parsed = value
        out.setdefault(name, {})[opt] = parsed
    return out


def parse_list(text: str | None, name: str, cast=str):
    if text is None:
        return None
    items = [t.strip() for t in str(text).split(",") if t.strip()]
    if not items:
        raise ValueError(f"{name} must be a comma-separated list, got {text!r}")
    try:
        return [cast(t) for t in items]
    except ValueError:
        raise ValueError(f"{name}: cannot read {text!r} as a list of {cast.__name__}") from None


def check_decode_numbers(args) -> None:
    """``decode``'s numeric arguments (also for a collection), before any bank loads."""
    import numpy as np

    check_label(args.init_label)
    if args.threshold is not None and not 0.0 <= args.threshold <= 1.0:
        raise HmmgaitError(f"--threshold must be an im2bw level in [0, 1], got {args.threshold:g}")
    if not (np.isfinite(args.step) and args.step > 0):
        raise HmmgaitError(f"--step must be a positive trajectory step length, got {args.step:g}")
    if args.elevation is not None and not (np.isfinite(args.elevation)
                                           and -89.0 < args.elevation < 89.0):
        raise HmmgaitError(f"--elevation must be a camera elevation in (−89°, 89°), got "
                           f"{args.elevation:g}")
    cam = {k: getattr(args, k, None) for k in ("camera_height", "camera_elevation", "hfov")}
    if any(v is not None for v in cam.values()):
        from hmmgait.path.camera import GroundCamera
        elev = cam["camera_elevation"] if cam["camera_elevation"] is not None else args.elevation
        try:                                # the path's camera model (run/ground.py)
            GroundCamera.from_view(640, 480, hfov_deg=cam["hfov"], elevation_deg=elev,
                                   height_m=cam["camera_height"])
        except ValueError as exc:
            raise HmmgaitError(str(exc)) from None
