"""What ``hmmgait demo`` does, as one library call: the whole system on the
built-in synthetic benchmark (the steps: :mod:`hmmgait.commands.demo`).

:func:`run_demo` takes the default bank (trained on first use, cached), renders
and scores the demo scenarios with other subjects than the bank's, runs every
decoder on the same scores, writes per-decoder CSVs and plots into ``out`` and
returns the report (also written as ``out/report.json``).
"""
from __future__ import annotations

import json
from pathlib import Path
import time

__all__ = ["run_demo"]


def run_demo(out, decoders, *, seed: int = 0, quick: bool = False, progress: bool = True,
             log=print) -> dict:
    """The demo's report ``{"results", "training", "seconds"}``.

    ``decoders`` registry names or configurations; ``seed`` seeds everything
    (the bank's and, + 100, the scenarios' subjects); ``quick``: s2 at 10 m, its
    first 300 frames only (else s2 at 10 m and s3 whole).
    """
    from hmmgait.evaluation.outputs import write_scenario_outputs
    from hmmgait.evaluation.scenarios import decode_and_score, prepare_scenario
    from hmmgait.run.workflow import default_bank, default_bank_dir
    from hmmgait.util.atomic import write_text

    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # the bank every command uses (evaluate, decode without --models): trained once, cached
    bank_dir = default_bank_dir("hog", seed)
    cached = (bank_dir / "bank.json").is_file()
    bank = default_bank(seed=seed, progress=progress)
    train_report = {"bank": str(bank_dir), "cached": cached}
    plan = [("s2", 10.0, 300 if quick else None)]
    if not quick:
        plan.append(("s3", None, None))
    records = []
    for scen, height, frames in plan:
        log(f"[demo] scenario {scen}" + (f" h={height:g} m" if height else "") +
            (f", first {frames} frames" if frames else ""))
        prepared = prepare_scenario(scen, height=height, seed=seed + 100, frames=frames,
                                    progress=progress, bank=bank)
        recs, decs, trajs = decode_and_score(prepared, bank, list(decoders), seed=seed)
        records += recs
        write_scenario_outputs(out, prepared, decs, trajs)
    report = {"results": records, "training": train_report,
              "seconds": time.perf_counter() - t0}
    write_text(out / "report.json", json.dumps(report, indent=1))
    return report
