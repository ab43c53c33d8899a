"""Walker kinematics against real gait: do the walker's knee and thigh move like a person's?

Question: binned by each limb's own gait phase (20 bins, heel strike at 0,
DESIGN.md's coordinate-based strike), how far are the walker's knee-flexion
and thigh-angle curves from the two shared motion captures and from a
published normative curve (Perry & Burnfield 2010, hand-transcribed in
hmmgait/synth/walker.py) — does the walker have one swing knee peak near
φ ≈ 0.7 and a loading-response flexion near φ ≈ 0.15?

Set-up: for each leg model of --legs (Subject.legs; default both: the
default "classic" legs and the opt-in "person" legs) the default body
(Subject(): 1.75 m, 110 steps/min, 0.70 m steps) and 20 walkers drawn by
draw_walker (seed 0; 0.7–2.2 m/s; the same 20 for each model) on a
straight line with their exact phase; the shared figure-8 capture and the
shared straight walk (phase from their heel strikes, heading from the
hips; ../shared/reference/mocap, test material only: nothing is fitted to
them); the normative curves as transcribed.  RMS differences in degrees
over the 20 bins; the knee's swing peak (bins 0.5–1) and loading-response
peak (bins 0–0.3) with their bin starts.  No bank, no rendering: seconds.

Answer (run of 2026-12-24): classic legs (the default, unchanged): one
swing knee peak, 60.7° in the φ 0.75–0.80 bin, loading-response flexion
17.6° at φ 0.15–0.20; knee RMS per phase bin 7.1° to the figure-8
capture, 12.4° to the straight capture, 5.5° to the normative curve; the
20 drawn walkers 6.2–12.4° to the figure-8 capture (median 9.1°).  Person
legs (opt-in, issue 20 item 1: own knee and thigh targets between the norm
and the captures, heel rise from terminal stance, landing foot 0.44 of a
step ahead of the pelvis): swing peak 63.8° at φ 0.70–0.75, loading
21.8° at 0.15–0.20; knee RMS 6.5° to the figure-8 capture, 9.1° to the
straight capture, 10.3° to the norm (the norm is less flexed in stance
than both captures); the drawn walkers 5.9–11.8° (median 8.7°).  The
straight capture ("youthful" style) keeps its knee bent more through
stance (≥ 13°, a 39° loading peak): 7.7° from the figure-8 capture,
12.9° from the norm.
Silhouettes (--silhouettes, the default walker, h = 10 m, d = 30 m,
160×96): the capture's shoulder rows are 7–8 px narrower than our
walker's on its path (33–34 vs 41 px: its skeleton's arm joints are
0.10 m from the midline) and its legs show a gap on 29–34 % of the shin
rows (our walker: 6–7 %; 4–8 % with the person legs, s6-knee run of
2026-12-24).
"""
from __future__ import annotations

from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments._common import finish, header_answer, header_question, parser  # noqa: E402

NAME = "walker_realism"
N_BINS = 20
N_DRAWN = 20
FIGURE = ROOT / "docs" / "figures" / "walker-joint-angles.png"
#: the curves behind the figure, one row per phase bin (beside the figure)
CAPTURES = {"figure-8 capture": "figure8_walk_13joints_30fps.npz",
            "straight capture": "straight_walk_youthful_13joints_30fps_metric.npz"}


def normative_curves(n_bins: int = N_BINS) -> dict:
    """The transcribed normative curves at the bins' centres (degrees)."""
    from hmmgait.synth.walker import NORMATIVE_KNEE_DEG, NORMATIVE_THIGH_DEG, normative_curve
    c = (np.arange(n_bins) + 0.5) / n_bins
    return {"knee": normative_curve(c, NORMATIVE_KNEE_DEG),
            "thigh": normative_curve(c, NORMATIVE_THIGH_DEG)}


#: leg models compared by default (Subject.legs): the default and the opt-in one
LEGS = ("classic", "person")


def _walker_name(legs: str) -> str:
    return f"walker ({legs} legs{', default' if legs == 'classic' else ''})"


def _drawn_name(legs: str) -> str:
    return f"walkers drawn, {legs} legs (mean of {N_DRAWN})"


def curves(legs=LEGS) -> dict:
    """name → {"knee", "thigh"} (n_bins,) for the walkers (one default body and
    N_DRAWN drawn walkers per leg model in ``legs``), the captures and the norm.
    ``out["_drawn"][legs]``: the drawn walkers' own curves."""
    from dataclasses import replace
    from hmmgait.synth.gait_angles import motion_curves, walker_curves
    from hmmgait.synth.motion import load_motion
    from hmmgait.synth.walker import Subject, draw_walker
    from hmmgait.util.reference import reference_dir

    out = {"_drawn": {}}
    for lm in legs:
        out[_walker_name(lm)] = walker_curves(Subject(legs=lm), N_BINS)
        rng = np.random.default_rng(0)             # the same walkers for every leg model
        drawn = [walker_curves(replace(draw_walker(rng), legs=lm), N_BINS) for _ in range(N_DRAWN)]
        out[_drawn_name(lm)] = {k: np.mean([d[k] for d in drawn], 0) for k in ("knee", "thigh")}
        out["_drawn"][lm] = drawn
    ref = reference_dir()
    for name, fn in CAPTURES.items():
        path = None if ref is None else Path(ref) / "mocap" / fn
        if path is not None and path.is_file():
            out[name] = motion_curves(*load_motion(path), N_BINS)
    out["normative (Perry & Burnfield 2010)"] = normative_curves()
    return out


def summary_rows(cs: dict) -> list:
    from hmmgait.synth.gait_angles import rms_difference
    target = cs.get("figure-8 capture")
    straight = cs.get("straight capture")
    norm = cs["normative (Perry & Burnfield 2010)"]
    starts = np.arange(N_BINS) / N_BINS
    rows = []
    for name, c in cs.items():
        if name.startswith("_"):
            continue
        knee = c["knee"]
        swing = starts >= 0.5
        load = starts < 0.3
        rows.append({
            "curve": name,
            "knee_rms_vs_capture": None if target is None else rms_difference(knee, target["knee"]),
            "thigh_rms_vs_capture": None if target is None else rms_difference(c["thigh"], target["thigh"]),
            "knee_rms_vs_straight": None if straight is None else rms_difference(knee, straight["knee"]),
            "knee_rms_vs_normative": rms_difference(knee, norm["knee"]),
            "swing_peak_deg": float(np.nanmax(knee[swing])),
            "swing_peak_phase": float(starts[swing][int(np.nanargmax(knee[swing]))]),
            "loading_peak_deg": float(np.nanmax(knee[load])),
            "loading_peak_phase": float(starts[load][int(np.nanargmax(knee[load]))])})
    for lm, ds in (cs["_drawn"].items() if target is not None else ()):
        drawn = [rms_difference(d["knee"], target["knee"]) for d in ds]
        rows.append({"curve": f"walkers drawn, {lm} legs, knee RMS vs capture: min / median / max",
                     "knee_rms_vs_capture": float(np.median(drawn)),
                     "thigh_rms_vs_capture": None, "knee_rms_vs_normative": None,
                     "knee_rms_vs_straight": None,
                     "swing_peak_deg": float(np.min(drawn)), "swing_peak_phase": None,
                     "loading_peak_deg": float(np.max(drawn)), "loading_peak_phase": None})
    return rows


def figure(cs: dict):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = (np.arange(N_BINS) + 0.5) / N_BINS
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    colour = {"classic": "C0", "person": "C2"}
    styles = {**{_walker_name(lm): dict(color=colour.get(lm), lw=2.2) for lm in cs["_drawn"]},
              **{_drawn_name(lm): dict(color=colour.get(lm), lw=1.2, ls="--") for lm in cs["_drawn"]},
              "figure-8 capture": dict(color="C3", lw=2.0),
              "straight capture": dict(color="C1", lw=1.5),
              "normative (Perry & Burnfield 2010)": dict(color="k", lw=1.2, ls=":")}
    for ax, key, label in zip(axes, ("knee", "thigh"),
                              ("knee flexion (°)", "thigh from vertical, forward + (°)")):
        for lm, ds in cs["_drawn"].items():
            for d in ds:
                ax.plot(x, d[key], color=colour.get(lm), alpha=0.08, lw=0.8)
        for name, c in cs.items():
            if not name.startswith("_"):
                ax.plot(x, c[key], label=name, **styles.get(name, {}))
        ax.set_xlabel("limb's own gait phase (heel strike at 0)")
        ax.set_ylabel(label)
        ax.axvline(0.62, color="grey", lw=0.6)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[0].set_title("knee: walker vs captures vs normative (20 phase bins)")
    axes[1].set_title("thigh (grey line: normative toe-off)")
    fig.tight_layout()
    return fig


def write_csv(cs: dict, path) -> None:
    """The plotted curves (degrees) per phase bin: bin start, bin centre, then
    ``<curve> knee`` and ``<curve> thigh`` columns (NaN: no samples)."""
    import csv
    names = [n for n in cs if not n.startswith("_")]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["phase_bin_start", "phase_bin_centre"]
                   + [f"{n} {k}" for n in names for k in ("knee", "thigh")])
        for i in range(N_BINS):
            w.writerow([f"{i / N_BINS:.3f}", f"{(i + 0.5) / N_BINS:.3f}"]
                       + [f"{float(cs[n][k][i]):.2f}" for n in names for k in ("knee", "thigh")])


SILHOUETTES = ROOT / "docs" / "figures" / "straight-walk-silhouettes.png"


def _leg_gap_share(sil: np.ndarray, lo: int, hi: int) -> float:
    """Share of rows lo…hi px above the silhouette's bottom that cross two legs."""
    out = []
    for x in sil:
        rows = np.flatnonzero(x.any(1))
        if rows.size == 0:
            continue
        b = rows[-1]
        for k in range(lo, hi):
            r = np.diff(np.concatenate([[0], x[b - k].astype(np.int8), [0]]))
            out.append(np.count_nonzero(r == 1) >= 2)
    return float(np.mean(out)) if out else float("nan")


def straight_walk_silhouettes(path):
    """The shared straight walk and our walker on its path (the same-path control),
    away (as recorded) and towards (turned 180° about z), through the ``--motion``
    camera at h = 10 m, d = 30 m: 160×96 silhouettes (T, 160, 96) and pose labels."""
    from hmmgait.run.pipeline import features_from_masks
    from hmmgait.synth.motion import load_motion
    from hmmgait.synth.scenarios import generate_motion
    from hmmgait.vision.segment import SegmentParams
    joints, fps = load_motion(path)
    out = {}
    for direction, j in (("away", joints), ("towards", joints * np.array([-1.0, -1.0, 1.0]))):
        for who, control in (("capture", False), ("our walker", True)):
            r = generate_motion(j, fps, height=10.0, distance=30.0, rgb=False, progress=False,
                                control=control)
            fs = features_from_masks(r.masks, SegmentParams(), progress=False)
            out[(direction, who)] = (fs.silhouettes, r.labels["pose"])
    return out


def silhouette_rows_and_figure(sils):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = []
    fig, axes = plt.subplots(2, 5, figsize=(13, 6.5),
                             gridspec_kw={"width_ratios": [1, 1, 1, 1, 2.2]})
    for i, ((direction, who), (sil, pose)) in enumerate(sils.items()):
        T = len(sil)
        mid = np.arange(T // 4, 3 * T // 4)
        tiles = []
        for P in (1, 3, 5, 7):
            idx = mid[pose[mid] == P]
            tiles.append(sil[idx[0]] if idx.size else np.zeros_like(sil[0]))
        ax = axes[i // 2, 2 * (i % 2)]
        ax.imshow(np.hstack(tiles[:2]), cmap="gray")
        ax.set_title(f"{who}, {direction}: P1, P3", fontsize=8)
        ax.axis("off")
        ax = axes[i // 2, 2 * (i % 2) + 1]
        ax.imshow(np.hstack(tiles[2:]), cmap="gray")
        ax.set_title("P5, P7", fontsize=8)
        ax.axis("off")
        width = sil.astype(float).sum(2).mean(0)
        axes[i // 2 if False else (0 if direction == "away" else 1), 4].plot(
            width, np.arange(len(width)), label=who, lw=1.8 if who == "capture" else 1.2)
        rows.append({"walk": f"{who}, {direction}",
                     "shoulder_row_width_px": float(width[55:75].mean()),
                     "hip_row_width_px": float(width[76:92].mean()),
                     "leg_gap_share_mid": _leg_gap_share(sil, 15, 30),
                     "leg_gap_share_low": _leg_gap_share(sil, 30, 45)})
    for ax, direction in zip(axes[:, 4], ("away", "towards")):
        ax.invert_yaxis()
        ax.set_xlabel("mean width (px) of the 160×96 silhouette row")
        ax.set_ylabel("row")
        ax.set_title(f"width profile, {direction}", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return rows, fig


def main(argv=None):
    p = parser(__doc__)
    p.add_argument("--figure", default=str(FIGURE), help=f"joint-angle figure (default {FIGURE})")
    p.add_argument("--silhouettes", action="store_true", help="also render the shared straight "
                   f"walk and its control both ways: width profiles, leg gaps, {SILHOUETTES.name}")
    p.add_argument("--legs", default=",".join(LEGS),
                   help="comma-separated leg models (Subject.legs) to compare (default "
                        f"{','.join(LEGS)}; the silhouettes use the default walker)")
    args = p.parse_args(argv)
    from hmmgait.synth.walker import LEG_MODELS
    legs = tuple(v.strip() for v in args.legs.split(",") if v.strip())
    bad = [v for v in legs if v not in LEG_MODELS]
    if bad or not legs:
        p.error(f"--legs {args.legs!r}: unknown leg model(s) {bad}; choose from {sorted(LEG_MODELS)}")
    t0 = time.perf_counter()
    cs = curves(legs)
    rows = summary_rows(cs)
    fig = figure(cs)
    Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.figure, dpi=110, bbox_inches="tight")
    write_csv(cs, Path(args.figure).with_suffix(".csv"))
    extra = {}
    from hmmgait.util.reference import reference_dir
    ref = reference_dir()
    straight = None if ref is None else Path(ref) / "mocap" / CAPTURES["straight capture"]
    if args.silhouettes and straight is not None and straight.is_file():
        sil_rows, sil_fig = silhouette_rows_and_figure(straight_walk_silhouettes(straight))
        sil_fig.savefig(SILHOUETTES, dpi=100, bbox_inches="tight")
        extra["straight_walk_silhouettes"] = sil_rows
    return finish(args.out, NAME, argv if argv is not None else sys.argv[1:],
                  time.perf_counter() - t0, question=header_question(__doc__),
                  setup=" ".join(__doc__.split("Set-up:", 1)[1].split("Answer")[0].split()),
                  answer=header_answer(__doc__), rows=rows,
                  columns=["curve", "knee_rms_vs_capture", "knee_rms_vs_straight", "thigh_rms_vs_capture",
                           "knee_rms_vs_normative", "swing_peak_deg", "swing_peak_phase",
                           "loading_peak_deg", "loading_peak_phase"],
                  headers=["curve", "knee RMS vs fig-8 (°)", "knee RMS vs straight (°)",
                           "thigh RMS vs fig-8 (°)",
                           "knee RMS vs norm (°)", "swing knee peak (°)", "at φ",
                           "loading peak (°)", "at φ"],
                  figure=fig, extra={**extra, "curves": {k: v for k, v in cs.items()
                                                         if not k.startswith("_")}})


if __name__ == "__main__":
    main()
