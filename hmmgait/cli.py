"""``hmmgait`` command line (DESIGN.md, "Commands").

Each subcommand lives in ``hmmgait/commands/<name>.py`` with two functions:
``add_arguments(parser)`` and ``run(args) -> int``.  A command whose module
does not exist yet says so and exits 2 instead of pretending to work.
Bad input (``ValueError``, ``OSError``) and usage errors are reported as one
line naming what was wrong (exit 2); ``--debug`` shows the traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = {
    "demo": "the main job: synthesise, train, decode and evaluate on the built-in benchmark",
    "synth": "render a synthetic aerial gait video with ground truth",
    "train": "train the classifier bank (C64 + 64 C4) on labelled silhouettes",
    "score": "score a video once with a classifier bank (for decode --scores)",
    "decode": "decode a video / image folder / synth folder into poses, views and a path",
    "evaluate": "compare decoders on synthetic scenarios against ground truth",
    "repro": "the paper's Tables 1-3 side by side with ours",
    "bench": "throughput and cost benchmarks (JSON)",
    "convert": "convert published AlexNet weights (torchvision, Caffe) to hmmgait's CNN .npz",
}


def _module(name: str):
    try:
        return importlib.import_module(f"hmmgait.commands.{name}")
    except ModuleNotFoundError as exc:
        if exc.name == f"hmmgait.commands.{name}":
            return None
        raise


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose usage errors are one line (exit 2) pointing at --help."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hmmgait", description="hmmgait: gait pose, viewpoint and path from monocular (aerial) video")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, help_text in COMMANDS.items():
        mod = _module(name)
        p = sub.add_parser(name, help=help_text if mod else f"{help_text} (not yet available)",
                           description=help_text)
        if mod is not None:
            mod.add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    mod = _module(args.command)
    if mod is None:
        print(f"hmmgait {args.command}: not yet available in this version", file=sys.stderr)
        return 2
    if extra:
        parser.error(f"unrecognised arguments: {' '.join(extra)}")
    try:
        return int(mod.run(args) or 0)
    except (ValueError, FileNotFoundError, NotADirectoryError, IsADirectoryError) as exc:
        if args.debug:
            raise
        print(f"hmmgait {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:               # e.g. permission denied, a file where a folder goes
        if args.debug:
            raise
        what = f"{exc.filename}: {exc.strerror}" if exc.filename and exc.strerror else str(exc)
        print(f"hmmgait {args.command}: error: {what}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hmmgait {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
