"""The paper's qualitative findings, measured on our rows (yes / no / not measured).

:func:`evaluate_findings` takes the ``rows`` and ``view_confusions`` of a
``repro.json`` and checks each of the paper's five findings
(:data:`paper_repro.cells.PAPER` ``qualitative_findings``) on *our* means:
the same comparison the sentence makes about the paper's numbers, on the
paper's own decoders (C64 and DCS, and Table 2's HOG and CNN columns).
Each finding is split into the parts its sentence claims; it holds when
every part holds.  ``holds`` is True / False, or None when a part could
not be measured (e.g. the CNN column is absent).

Run on the paper's own numbers (:func:`paper_as_rows`) every finding
holds — that is what the tests check first, then hand-made rows that
break each part.
"""
from __future__ import annotations

import numpy as np

from paper_repro.cells import PAPER, TABLES

T1, T2, T3 = TABLES
#: "slightly higher": DCS's e_view above C64's by at most this (percentage points)
SLIGHT = 5.0
#: "stay within one neighbour": share of the wrong view estimates that are a neighbour
NEIGHBOUR_SHARE = 0.9

__all__ = ["evaluate_findings", "paper_as_rows", "FINDINGS"]
FINDINGS = PAPER["qualitative_findings"]


def _mean(row, decoder, field, feat=None):
    v = row["ours"].get(decoder, {}).get(field)
    if feat is not None:
        v = (v or {}).get(feat)
    return None if v is None else v.get("mean")


def _part(text, ok, detail):
    return {"claim": text, "holds": None if ok is None else bool(ok), "detail": detail}


def _all(parts):
    vals = [p["holds"] for p in parts]
    if any(v is False for v in vals):
        return False
    return None if any(v is None for v in vals) else True


def _cmp(a, b, op):
    return None if a is None or b is None else op(a, b)


def _t1(rows):
    return {r["paper"]["experiment"]: r for r in rows if r["table"] == T1}


def finding1(rows):
    parts = []
    for name, r in _t1(rows).items():
        c, d = _mean(r, "c64", "e_pose_te"), _mean(r, "dcs", "e_pose_te")
        parts.append(_part(f"{name}: DCS e_pose_te < C64's", _cmp(d, c, lambda a, b: a < b),
                           f"dcs {_f(d)} vs c64 {_f(c)}"))
    return parts


def finding2(rows):
    parts = []
    for name, r in _t1(rows).items():
        c, d = _mean(r, "c64", "e_view_te"), _mean(r, "dcs", "e_view_te")
        if name in ("mobo", "humaneva", "s1"):
            parts.append(_part(f"{name}: DCS e_view_te < C64's", _cmp(d, c, lambda a, b: a < b),
                               f"dcs {_f(d)} vs c64 {_f(c)}"))
        else:
            parts.append(_part(f"{name}: DCS e_view_te slightly above C64's (0 < diff ≤ {SLIGHT:g})",
                               _cmp(d, c, lambda a, b: 0 < a - b <= SLIGHT),
                               f"dcs {_f(d)} vs c64 {_f(c)}"))
    return parts


def finding3(rows):
    parts = []
    for r in (r for r in rows if r["table"] == T2):
        p = r["paper"]
        tag = f"{p['experiment']} {'TE' if p['te'] else 'no TE'}"
        vh, vc = _mean(r, "dcs", "e_view", "hog"), _mean(r, "dcs", "e_view", "cnn")
        ph, pc = _mean(r, "dcs", "e_pose", "hog"), _mean(r, "dcs", "e_pose", "cnn")
        why = "" if vc is not None else "; CNN absent: " + str((r.get("absent") or {}).get("cnn", "not run"))
        # "beats" with ties allowed: the paper's own s1 no-TE row is 0.0 vs 0.0
        parts.append(_part(f"{tag}: HOG e_view ≤ CNN's", _cmp(vh, vc, lambda a, b: a <= b),
                           f"hog {_f(vh)} vs cnn {_f(vc)}{why}"))
        if p["experiment"] == "s1" and p["te"]:
            parts.append(_part(f"{tag}: CNN e_pose < HOG's (the exception)",
                               _cmp(pc, ph, lambda a, b: a < b), f"hog {_f(ph)} vs cnn {_f(pc)}{why}"))
        else:
            parts.append(_part(f"{tag}: HOG e_pose ≤ CNN's", _cmp(ph, pc, lambda a, b: a <= b),
                               f"hog {_f(ph)} vs cnn {_f(pc)}{why}"))
    return parts


def _gains(rows, decoder, field="e_pose_te"):
    """``{height: pd − pc}`` of Table 3 (positive: correction lowers the error)."""
    by = {}
    for r in (r for r in rows if r["table"] == T3):
        by.setdefault(r["paper"]["height_m"], {})[r["paper"]["mode"]] = _mean(r, decoder, field)
    return {h: (m["pd"] - m["pc"]) if m.get("pd") is not None and m.get("pc") is not None else None
            for h, m in sorted(by.items()) if "pd" in m}


def finding4(rows):
    gd, gc = _gains(rows, "dcs"), _gains(rows, "c64")
    hi = [h for h in gd if h >= 30]
    parts = []
    for dec, g in (("dcs", gd), ("c64", gc)):
        for h in hi:
            parts.append(_part(f"{dec} h{h:g}: correction lowers e_pose_te and by more than at 20 m",
                               None if g.get(h) is None or g.get(20) is None
                               else g[h] > 0 and g[h] > g[20],
                               f"gain {_f(g.get(h))} vs {_f(g.get(20))} at 20 m"))
    md = [gd[h] for h in hi if gd.get(h) is not None]
    mc = [gc[h] for h in hi if gc.get(h) is not None]
    parts.append(_part("30–40 m: correction helps DCS more than C64 (mean e_pose_te gain)",
                       None if len(md) != len(hi) or len(mc) != len(hi) or not hi
                       else np.mean(md) > np.mean(mc),
                       f"dcs {_f(np.mean(md) if md else None)} vs c64 {_f(np.mean(mc) if mc else None)}"))
    for dec, g in (("dcs", gd), ("c64", gc)):
        parts.append(_part(f"{dec} h20: correction raises e_pose_te (it hurt)",
                           _cmp(g.get(20), 0.0, lambda a, b: a < b), f"gain {_f(g.get(20))}"))
    return parts


def finding5(view_confusions, decoder="dcs"):
    parts = []
    conf = {s: np.asarray(c[decoder], float) for s, c in (view_confusions or {}).items()
            if decoder in c}
    if not conf:
        return [_part("view confusions of s1–s3 (DCS)", None, "no confusion matrices in the run")]
    total = sum(conf.values())
    n = total.shape[0]
    i, j = np.indices(total.shape)
    ring = np.minimum((i - j) % n, (j - i) % n)
    wrong = total[ring > 0].sum()
    near = total[ring == 1].sum()
    share = near / wrong if wrong > 0 else 1.0
    parts.append(_part(f"wrong views are a neighbour (≥ {NEIGHBOUR_SHARE:.0%} of view errors, "
                       f"{'+'.join(conf)} pooled)", share >= NEIGHBOUR_SHARE,
                       f"{share:.1%} of {int(wrong)} wrong frames"))
    rows_tot = total.sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        err = np.where(rows_tot > 0, 100.0 * (1 - np.diag(total) / rows_tot), np.nan)
    odd, even = np.nanmean(err[0::2]), np.nanmean(err[1::2])
    parts.append(_part("V1, V3, V5, V7 recognised better than the diagonal views (mean error)",
                       None if np.isnan(odd) or np.isnan(even) else odd < even,
                       f"{_f(odd)} vs {_f(even)} %"))
    return parts


def _f(v):
    return "–" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{v:.1f}"


def evaluate_findings(rows, view_confusions=None) -> list:
    """``[{"finding", "holds", "parts": [{"claim", "holds", "detail"}]}]``, in the paper's order."""
    parts = [finding1(rows), finding2(rows), finding3(rows), finding4(rows),
             finding5(view_confusions)]
    return [{"finding": text, "holds": _all(p), "parts": p} for text, p in zip(FINDINGS, parts)]


def paper_as_rows() -> list:
    """The paper's Tables 1–3 shaped like our rows (``ours`` = the paper's value, n = 1):
    the findings must all hold on them (except the view-confusion one, which
    needs matrices the tables do not give)."""
    rows = []
    for t in TABLES:
        for p in PAPER[t]["rows"]:
            if t == T2:
                ours = {"dcs": {k: {f: {"mean": v, "sd": 0.0, "n": 1} for f, v in p[k].items()}
                                for k in ("e_pose", "e_view")}}
            else:
                ours = {d: {k: {"mean": p[k][d], "sd": 0.0, "n": 1}
                            for k in ("e_pose_te", "e_view_te")} for d in ("c64", "dcs")}
            rows.append({"table": t, "paper": p, "ours": ours})
    return rows
