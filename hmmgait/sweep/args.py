"""The sweep arguments, defined once: ``--seeds``, ``--workers``, ``--dask``.

Every multi-run job (``hmmgait evaluate``, ``hmmgait repro``, the table scripts
of ``paper_repro`` and the ``experiments``) adds them with
:func:`add_sweep_arguments` and reads them back with :func:`sweep_arguments`,
so they mean the same, default the same and fail with the same message
everywhere; ``decode`` and ``score`` add the same ``--workers`` / ``--dask``
(:func:`add_workers_argument`, :func:`add_dask_argument`) with their own
help (processes that read frames; a collection's videos) and default 1.
"""
from __future__ import annotations

from hmmgait.errors import HmmgaitError

__all__ = ["DEFAULT_SEEDS", "add_sweep_arguments", "add_workers_argument", "add_dask_argument",
           "parse_seeds", "sweep_arguments"]

#: the scenario seeds (subjects) a sweep averages over unless told otherwise
DEFAULT_SEEDS = "0,1,2"


def add_workers_argument(parser, *, default=None, help: str | None = None) -> None:
    """``--workers N``: worker processes (also ``decode``'s and ``score``'s, which
    read their frames in that many processes; ``default`` 1 there)."""
    parser.add_argument("--workers", type=int, default=default, metavar="N", help=help or (
        "worker processes (joblib; with --dask local the LocalCluster's workers; default 1)"))


def add_dask_argument(parser, *, help: str | None = None) -> None:
    """``--dask ADDRESS``: a scheduler address, or ``local`` (a LocalCluster of
    ``--workers`` processes)."""
    parser.add_argument("--dask", metavar="ADDRESS", default=None, help=help or (
        "run the tasks on a Dask cluster: a scheduler address, or 'local' to start a "
        "LocalCluster of --workers processes"))


def add_sweep_arguments(parser, *, seeds: str | None = DEFAULT_SEEDS,
                        seeds_help: str | None = None) -> None:
    """Add ``--seeds`` (default ``seeds``), ``--workers`` and ``--dask`` to ``parser``."""
    parser.add_argument("--seeds", default=seeds, help=seeds_help or (
        f"scenario seeds (subjects), comma-separated (default {seeds})"))
    add_workers_argument(parser)
    add_dask_argument(parser)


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


def sweep_arguments(args) -> dict:
    """The checked ``{"seeds", "workers", "dask"}`` of parsed arguments
    (``seeds`` None when ``--seeds`` has no default and was not given)."""
    workers = 1 if args.workers is None else args.workers
    if workers < 1:
        raise HmmgaitError(f"--workers must be ≥ 1, got {workers}")
    if args.dask is not None:
        if not str(args.dask).strip():
            raise HmmgaitError("--dask needs a scheduler address (tcp://host:8786) or 'local'")
        if args.dask != "local" and args.workers is not None:
            raise HmmgaitError(f"--workers sets the size of a LocalCluster (--dask local); the "
                               f"cluster at --dask {args.dask} has its own workers")
    seeds = None if args.seeds is None else parse_seeds(args.seeds)
    return {"seeds": seeds, "workers": workers, "dask": args.dask}
