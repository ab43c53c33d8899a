"""``hmmgait repro``: the paper's Tables 1–3 (and figures) on our scenarios, ours beside the paper's.

The work is in the top-level ``paper_repro`` package (one script per table
and figure), which stands above hmmgait and is never imported by it: this
command checks the arguments and runs ``paper_repro/run.py`` as a script
(:func:`runpy.run_module`), calling its ``run_from_args``.
"""
from __future__ import annotations

from hmmgait.commands._checks import output_folder
from hmmgait.errors import HmmgaitError
from hmmgait.sweep.args import add_sweep_arguments, sweep_arguments

#: the script this command runs (beside hmmgait/ in a checkout; installed with the package)
SCRIPT = "paper_repro.run"


def add_arguments(p):
    p.add_argument("--out", default="hmmgait-repro",
                   help="output folder: repro.json, repro.md, figures/ (default ./hmmgait-repro)")
    p.add_argument("--quick", action="store_true",
                   help="smoke run: one seed, 40 frames per cell, every table row and decoder "
                        "(the CNN column only if the CNN bank is already cached)")
    add_sweep_arguments(p, seeds_help="scenario seeds (subjects) to average over (default 0,1,2)")
    p.add_argument("--no-figures", action="store_true", help="tables and findings only")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def _script() -> dict:
    """The namespace of ``paper_repro/run.py``, run as a script."""
    import runpy

    try:
        return runpy.run_module(SCRIPT)
    except ImportError as exc:
        if exc.name not in ("paper_repro", SCRIPT):
            raise
        raise HmmgaitError("hmmgait repro needs the paper_repro scripts (in the source "
                           "checkout, next to hmmgait/; installed with the package)") from None


def run(args) -> int:
    sweep_arguments(args)                   # bad --seeds/--workers/--dask fail before any work
    output_folder(args.out, "--out")
    return int(_script()["run_from_args"](args) or 0)
