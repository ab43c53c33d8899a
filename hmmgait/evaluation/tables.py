"""The terminal tables of ``evaluate`` and ``demo``: one row per record, a
``seed`` column when there are several seeds, and a ``mean ± sd`` row per
group of seeds (also in the JSON report's ``"summary"``)."""
from __future__ import annotations


#: the figures of a record a table shows (short names: docs/metrics.md)
TABLE_COLUMNS = ("e_pose_te", "e_pose_no_te", "e_view_te", "e_view_no_te", "trajectory_error",
                 "recovery_frames", "binary_evaluations_per_frame")
SHORT_NAMES = {"binary_evaluations_per_frame": "svm/frame", "trajectory_error": "traj_err",
          "recovery_frames": "recover"}
_GROUP = ("scenario", "height", "features", "perspective", "decoder")


def _group_key(r):
    return tuple(str(r.get(k)) for k in _GROUP)


def seed_summary(records) -> list:
    """Mean and sample sd over seeds of each (scenario, height, features,
    perspective, decoder) with more than one seed: ``[{…the group's keys…,
    "seeds": [0, 1, 2], "mean": {figure: value}, "sd": {figure: value}}]``."""
    import numpy as np

    groups: dict = {}
    for r in records:
        groups.setdefault(_group_key(r), []).append(r)
    out = []
    for rs in groups.values():
        if len({r.get("seed") for r in rs}) < 2:
            continue
        row = {k: rs[0].get(k) for k in _GROUP}
        row["seeds"] = [r.get("seed") for r in rs]
        row["mean"], row["sd"] = {}, {}
        for c in TABLE_COLUMNS:
            vals = [float(r[c]) for r in rs if isinstance(r.get(c), (int, float))]
            if vals:
                row["mean"][c] = float(np.mean(vals))
                row["sd"][c] = float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
        out.append(row)
    return out


def format_height(h) -> str:
    """Heights as every table prints them: ``10 m`` (``-``: not a camera height)."""
    return "-" if h is None else f"{float(h):g} m"


def results_table(records) -> str:
    """The terminal table: one row per record, a ``seed`` column when there are
    several seeds, and after each group of seeds a ``mean ± sd`` row.
    Error percentages with one decimal, the trajectory error (m) with three."""
    def fmt(v, c=None):
        if v is None:
            return "-"
        if isinstance(v, float):
            if c == "trajectory_error":
                return f"{v:.3f}"
            if c in ("recovery_frames", "binary_evaluations_per_frame"):
                return f"{v:.1f}" if v != int(v) else f"{int(v)}"
            return f"{v:.1f}" if c else (f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}")
        return str(v)

    seeds = {r.get("seed") for r in records}
    with_seed = len(seeds) > 1
    feats = len({r.get("features") for r in records}) > 1
    persp = len({r.get("perspective") for r in records}) > 1
    keys = ["scenario", "height"] + (["features"] if feats else []) + \
        (["perspective"] if persp else []) + ["decoder"] + (["seed"] if with_seed else [])
    head = keys + [SHORT_NAMES.get(c, c) for c in TABLE_COLUMNS]
    order = {}
    for r in records:
        order.setdefault(_group_key(r), []).append(r)
    summary = {_group_key(s): s for s in seed_summary(records)}
    rows = []
    for g, rs in order.items():
        for r in rs:
            rows.append([format_height(r.get(k)) if k == "height" else fmt(r.get(k)) for k in keys]
                        + [fmt(r.get(c), c) for c in TABLE_COLUMNS])
        if g in summary:
            s = summary[g]
            cells = [format_height(s.get(k)) if k == "height" else
                     ("mean±sd" if k == "seed" else fmt(s.get(k))) for k in keys]
            for c in TABLE_COLUMNS:
                m, sd = s["mean"].get(c), s["sd"].get(c)
                cells.append("-" if m is None else f"{fmt(m, c)}±{fmt(sd, c)}")
            rows.append(cells)
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(head)]
    line = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))
    out = [line(head), line(["-" * w for w in widths])]
    for r in rows:
        if with_seed and r[keys.index("seed")] == "mean±sd":
            out.append(line(r))
            out.append("")
        else:
            out.append(line(r))
    return "\n".join(out).rstrip()
