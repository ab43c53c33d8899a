"""The whole reproduction: Tables 1–3 through one sweep, then figures, findings, Markdown.

``hmmgait repro`` runs this file as a script and calls :func:`run_from_args`
(:func:`run_repro`, then the findings); ``python -m paper_repro.run`` does the
same with the same arguments.  Output folder:

* ``repro.json`` — ``rows`` (one per paper table row: ``paper`` beside
  ``ours``), ``view_confusions``, ``gains`` (best soft decoder vs DCS),
  ``findings`` (yes/no), ``authors`` and the set-up (seeds, frames, workers,
  wall time);
* ``repro.md`` — the same as Markdown tables;
* ``figures/*.png`` — trajectories, skeletons, view confusions, per-pose
  and per-view errors.
"""
from __future__ import annotations

import json
from pathlib import Path
import sys
import time

from hmmgait.errors import HmmgaitError

from paper_repro import cells as C

__all__ = ["run_repro", "run_from_args", "cnn_status", "best_soft", "gains", "main"]

#: the scenarios of the figures (the paper's straight walk, circle, figure 8)
FIGURE_SCENARIOS = ("s1", "s2", "s3")


def cnn_status(quick: bool) -> str | None:
    """None when the CNN column runs; else why it is absent.

    A full run trains the CNN bank on first use (cached).  ``--quick`` is a
    smoke run that must stay within CI's budget, and training the CNN bank
    takes minutes, so ``--quick`` uses the CNN bank only when it is already
    cached.
    """
    if not quick:
        return None
    from hmmgait.run.workflow import code_fingerprint, default_cache_dir
    d = default_cache_dir() / f"bank-cnn-seed0-{code_fingerprint()}"
    if (d / "bank.json").is_file():
        return None
    return (f"--quick does not train the CNN bank (minutes of training, beyond a smoke run's "
            f"budget) and none is cached at {d}; run without --quick, or "
            f"`hmmgait evaluate --scenario s1 --features cnn` once, to train it")


def best_soft(row, names=None) -> str | None:
    """The soft decoder with the lowest mean e_pose_te + e_view_te in a Table 1/3 row."""
    best, score = None, None
    for d in C.soft_decoders(names or list(row["ours"])):
        m = row["ours"].get(d, {})
        p, v = (m.get("e_pose_te") or {}).get("mean"), (m.get("e_view_te") or {}).get("mean")
        if p is None or v is None:
            continue
        if score is None or p + v < score:
            best, score = d, p + v
    return best


def gains(rows) -> list:
    """Per Table 1/3 row: the best soft decoder and its gain over DCS
    (DCS's error minus its, percentage points: positive = the soft decoder is better)."""
    out = []
    for r in rows:
        if r["table"] == C.TABLES[1]:
            continue
        b = best_soft(r)
        if b is None:
            continue
        g = {"table": r["table"], "row": C.row_name(r), "best_soft": b}
        for f in ("e_pose_te", "e_view_te"):
            d, s = r["ours"]["dcs"][f]["mean"], r["ours"][b][f]["mean"]
            g[f] = {"dcs": d, b: s, "gain": None if d is None or s is None else d - s}
        out.append(g)
    return out


def _ensure_banks(cnn: bool, log) -> None:
    """Train (or load) the default banks here once, so the workers only load them."""
    from hmmgait.sweep.scored import default_models
    t0 = time.perf_counter()
    default_models("hog")
    if cnn:
        log("[repro] CNN bank: loading, or training it into the cache (first use only)")
        default_models("cnn")
    log(f"[repro] banks ready ({time.perf_counter() - t0:.0f} s)")


def cached_results(tasks, cache_dir=None) -> list:
    """The sweep's cached result of each task, or None where it has none (nothing runs)."""
    from hmmgait.sweep.runner import default_sweep_cache, task_key
    cache = Path(cache_dir) if cache_dir is not None else default_sweep_cache()
    out = []
    for t in tasks:
        f = cache / f"{task_key(t)}.json"
        try:
            out.append(json.loads(f.read_text())["result"])
        except (OSError, ValueError, KeyError):
            out.append(None)
    return out


def sweep_rows(tables, quick: bool = False, seeds=C.DEFAULT_SEEDS, workers: int = 1,
               dask: str | None = None, progress: bool = True, cache_dir=None, log=None,
               cached_only: bool = False):
    """Run the cells of ``tables`` through the sweep; ``(rows, absent, runner info)``.

    ``absent`` names a features column that did not run and why
    (:func:`cnn_status`); ``runner`` holds the seeds used, the task count
    and the sweep's wall time.  ``cached_only``: run nothing, assemble the
    tasks the sweep cache holds (a cell's ``n`` then says how many seeds it has).
    """
    from hmmgait.sweep.runner import run_sweep

    log = log or (lambda m: print(m, file=sys.stderr))
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise HmmgaitError("--seeds: give at least one seed")
    if quick:
        seeds = seeds[:1]
    names = C.decoders()
    wants_cnn = C.TABLES[1] in tables
    cnn_absent = cnn_status(quick) if wants_cnn else None
    absent = {} if cnn_absent is None else {"cnn": cnn_absent}
    if cnn_absent:
        log(f"[repro] CNN column absent: {cnn_absent}")
    if not cached_only:
        _ensure_banks(wants_cnn and cnn_absent is None, log)
    cells = C.all_cells(tables, quick=quick, cnn=cnn_absent is None)
    tasks = C.tasks_for(cells, seeds, names)
    log(f"[repro] {len(cells)} cells × {len(seeds)} seeds = {len(tasks)} tasks, "
        f"{len(names)} decoders each ({'dask ' + dask if dask else f'{workers} worker(s)'})")
    t0 = time.perf_counter()
    if cached_only:
        results = cached_results(tasks, cache_dir)
        log(f"[repro] --from-cache: {sum(r is not None for r in results)} of {len(tasks)} "
            f"tasks cached, the others left out")
        tasks = [t for t, r in zip(tasks, results) if r is not None]
        results = [r for r in results if r is not None]
    else:
        results = run_sweep(tasks, cache_dir=cache_dir, workers=workers, dask=dask,
                            progress=progress, desc="repro")
    sweep_seconds = time.perf_counter() - t0
    index = C.index_results(tasks, results)
    rows = [r for t in tables for r in C.assemble_rows(t, index, seeds, names, quick, absent)]
    return rows, absent, {"workers": int(workers), "dask": dask, "tasks": len(tasks),
                          "sweep_seconds": sweep_seconds, "seeds": seeds,
                          "cached_only": bool(cached_only)}


def run_repro(out, quick: bool = False, seeds=C.DEFAULT_SEEDS, workers: int = 1,
              dask: str | None = None, progress: bool = True, figures: bool = True,
              authors: bool = True, cache_dir=None, log=None, cached_only: bool = False) -> dict:
    """Run the reproduction and write ``out/repro.json``, ``repro.md`` and figures.

    ``seeds``: scenario seeds (subjects); ``--quick`` keeps the first only
    and :data:`~paper_repro.cells.QUICK_FRAMES` frames per cell.
    ``cache_dir``: the sweep's per-task cache (default
    ``$HMMGAIT_CACHE/sweeps``).  Returns the JSON document.
    """
    from hmmgait.util.atomic import write_text

    log = log or (lambda m: print(m, file=sys.stderr))
    out = Path(out)
    t_start = time.perf_counter()
    rows, absent, runner = sweep_rows(C.TABLES, quick=quick, seeds=seeds, workers=workers,
                                      dask=dask, progress=progress, cache_dir=cache_dir, log=log,
                                      cached_only=cached_only)
    seeds, names = runner.pop("seeds"), C.decoders()
    sweep_seconds = runner["sweep_seconds"]
    doc = {"what": "hmmgait repro: the paper's Tables 1-3 on hmmgait's synthetic scenarios",
           "quick": bool(quick), "seeds": seeds, "decoders": names,
           "soft_decoders": C.soft_decoders(names),
           "frames_note": f"s2 at 10 m uses {C.S2_H10_FRAMES} frames in every table "
                          f"(the paper's Table 1 says 784, Tables 2 and 3 say 787)",
           "runner": runner,
           "rows": rows, "absent": absent, "gains": gains(rows)}
    # re-decoded in this process (cheap: scored and cached by the sweep); the
    # view confusions feed finding 5 whether or not the figures are drawn
    from paper_repro import figures as F
    decoded = F.decode_figure_cells(rows, seeds, quick)
    doc["view_confusions"] = F.confusions_of(decoded)
    doc["per_class_errors"] = F.class_errors_of(decoded)
    doc["figure_decoders"] = {s: v["names"] for s, v in decoded.items()}
    fig_paths = F.draw_all(decoded, out / "figures") if figures else []
    if authors and quick:
        # segmenting the authors' 100 full-HD frames costs ~30 s, beyond a smoke run
        doc["authors"] = {"present": False, "reason": "--quick skips the authors' frames "
                          "(run without --quick, or `python -m paper_repro.authors`)"}
    elif authors:
        from paper_repro.authors import authors_rows
        doc["authors"] = authors_rows()
    from paper_repro.findings import evaluate_findings
    doc["findings"] = evaluate_findings(rows, doc["view_confusions"])
    doc["runner"]["total_seconds"] = time.perf_counter() - t_start
    doc["figures"] = [str(p.relative_to(out)) for p in fig_paths]
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "repro.json", json.dumps(doc, indent=1))
    from paper_repro.markdown import repro_markdown
    write_text(out / "repro.md", repro_markdown(doc))
    log(f"[repro] wrote {out / 'repro.json'} and {out / 'repro.md'} "
        f"(sweep {sweep_seconds:.0f} s, total {doc['runner']['total_seconds']:.0f} s)")
    return doc


def run_from_args(args, cached_only: bool = False) -> int:
    """Run the reproduction for parsed ``hmmgait repro`` arguments and print the
    findings (what ``hmmgait repro`` calls)."""
    from hmmgait.sweep.args import sweep_arguments

    from paper_repro.markdown import findings_markdown

    sweep = sweep_arguments(args)
    doc = run_repro(args.out, quick=args.quick, seeds=sweep["seeds"], workers=sweep["workers"],
                    dask=sweep["dask"], progress=not args.no_progress,
                    figures=not args.no_figures, cached_only=cached_only)
    print(findings_markdown(doc["findings"]))
    return 0


def main(argv=None) -> int:
    """``python -m paper_repro.run`` = ``hmmgait repro``; with ``--from-cache`` first,
    nothing runs: the rows are assembled from the tasks the sweep cache holds
    (for a run that was stopped), the figures and findings drawn from them."""
    argv = list(sys.argv[1:] if argv is None else argv)
    from hmmgait.cli import build_parser, main as cli_main

    if argv[:1] == ["--from-cache"]:
        a = build_parser().parse_args(["repro", *argv[1:]])
        try:
            return run_from_args(a, cached_only=True)
        except HmmgaitError as exc:
            raise SystemExit(f"python -m paper_repro.run: error: {exc}")
    return cli_main(["repro", *argv])


if __name__ == "__main__":
    sys.exit(main())
