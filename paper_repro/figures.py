"""What the figure scripts share: which cells they show, their decodings, drawing helpers.

The figures show the paper's three UAV scenarios — s1 (straight walk),
s2 (circle, 10 m) and s3 (figure 8) — as Table 1 runs them, decoded by
C64, DCS and the best soft decoder of that Table 1 row
(:func:`paper_repro.run.best_soft`).  Decodings come from
:mod:`paper_repro.decodings` (re-decoded from the sweep's scored cache).

Scripts: :mod:`paper_repro.fig_trajectories`, :mod:`paper_repro.fig_skeletons`,
:mod:`paper_repro.fig_confusions`, :mod:`paper_repro.fig_errors`.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import warnings

import numpy as np

from paper_repro.cells import TABLES, Cell

SCENARIOS = ("s1", "s2", "s3")
TITLES = {"s1": "s1: straight walk (h 2 m)", "s2": "s2: circle (h 10 m)",
          "s3": "s3: figure 8 (h 10 m)"}
RESULTS = Path(__file__).resolve().parent / "results" / "repro.json"

__all__ = ["decode_figure_cells", "confusions_of", "class_errors_of", "draw_all", "plt",
           "save", "aligned", "figure_args", "decoded_from_args"]


def plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as p
    return p


def save(fig, path) -> Path:
    from hmmgait.util.atomic import atomic_path
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, bbox_inches="tight", format="png")
    plt().close(fig)
    return path


def decode_figure_cells(rows, seeds, quick: bool = False) -> dict:
    """``{scenario: {"names": [c64, dcs, best soft], "cell": Cell, "decoded": [Decoded per seed]}}``."""
    from paper_repro.decodings import decode_cell
    from paper_repro.run import best_soft

    out = {}
    t1 = {r["paper"]["experiment"]: r for r in rows if r["table"] == TABLES[0]}
    for s in SCENARIOS:
        row = t1[s]
        best = best_soft(row)
        names = ["c64", "dcs"] + ([best] if best else [])
        cell = Cell(**row["cells"]["hog"])
        run = row.get("seeds_run", {}).get("hog", seeds)     # only the seeds the sweep ran
        out[s] = {"names": names, "cell": cell,
                  "decoded": [decode_cell(cell, seed, names) for seed in seeds if seed in run]}
    return out


def confusions_of(decoded) -> dict:
    """``{scenario: {decoder: (8, 8) counts as lists}}`` summed over seeds (rows = truth)."""
    from paper_repro.decodings import view_confusions
    return {s: {n: view_confusions(v["decoded"], n).astype(int).tolist() for n in v["names"]}
            for s, v in decoded.items()}


def class_errors_of(decoded) -> dict:
    """``{scenario: {decoder: {"pose"|"view": {"mean": [8], "sd": [8]}}}}`` over seeds."""
    from paper_repro.decodings import per_class_errors
    out = {}
    for s, v in decoded.items():
        out[s] = {}
        for n in v["names"]:
            out[s][n] = {}
            for kind in ("pose", "view"):
                e = per_class_errors(v["decoded"], n, kind)
                with warnings.catch_warnings():    # a class absent from every seed: NaN
                    warnings.simplefilter("ignore", RuntimeWarning)
                    mean = np.nanmean(e, 0)
                    sd = np.nanstd(e, 0, ddof=1) if e.shape[0] > 1 else np.zeros(e.shape[1])
                out[s][n][kind] = {"mean": [None if not np.isfinite(x) else float(x) for x in mean],
                                   "sd": [None if not np.isfinite(x) else float(x) for x in sd]}
    return out


def aligned(traj, true_xy):
    """The trajectory's per-frame path and steps in metres on the truth:
    ``(xy (T, 2), step_xy (K, 2), rotation_deg, scale)`` after the least-squares
    similarity of the per-frame path onto ``true_xy``."""
    from hmmgait.path.trajectory import align_similarity
    sim = align_similarity(traj.xy, true_xy)
    step_xy = np.asarray(traj.step_xy, float).reshape(-1, 2)
    return sim.apply(traj.xy), (sim.apply(step_xy) if len(step_xy) else step_xy), \
        sim.rotation_deg, sim.scale


def draw_all(decoded, folder) -> list:
    """Every figure into ``folder``; returns the paths."""
    from paper_repro import fig_confusions, fig_errors, fig_skeletons, fig_trajectories
    folder = Path(folder)
    return [fig_trajectories.draw(decoded, folder / "trajectories.png"),
            fig_skeletons.draw(decoded, folder / "skeletons.png"),
            fig_confusions.draw(decoded, folder / "view_confusions.png"),
            fig_errors.draw(decoded, folder / "per_pose_view_errors.png")]


def figure_args(doc: str, default_name: str):
    """The arguments of a figure script: where the rows come from, seeds, output."""
    p = argparse.ArgumentParser(description=doc.strip().splitlines()[0])
    p.add_argument("--from", dest="source", default=str(RESULTS),
                   help="a repro.json whose Table 1 rows pick the best soft decoder and the "
                        f"cells (default {RESULTS}); its seeds are decoded")
    p.add_argument("--seeds", help="decode these seeds instead of the run's (comma-separated)")
    p.add_argument("--out", default=default_name, help=f"PNG to write (default {default_name})")
    return p


def decoded_from_args(args) -> dict:
    src = Path(args.source)
    if not src.is_file():
        raise SystemExit(f"--from {src}: no such repro.json; run `hmmgait repro` first "
                         f"(or pass --from DIR/repro.json)")
    doc = json.loads(src.read_text())
    seeds = ([int(s) for s in args.seeds.split(",")] if args.seeds else doc["seeds"])
    return decode_figure_cells(doc["rows"], seeds, doc.get("quick", False))
