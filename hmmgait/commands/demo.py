"""``hmmgait demo``: the whole system on the built-in synthetic benchmark.

1. take the default bank (C64 + 64 C4s, calibrated, trained on the ``train``
   preset's silhouettes) from the cache every command shares
   (``$HMMGAIT_CACHE``, default ``~/.cache/hmmgait``), training it on first use;
2. render test scenarios with other subjects (``s2`` at h = 10 m and, unless
   ``--quick``, the figure-8 ``s3``), segment them and extract HOG features;
3. run every decoder on the same scores — hard DCS against the soft ones;
4. write the report (JSON), per-decoder CSVs, comparison plots and
   confusion matrices into ``--out`` and print the table.
No downloads; deterministic for a seed.
"""
from __future__ import annotations

from pathlib import Path


def add_arguments(p):
    p.add_argument("--out", default="hmmgait-out/demo",
                   help="output folder (default ./hmmgait-out/demo; hmmgait-out/ is git-ignored)")
    p.add_argument("--quick", action="store_true",
                   help="a short run (about a minute once the default bank is cached): s2 only, "
                        "its first 300 frames")
    p.add_argument("--seed", type=int, default=0, help="seed for everything (default 0)")
    p.add_argument("--decoders", help="comma-separated decoder names (default: all)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args) -> int:
    from hmmgait.commands._checks import output_folder, parse_list
    from hmmgait.decode import registry
    from hmmgait.evaluation.demo import run_demo
    from hmmgait.evaluation.tables import results_table

    out = Path(args.out)
    output_folder(out, "--out")             # before the minutes of training, not after
    decoders = parse_list(args.decoders, "--decoders") or registry.available()
    for d in decoders:
        registry.get(d)
    report = run_demo(out, decoders, seed=args.seed, quick=args.quick,
                      progress=not args.no_progress)
    print(results_table(report["results"]))
    print(f"[demo] done in {report['seconds']:.0f} s: report {out / 'report.json'}, "
          f"plots and CSVs in {out}/")
    return 0
