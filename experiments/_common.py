"""What every experiment script shares: its arguments, the standard test bed, its outputs.

Each script in ``experiments/`` answers one question.  It runs its grid
through :func:`hmmgait.sweep.run_sweep` (so ``--workers`` / ``--dask`` and
the per-task cache apply), then writes ``<out>/<name>.json`` (the rows and
the set-up), ``<out>/<name>.md`` (the table and the answer) and
``<out>/<name>.png`` (a plot).

The standard bed is scenario 2 (circle r = 5 m, h = 10 m) with Table 3's
frame count (787) over seeds 0, 1, 2: the same ``scored_scenario`` keys as
``hmmgait repro``'s Table 3 row at 10 m, so the frames are rendered and
scored once for both.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from hmmgait.errors import HmmgaitError  # noqa: E402 (after the path set-up)
from hmmgait.sweep.args import add_sweep_arguments, sweep_arguments  # noqa: E402

#: (scenario, height m, frames) of the standard bed, and its seeds
BED = ("s2", 10.0, 787)
SEEDS = (0, 1, 2)
DEFAULT_OUT = ROOT / "docs" / "results" / "experiments"


def parser(doc: str) -> argparse.ArgumentParser:
    """The common arguments: --seeds, --frames, --workers, --dask, --out, --quick, --no-progress."""
    p = argparse.ArgumentParser(description=doc.strip().splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=doc)
    add_sweep_arguments(p, seeds=",".join(map(str, SEEDS)))
    p.add_argument("--frames", type=int, default=None,
                   help=f"frames per scenario (default: the bed's {BED[2]})")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="output folder")
    p.add_argument("--quick", action="store_true", help="one seed, 120 frames: a smoke run")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def bed_args(args) -> dict:
    """``seeds`` and ``frames`` after --quick: what the script's grid runs over."""
    try:
        sweep = sweep_arguments(args)
    except HmmgaitError as exc:
        raise SystemExit(str(exc))
    seeds = sweep["seeds"]
    args.workers = sweep["workers"]
    frames = args.frames if args.frames is not None else BED[2]
    if args.quick:
        seeds, frames = seeds[:1], min(frames, 120)
    if frames < 1:
        raise SystemExit(f"--frames must be ≥ 1, got {frames}")
    return {"seeds": seeds, "frames": frames}


def mean_spread(values) -> dict:
    """``{"mean", "sd", "n"}`` of the finite values (sd over seeds, ddof = 1; 0 for one)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if v.size == 0:
        return {"mean": None, "sd": None, "n": 0}
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "n": int(v.size)}


def markdown_table(rows, columns, headers=None) -> str:
    """A Markdown table of ``rows`` (dicts) over ``columns``; floats to 1 decimal,
    ``{"mean", "sd"}`` cells as ``mean ± sd``."""
    def cell(v):
        if isinstance(v, dict) and "mean" in v:
            if v["mean"] is None:
                return "–"
            return f"{v['mean']:.1f} ± {v['sd']:.1f}" if v.get("n", 1) > 1 else f"{v['mean']:.1f}"
        if v is None:
            return "–"
        if isinstance(v, float):
            return f"{v:.1f}" if abs(v) >= 1 or v == 0 else f"{v:.3g}"
        return str(v)
    headers = headers or columns
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(r.get(c)) for c in columns) + " |" for r in rows]
    return "\n".join(lines)


def write_outputs(out, name: str, *, question: str, setup: str, answer: str, rows,
                  columns, headers=None, figure=None, extra: dict | None = None) -> dict:
    """Write ``<out>/<name>.json``, ``.md`` and (given a matplotlib ``figure``) ``.png``.

    Returns the paths written.
    """
    from hmmgait.util.atomic import atomic_path, write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / f"{name}.json", "md": out / f"{name}.md"}
    write_text(paths["json"], json.dumps({"experiment": name, "question": question,
                                          "setup": setup, "answer": answer, "rows": rows,
                                          **(extra or {})}, indent=1, default=_json))
    md = [f"# {name}", "", f"**Question.** {question}", "", f"**Set-up.** {setup}", "",
          markdown_table(rows, columns, headers), "", f"**Answer.** {answer}", ""]
    if figure is not None:
        paths["png"] = out / f"{name}.png"
        with atomic_path(paths["png"]) as tmp:
            figure.savefig(tmp, dpi=110, bbox_inches="tight")
        md.insert(-1, f"![{name}]({name}.png)\n")
    write_text(paths["md"], "\n".join(md))
    return paths


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON: {type(o).__name__}")


def header_question(doc: str) -> str:
    """The ``Question:`` paragraph of a script's header, as one line."""
    return " ".join(doc.split("Question:", 1)[1].split("Set-up:")[0].split())


def header_answer(doc: str) -> str:
    """The ``Answer`` paragraph of a script's header (written from the run), one line."""
    import re
    return " ".join(re.split(r"\nAnswer\b[^:]*:", doc, maxsplit=1)[1].split())


def command_line(name: str, argv=None) -> str:
    """How the script was run: ``python experiments/<name>.py ARGS``."""
    return f"python experiments/{name}.py " + " ".join(argv if argv is not None
                                                       else sys.argv[1:])


def bed_text(bed: dict) -> str:
    """The standard bed in a set-up line: ``s2 h10 m, 787 frames, seeds 0,1,2``."""
    return (f"{BED[0]} h{BED[1]:g} m, {bed['frames']} frames, seeds "
            f"{','.join(map(str, bed['seeds']))}")


def finish(out, name: str, argv, seconds: float, *, question: str, setup: str, answer: str,
           rows, columns, headers=None, figure=None, extra: dict | None = None,
           printed: str | None = None) -> dict:
    """The end of every script: :func:`write_outputs` with the run's ``seconds`` and
    command line in the JSON, then the measured answer (``printed``, default
    ``answer``) and where the outputs went on stdout.  Returns the paths."""
    paths = write_outputs(out, name, question=question, setup=setup, answer=answer, rows=rows,
                          columns=columns, headers=headers, figure=figure,
                          extra={**(extra or {}), "seconds": seconds,
                                 "command": command_line(name.removesuffix("-quick"), argv)})
    print(answer if printed is None else printed)
    print(f"[{name}] {seconds:.0f} s → {', '.join(map(str, paths.values()))}")
    return paths


def run_tasks(tasks, args, name: str) -> list:
    """``tasks`` through :func:`hmmgait.sweep.run_sweep` with the script's
    ``--workers`` / ``--dask`` / ``--no-progress``; results in task order."""
    from hmmgait.sweep import run_sweep
    return run_sweep(tasks, workers=args.workers, dask=args.dask,
                     progress=not args.no_progress, desc=name)
