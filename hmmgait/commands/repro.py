"""``hmmgait repro``: the paper's Tables 1–3 (and figures) on our scenarios, ours beside the paper's.

The work is in the top-level ``paper_repro`` package (one script per table
and figure); this command checks the arguments and calls
:func:`paper_repro.run.run_repro`.
"""
from __future__ import annotations

from hmmgait.commands._checks import output_folder
from hmmgait.errors import HmmgaitError


def parse_seeds(text: str) -> list:
    """``"0,1,2"`` → ``[0, 1, 2]``: distinct integers ≥ 0, at least one."""
    items = [t.strip() for t in str(text).split(",")]
    if not any(items):
        raise HmmgaitError(f"--seeds must be comma-separated integers ≥ 0 (e.g. 0,1,2), got {text!r}")
    seeds = []
    for t in items:
        try:
            s = int(t)
        except ValueError:
            raise HmmgaitError(f"--seeds: {t!r} is not an integer (expected e.g. 0,1,2)") from None
        if s < 0:
            raise HmmgaitError(f"--seeds: seeds are scenario subjects numbered from 0, got {s}")
        if s in seeds:
            raise HmmgaitError(f"--seeds: seed {s} is given twice")
        seeds.append(s)
    return seeds


def add_arguments(p):
    p.add_argument("--out", default="hmmgait-repro",
                   help="output folder: repro.json, repro.md, figures/ (default ./hmmgait-repro)")
    p.add_argument("--quick", action="store_true",
                   help="smoke run: one seed, 40 frames per cell, every table row and decoder "
                        "(the CNN column only if the CNN bank is already cached)")
    p.add_argument("--seeds", default="0,1,2",
                   help="scenario seeds (subjects) to average over (default 0,1,2)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (joblib; with --dask local the LocalCluster's "
                        "workers; default 1)")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run the tasks on a Dask cluster: a scheduler address, or 'local' "
                        "to start a LocalCluster of --workers processes")
    p.add_argument("--no-figures", action="store_true", help="tables and findings only")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args) -> int:
    seeds = parse_seeds(args.seeds)
    workers = 1 if args.workers is None else args.workers
    if workers < 1:
        raise HmmgaitError(f"--workers must be ≥ 1, got {workers}")
    if args.dask is not None:
        if not str(args.dask).strip():
            raise HmmgaitError("--dask needs a scheduler address (tcp://host:8786) or 'local'")
        if args.dask != "local" and args.workers is not None:
            raise HmmgaitError(f"--workers sets the size of a LocalCluster (--dask local); the "
                               f"cluster at --dask {args.dask} has its own workers")
    output_folder(args.out, "--out")
    try:
        from paper_repro.run import run_repro
    except ModuleNotFoundError as exc:
        if exc.name != "paper_repro":
            raise
        raise HmmgaitError("hmmgait repro needs the paper_repro package (in the source "
                           "checkout, next to hmmgait/; installed with the package)") from None
    doc = run_repro(args.out, quick=args.quick, seeds=seeds, workers=workers, dask=args.dask,
                    progress=not args.no_progress, figures=not args.no_figures)
    from paper_repro.markdown import findings_markdown
    print(findings_markdown(doc["findings"]))
    return 0
