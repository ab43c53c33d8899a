"""``hmmgait evaluate``: decoders side by side on synthetic scenarios."""
from __future__ import annotations

import json
import math
from pathlib import Path

from hmmgait.commands._checks import (check_label, decoder_configs, input_folder, label_arg,
                                      output_file, output_folder, parse_decoder_options,
                                      parse_list)
from hmmgait.errors import HmmgaitError
from hmmgait.evaluation.tables import results_table
from hmmgait.sweep.args import add_sweep_arguments, sweep_arguments


def help_epilog() -> str:
    """The scenarios and decoders, one line each (``evaluate --help``)."""
    import textwrap

    from hmmgait.decode import registry
    from hmmgait.synth.scenarios import SCENARIOS

    def block(title, items):
        width = max(len(k) for k, _ in items) + 2
        lines = [title]
        for k, text in items:
            wrapped = textwrap.wrap(text, 96 - width - 2) or [""]
            lines.append(f"  {k.ljust(width)}{wrapped[0]}")
            lines += [" " * (width + 2) + w for w in wrapped[1:]]
        return "\n".join(lines)

    scen = []
    for name, spec in SCENARIOS.items():
        h = spec.heights
        hs = "" if h == (None,) else f" [h = {', '.join(f'{x:g}' for x in h)} m]"
        scen.append((name, f"{spec.description}; {spec.n_frames} frames{hs}"))
    decs = [(n, registry.describe(n)) for n in registry.available()]
    return (block("scenarios (--scenario):", scen) + "\n\n" + block("decoders (--decoders):", decs)
            + "\n\nMetrics and report columns: docs/metrics.md in the repository.")


def add_arguments(p):
    import argparse
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = help_epilog()
    p.add_argument("--scenario", help="scenario name(s), comma-separated (listed below); "
                   "optional with --motion")
    p.add_argument("--motion", help="recorded walk(s) to score like a scenario: .npz motion "
                   "file(s) with 'joints' (T, 13, 3) and 'fps', comma-separated")
    p.add_argument("--distance", type=float, default=30.0, help="with --motion: ground distance "
                   "(m) of the hovering camera south of the path's centre (default 30)")
    p.add_argument("--motion-cue", type=float, default=0.0, metavar="KAPPA",
                   help="add view evidence from how the person moves in the image (towards "
                   "the camera = down the image), concentration KAPPA (e.g. 1; default 0 = off); "
                   "for a hovering camera")
    p.add_argument("--control", action="store_true", help="with --motion: also score the "
                   "same-path control (the parametric walker on the recording's own path and "
                   "timing), to separate the cost of real motion from the cost of the path")
    p.add_argument("--height", help="camera height(s) in m, comma-separated (s2: 10,20,30,40)")
    p.add_argument("--seed", type=int, default=0, help="scenario seed (default 0)")
    add_sweep_arguments(p, seeds=None, seeds_help="several scenario seeds, comma-separated "
                        "(e.g. 0,1,2; overrides --seed): one run per scenario × height × seed")
    p.add_argument("--no-cache", action="store_true", help="run every scenario again instead "
                   "of reusing the cached results of an identical earlier run")
    p.add_argument("--frames", type=int, help="render only the first N frames (quick runs)")
    p.add_argument("--models", help="model folder from `hmmgait train` (default: the bank "
                   "trained on the built-in train preset, cached)")
    p.add_argument("--features", choices=("hog", "cnn"), default="hog",
                   help="features (default hog; cnn: the RGB crop through the CNN the "
                   "--models folder holds, or the built-in small CNN's default bank)")
    p.add_argument("--decoders", help="comma-separated decoder names (default: all)")
    p.add_argument("--perspective", choices=["on", "off"], default="off",
                   help="undo vertical perspective distortion before segmentation")
    p.add_argument("--init-label", type=label_arg, metavar="L", help="start every decoder from this MATLAB "
                   "label (e.g. a wrong one, to measure recovery)")
    p.add_argument("--decoder-option", action="append", metavar="DECODER.NAME=VALUE",
                   help="pass an option to one decoder, e.g. beam.width=4 (repeatable)")
    p.add_argument("--json", help="write the report to this file (JSON; format: docs/formats.md)")
    p.add_argument("--out", help="folder for per-decoder CSVs and comparison plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args) -> int:
    from hmmgait.decode import registry
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
    from hmmgait.sweep.evaluate import Evaluation, report, run_evaluation

    scenarios = parse_list(args.scenario, "--scenario") or []
    motions = parse_list(getattr(args, "motion", None), "--motion") or []
    if not scenarios and not motions:
        raise HmmgaitError("give --scenario NAME[,NAME…] and/or --motion FILE.npz[,FILE…]")
    if not (math.isfinite(args.motion_cue) and args.motion_cue >= 0):
        raise HmmgaitError(f"--motion-cue must be a number ≥ 0, got {args.motion_cue:g}")
    if getattr(args, "control", False) and not motions:
        raise HmmgaitError("--control needs --motion (it is the same-path control of a recording)")
    if motions and not (math.isfinite(args.distance) and args.distance > 0):
        raise HmmgaitError(f"--distance must be a positive number of metres, got {args.distance:g}")
    for m in motions:
        _check_motion(m)
    heights = parse_list(args.height, "--height", float) or [None]
    decoders = parse_list(args.decoders, "--decoders") or registry.available()
    options = parse_decoder_options(args.decoder_option)
    # the configurations every run decodes with (the sweep's tasks and --out: the
    # decoders' seed 0, as evaluate_task's decoder_seed)
    configs = decoder_configs(decoders, options, seed=0)
    _check_scenarios(scenarios, heights, args.frames)
    check_label(args.init_label)
    if args.json:
        output_file(args.json, "--json")
    if args.out:
        output_folder(args.out, "--out")
    if args.models is not None:
        input_folder(args.models, "--models", "a bank saved by `hmmgait train`")
    sweep = sweep_arguments(args)
    seeds = sweep["seeds"] or [args.seed]
    if args.dask is not None and motions and not scenarios:
        raise HmmgaitError("--dask runs scenario runs; --motion runs in this process")
    ev = Evaluation(
        scenarios=tuple(scenarios), motions=tuple(motions), heights=tuple(heights),
        seeds=tuple(seeds), configs=tuple(configs),
        # a recording's run: the decoders take its seed
        motion_configs=tuple(decoder_configs(decoders, options, seed=seeds[0])) if motions
        else None,
        init_label=args.init_label,
        init_state=None if args.init_label is None else SS.from_label(args.init_label),
        frames=args.frames, perspective=args.perspective,
        features=getattr(args, "features", "hog"),
        models=None if args.models is None else str(Path(args.models).resolve()),
        motion_cue=float(args.motion_cue), distance=args.distance,
        control=bool(getattr(args, "control", False)), workers=sweep["workers"],
        dask=args.dask, resume=not args.no_cache, out=args.out,
        progress=not args.no_progress)
    records = run_evaluation(ev)
    print(results_table(records))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        from hmmgait.util.atomic import write_text
        write_text(args.json, json.dumps(report(records), indent=1))
        print(f"report: {args.json}")
    return 0


def _check_scenarios(scenarios, heights, frames) -> None:
    """Names, heights and frame count before the (possibly long) bank training."""
    from hmmgait.synth.scenarios import SCENARIOS

    for scen in scenarios:
        if scen not in SCENARIOS:
            raise HmmgaitError(f"--scenario: unknown scenario {scen!r}; choose from "
                               f"{', '.join(SCENARIOS)} (see hmmgait evaluate --help)")
    for h in heights:
        if h is not None and not (math.isfinite(h) and h > 0):
            raise HmmgaitError(f"--height must be a positive number of metres, got {h:g}")
    if frames is not None and frames < 1:
        raise HmmgaitError(f"--frames must be ≥ 1, got {frames}")


def _check_motion(path) -> None:
    """A motion file is read (and refused with its name) before the bank is trained."""
    from hmmgait.synth.motion import load_motion
    if not Path(path).is_file():
        raise HmmgaitError(f"--motion: no such file {path} (expected an .npz with 'joints' "
                           f"(T, 13, 3) and 'fps')")
    load_motion(path)
