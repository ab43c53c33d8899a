"""Markdown of a ``repro.json``: the three tables (ours mean ± sd beside the paper's),
the best soft decoder's gain over DCS, the findings list and the authors' frames.

``python -m paper_repro.markdown RESULTS/repro.json [--readme paper_repro/README.md]``
prints it, or replaces the generated block of the README (between the
``<!-- repro:begin -->`` and ``<!-- repro:end -->`` markers).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

from paper_repro.cells import PAPER, TABLES, row_name

BEGIN, END = "<!-- repro:begin -->", "<!-- repro:end -->"
__all__ = ["repro_markdown", "table_markdown", "findings_markdown", "fmt"]


#: how many seeds a full cell has (set by repro_markdown): cells with fewer say so
_EXPECTED = {"n": None}


def fmt(v) -> str:
    """``{"mean", "sd", "n"}`` → ``"23.4 ± 1.2"`` (``"23.4"`` for n = 1, ``"–"`` when absent),
    with ``" (n=2)"`` when the cell has fewer seeds than the run asked for."""
    if v is None or v.get("mean") is None:
        return "–"
    text = f"{v['mean']:.1f} ± {v['sd']:.1f}" if v.get("n", 1) > 1 else f"{v['mean']:.1f}"
    if _EXPECTED["n"] is not None and v.get("n") != _EXPECTED["n"]:
        text += f" (n={v.get('n')})"
    return text


def _num(v) -> str:
    return "–" if v is None else f"{v:.1f}"


def _table(head, lines) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(c) + " |" for c in lines]
    return "\n".join(out)


def table_markdown(rows, table: str, soft) -> str:
    """One table: paper C64/DCS (or HOG/CNN), ours for the same, then every soft decoder."""
    rows = [r for r in rows if r["table"] == table]
    if not rows:
        return ""
    if table == TABLES[1]:
        head = ["row", "frames", "paper e_pose hog", "paper e_pose cnn", "ours e_pose hog",
                "ours e_pose cnn", "paper e_view hog", "paper e_view cnn", "ours e_view hog",
                "ours e_view cnn"]
        lines = []
        for r in rows:
            p, o = r["paper"], r["ours"]["dcs"]
            lines.append([row_name(r), str(r["cells"]["hog"]["frames"]),
                          _num(p["e_pose"]["hog"]), _num(p["e_pose"]["cnn"]),
                          fmt(o["e_pose"].get("hog")), fmt(o["e_pose"].get("cnn")),
                          _num(p["e_view"]["hog"]), _num(p["e_view"]["cnn"]),
                          fmt(o["e_view"].get("hog")), fmt(o["e_view"].get("cnn"))])
        text = _table(head, lines)
        soft_head = ["row"] + [f"{d} pose hog/cnn" for d in soft]
        soft_lines = [[row_name(r)] + [f"{fmt(r['ours'][d]['e_pose'].get('hog'))} / "
                                       f"{fmt(r['ours'][d]['e_pose'].get('cnn'))}" for d in soft]
                      for r in rows]
        absent = {k: v for r in rows for k, v in (r.get("absent") or {}).items()}
        note = "".join(f"\n\n*{k.upper()} column absent:* {v}" for k, v in absent.items())
        return (text + "\n\nAll decoders, e_pose (TE as the row says), HOG / CNN:\n\n"
                + _table(soft_head, soft_lines) + note)
    head = ["row", "frames", "paper c64 pose", "paper dcs pose", "ours c64 pose", "ours dcs pose",
            "paper c64 view", "paper dcs view", "ours c64 view", "ours dcs view"]
    lines = []
    for r in rows:
        p, o = r["paper"], r["ours"]
        lines.append([row_name(r), str(r["cells"]["hog"]["frames"]),
                      _num(p["e_pose_te"]["c64"]), _num(p["e_pose_te"]["dcs"]),
                      fmt(o["c64"]["e_pose_te"]), fmt(o["dcs"]["e_pose_te"]),
                      _num(p["e_view_te"]["c64"]), _num(p["e_view_te"]["dcs"]),
                      fmt(o["c64"]["e_view_te"]), fmt(o["dcs"]["e_view_te"])])
    soft_head = ["row"] + [f"{d}" for d in soft]
    soft_lines = [[row_name(r)] + [f"{fmt(r['ours'][d]['e_pose_te'])} / {fmt(r['ours'][d]['e_view_te'])}"
                                   for d in soft] for r in rows]
    return (_table(head, lines) + "\n\nSoft decoders, e_pose_te / e_view_te:\n\n"
            + _table(soft_head, soft_lines))


def gains_markdown(gains) -> str:
    head = ["row", "best soft decoder", "DCS e_pose_te", "its e_pose_te", "gain",
            "DCS e_view_te", "its e_view_te", "gain"]
    lines = []
    for g in gains:
        b = g["best_soft"]
        lines.append([g["row"], b, _num(g["e_pose_te"]["dcs"]), _num(g["e_pose_te"][b]),
                      _num(g["e_pose_te"]["gain"]), _num(g["e_view_te"]["dcs"]),
                      _num(g["e_view_te"][b]), _num(g["e_view_te"]["gain"])])
    return _table(head, lines)


def findings_markdown(findings) -> str:
    word = {True: "**yes**", False: "**no**", None: "not measured"}
    out = []
    for i, f in enumerate(findings, 1):
        out.append(f"{i}. {word[f['holds']]} — {f['finding']}")
        for p in f["parts"]:
            out.append(f"   - {word[p['holds']]}: {p['claim']} ({p['detail']})")
    return "\n".join(out)


def authors_markdown(a) -> str:
    if not a or not a.get("present"):
        return f"Absent: {(a or {}).get('reason', 'not run')}"
    head = ["decoder", "bank", "pose changes", "pose within ±1 of authors' DCS", "same view",
            "views (first → last)"]
    lines = [[r["decoder"], r["bank"], str(r["pose_changes"]),
              "–" if r.get("pose_near_published") is None else f"{100 * r['pose_near_published']:.0f} %",
              "–" if r.get("view_same_published") is None else f"{100 * r['view_same_published']:.0f} %",
              f"V{r['first_view']} → V{r['last_view']}"]
             if "not_applicable" not in r else
             [r["decoder"], r["bank"], "n/a: " + r["not_applicable"].split(",")[0], "", "", ""]
             for r in a["rows"]]
    return (f"{a['frames']} frames ({a['missing']} without a silhouette), ROI {a['roi']}, "
            f"their DCS from label {a['init_label']} as reference.\n\n" + _table(head, lines))


def repro_markdown(doc) -> str:
    """The whole results Markdown of one ``repro.json`` document."""
    soft = doc.get("soft_decoders", [])
    seeds = doc.get("seeds", [])
    _EXPECTED["n"] = len(seeds)
    short = (" A cell marked (n=k) has only k of them: the run was cut short "
             "(`--from-cache`)." if doc.get("runner", {}).get("cached_only") else "")
    parts = [f"Seeds {', '.join(map(str, seeds))} (n = {len(seeds)} subjects per cell; "
             f"ours = mean ± sd over the seeds, sd with ddof 1){' — QUICK RUN' if doc.get('quick') else ''}.{short} "
             f"Errors in percent. {doc.get('frames_note', '')}."]
    for i, t in enumerate(TABLES, 1):
        parts += [f"### Table {i}: {PAPER[t]['caption']}", table_markdown(doc["rows"], t, soft)]
    parts += ["### Best soft decoder vs DCS (Tables 1 and 3; gain = DCS − soft, points)",
              "Best = lowest mean e_pose_te + e_view_te among the soft decoders.",
              gains_markdown(doc.get("gains", []))]
    parts += ["### The paper's qualitative findings on our data", findings_markdown(doc["findings"])]
    if "authors" in doc:
        parts += ["### The authors' 100 frames (uav-circle-h10)", authors_markdown(doc["authors"])]
    r = doc.get("runner", {})
    parts.append(f"Run: {r.get('tasks')} tasks, {'dask ' + r['dask'] if r.get('dask') else str(r.get('workers')) + ' joblib worker(s)'}, "
                 f"sweep {r.get('sweep_seconds', 0):.0f} s, total {r.get('total_seconds', 0):.0f} s.")
    return "\n\n".join(parts) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("repro_json")
    ap.add_argument("--readme", help="replace the generated block of this README")
    a = ap.parse_args(argv)
    md = repro_markdown(json.loads(Path(a.repro_json).read_text()))
    if not a.readme:
        print(md)
        return 0
    from hmmgait.util.atomic import write_text
    text = Path(a.readme).read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{a.readme}: no {BEGIN} … {END} block")
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    write_text(a.readme, head + BEGIN + "\n" + md + END + tail)
    return 0


if __name__ == "__main__":
    sys.exit(main())
