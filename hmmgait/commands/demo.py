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

import json
from pathlib import Path
import time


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
    from hmmgait.commands._checks import parse_list
    from hmmgait.decode import registry
    from hmmgait.evaluation.outputs import write_scenario_outputs
    from hmmgait.evaluation.scenarios import decode_and_score, prepare_scenario
    from hmmgait.evaluation.tables import results_table
    from hmmgait.run.workflow import default_bank, default_bank_dir

    t0 = time.perf_counter()
    from hmmgait.commands._checks import output_folder

    out = Path(args.out)
    output_folder(out, "--out")             # before the minutes of training, not after
    out.mkdir(parents=True, exist_ok=True)
    progress = not args.no_progress
    decoders = parse_list(args.decoders, "--decoders") or registry.available()
    for d in decoders:
        registry.get(d)
    # the bank every command uses (evaluate, decode without --models): trained once, cached
    bank_dir = default_bank_dir("hog", args.seed)
    cached = (bank_dir / "bank.json").is_file()
    bank = default_bank(seed=args.seed, progress=progress)
    train_report = {"bank": str(bank_dir), "cached": cached}
    plan = [("s2", 10.0, 300 if args.quick else None)]
    if not args.quick:
        plan.append(("s3", None, None))
    records = []
    for scen, height, frames in plan:
        print(f"[demo] scenario {scen}" + (f" h={height:g} m" if height else "") +
              (f", first {frames} frames" if frames else ""))
        prepared = prepare_scenario(scen, height=height, seed=args.seed + 100, frames=frames,
                                    progress=progress, bank=bank)
        recs, decs, trajs = decode_and_score(prepared, bank, decoders, seed=args.seed)
        records += recs
        write_scenario_outputs(out, prepared, decs, trajs)
    report = {"results": records, "training": train_report,
              "seconds": time.perf_counter() - t0}
    from hmmgait.util.atomic import write_text
    write_text(out / "report.json", json.dumps(report, indent=1))
    print(results_table(records))
    print(f"[demo] done in {report['seconds']:.0f} s: report {out / 'report.json'}, "
          f"plots and CSVs in {out}/")
    return 0
