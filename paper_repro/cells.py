"""The cells of the paper's Tables 1–3 on our synthetic scenarios, as sweep tasks.

A *cell* is one scored scenario — (scenario, camera height m, frames,
perspective "off"/"on", features "hog"/"cnn") — decoded by every decoder
(:func:`hmmgait.sweep.tasks.evaluate_task`) once per seed (subject).  A
*row* is one row of a paper table: the paper's published numbers
(``"paper"``, copied from :data:`PAPER`) beside ours (``"ours"``: mean, sd
and n over the seeds, per decoder).

Choices (README "Reproducing the paper"):

* heights are the paper's ``height_m`` where it gives one, else the
  scenario's own default (:data:`hmmgait.synth.scenarios.SCENARIOS`), and
  always passed explicitly (never ``None``), so every table that uses the
  same scenario shares one scored cache entry;
* scenario 2 at 10 m uses 787 frames everywhere (Table 1 says 784,
  Tables 2 and 3 say 787): one cell for Tables 1, 2 and 3 and the
  experiments' standard bed;
* Table 3's "none" (10 m) and "pd" rows run with perspective correction off,
  "pc" with it on.
"""
from __future__ import annotations

from dataclasses import dataclass, asdict
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: the paper's tables, transcribed (tests/test_repro.py checks them against
#: ../shared/reference/paper/tables.json when the reference data is present)
PAPER = json.loads((HERE / "paper_tables.json").read_text())
TABLES = ("table1_c64_vs_dcs_hog", "table2_hog_vs_cnn_dcs", "table3_perspective_s2_hog")
#: s2 at 10 m: one frame count for every table (Table 1's 784 → Tables 2/3's 787)
S2_H10_FRAMES = 787
QUICK_FRAMES = 40
DEFAULT_SEEDS = (0, 1, 2)
#: the report fields carried for every decoder of a Table 1/3 row
METRICS = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te", "trajectory_error")
HARD = ("c64", "dcs")

__all__ = ["Cell", "PAPER", "TABLES", "table_cells", "tasks_for", "index_results",
           "msd", "assemble_rows", "soft_decoders", "decoders"]


@dataclass(frozen=True)
class Cell:
    """One scored scenario (without the seed)."""

    scenario: str
    height: float
    frames: int
    perspective: str = "off"
    features: str = "hog"

    def key(self, seed: int) -> tuple:
        return (self.scenario, float(self.height), int(self.frames), self.perspective,
                self.features, int(seed))

    def label(self) -> str:
        return (f"{self.scenario} h{self.height:g} {self.frames}f"
                + (" pc" if self.perspective == "on" else "") + f" {self.features}")


def decoders() -> list:
    """Every registered decoder, in registry order."""
    from hmmgait.decode import registry
    return list(registry.available())


def soft_decoders(names=None) -> list:
    """The decoders other than the paper's hard ones (c64, dcs)."""
    return [d for d in (names or decoders()) if d not in HARD]


def default_height(scenario: str) -> float:
    from hmmgait.synth.scenarios import SCENARIOS
    h = SCENARIOS[scenario].default_height
    if h is None:
        raise ValueError(f"scenario {scenario!r} has no default height")
    return float(h)


def _frames(scenario: str, paper_frames: int, height: float, quick: bool) -> int:
    n = S2_H10_FRAMES if (scenario == "s2" and height == 10.0) else int(paper_frames)
    return min(n, QUICK_FRAMES) if quick else n


def table_cells(table: str, quick: bool = False) -> list:
    """``[(paper_row, {column: Cell})]`` of one table.

    Columns: Table 1 and 3 ``{"hog": cell}``; Table 2 ``{"hog": …, "cnn": …}``.
    """
    out = []
    for prow in PAPER[table]["rows"]:
        scen = prow.get("experiment", "s2")           # Table 3 is all scenario 2
        h = float(prow["height_m"]) if "height_m" in prow else default_height(scen)
        n = _frames(scen, prow["frames"], h, quick)
        persp = "on" if prow.get("mode") == "pc" else "off"
        cols = {"hog": Cell(scen, h, n, persp, "hog")}
        if table == "table2_hog_vs_cnn_dcs":
            cols["cnn"] = Cell(scen, h, n, persp, "cnn")
        out.append((prow, cols))
    return out


def all_cells(tables=TABLES, quick: bool = False, cnn: bool = True) -> list:
    """The distinct cells of ``tables`` (first-seen order); ``cnn=False`` drops CNN cells."""
    seen = {}
    for t in tables:
        for _, cols in table_cells(t, quick):
            for c in cols.values():
                if c.features == "cnn" and not cnn:
                    continue
                seen.setdefault(c, None)
    return list(seen)


def tasks_for(cells, seeds, decoder_names=None) -> list:
    """One :class:`~hmmgait.sweep.runner.Task` per cell × seed (all decoders each)."""
    from hmmgait.sweep.runner import Task

    names = list(decoder_names or decoders())
    return [Task("hmmgait.sweep.tasks:evaluate_task",
                 dict(scenario=c.scenario, height=float(c.height), seed=int(s),
                      frames=int(c.frames), perspective=c.perspective, features=c.features,
                      decoders=names),
                 label=f"{c.label()} seed {s}")
            for c in cells for s in seeds]


def index_results(tasks, results) -> dict:
    """``{cell key with seed: {decoder: record}}`` from a sweep's tasks and results."""
    out = {}
    for t, recs in zip(tasks, results):
        k = t.kwargs
        key = (k["scenario"], float(k["height"]), int(k["frames"]), k["perspective"],
               k["features"], int(k["seed"]))
        out[key] = {r["decoder"]: r for r in recs}
    return out


def msd(values) -> dict:
    """``{"mean", "sd", "n"}`` of the finite values; sd over seeds with ddof = 1
    (0.0 for a single value, None when there is none)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if v.size == 0:
        return {"mean": None, "sd": None, "n": 0}
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "n": int(v.size)}


def _per_decoder(index, cell, seeds, names, fields) -> dict:
    """``{decoder: {field: msd}}`` of one cell over the seeds."""
    out = {}
    for d in names:
        recs = [index[cell.key(s)][d] for s in seeds if d in index.get(cell.key(s), {})]
        out[d] = {f: msd([r.get(f) for r in recs]) for f in fields}
    return out


def assemble_rows(table: str, index: dict, seeds, names=None, quick: bool = False,
                  absent: dict | None = None) -> list:
    """The rows of one table from indexed records.

    Each row: ``table``, ``paper`` (the published row, unchanged), ``cells``
    (what we ran), ``seeds`` and ``ours``:

    * Tables 1 and 3: ``ours[decoder][field] = {"mean", "sd", "n"}`` for
      the fields of :data:`METRICS`;
    * Table 2: ``ours[decoder]["e_pose"|"e_view"][features]`` — with or
      without transitional errors as the row's ``te`` says, like the paper's
      ``e_pose.cnn``.  A features column that did not run is left out of
      ``ours`` and named in ``absent`` (``{features: reason}``).
    """
    names = list(names or decoders())
    absent = dict(absent or {})
    rows = []
    for prow, cols in table_cells(table, quick):
        row = {"table": table, "paper": prow, "seeds": [int(s) for s in seeds],
               "cells": {f: asdict(c) for f, c in cols.items()},
               # the seeds each column has records of (all of them unless a run was cut short)
               "seeds_run": {f: [int(s) for s in seeds if c.key(s) in index]
                             for f, c in cols.items() if f not in absent}}
        if table == "table2_hog_vs_cnn_dcs":
            suffix = "_te" if prow["te"] else "_no_te"
            ours = {d: {"e_pose": {}, "e_view": {}} for d in names}
            for feat, cell in cols.items():
                if feat in absent:
                    continue
                per = _per_decoder(index, cell, seeds, names, ("e_pose" + suffix, "e_view" + suffix))
                for d in names:
                    ours[d]["e_pose"][feat] = per[d]["e_pose" + suffix]
                    ours[d]["e_view"][feat] = per[d]["e_view" + suffix]
            row["ours"] = ours
            if absent:
                row["absent"] = {f: r for f, r in absent.items() if f in cols}
        else:
            row["ours"] = _per_decoder(index, cols["hog"], seeds, names, METRICS)
        rows.append(row)
    return rows


def row_name(row) -> str:
    """A short name of a row: ``s2 h10``, ``s2 h20 pc``, ``s1 (TE)`` …"""
    p = row["paper"]
    scen = p.get("experiment", "s2")
    text = scen if "height_m" not in p or row["table"] == "table1_c64_vs_dcs_hog" \
        else f"{scen} h{p['height_m']}"
    if "mode" in p:
        text = f"s2 h{p['height_m']} {p['mode']}"
    if "te" in p:
        text += " TE" if p["te"] else " no TE"
    return text
