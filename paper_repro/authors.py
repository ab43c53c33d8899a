"""The authors' 100 real frames (uav-circle-h10) with their classifiers, beside our bank.

When the reference data is present (:func:`hmmgait.util.reference.reference_dir`):
the frames are segmented as the authors did (ROI 100,50,950,660), scored by
the authors' C4 classifiers (:func:`hmmgait.classify.matlab.load_matlab_bank`)
and by our default bank (trained only on synthetic walkers), and decoded:
the authors' DCS from label 37 (their published set-up) is the reference
run; every other run is compared with it frame by frame (pose within one
step, same view) — there is no ground truth for these frames.  Absent
data → one row saying so.

``python -m paper_repro.authors`` prints the rows as JSON.
"""
from __future__ import annotations

import json
import sys

import numpy as np

from hmmgait.errors import HmmgaitError

ROI = (100, 50, 950, 660)
INIT_LABEL = 37


def _compare(name, bank, r, ref) -> dict:
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
    return {"decoder": name, "bank": bank, "pose_changes": int(r.pose_changes),
            "pose_near_published": float(np.mean(SS.pose_distance(r.poses, ref.poses) <= 1)),
            "view_same_published": float(np.mean(r.views == ref.views)),
            "first_view": int(r.views[0]), "last_view": int(r.views[-1])}


def authors_inputs(models=None) -> dict:
    """The authors' frames segmented, both banks' scores and the published run.

    ``{"present": False, "reason"}`` when the data is absent, else
    ``{"present": True, "dir", "features" (FeatureSet), "theirs" (their C4
    bank), "published" (their DCS from label 37), "ours" (our default bank's
    scores)}``.  Shared by :func:`authors_rows` and
    :mod:`paper_repro.authors_geometry`.  ``models``: a model folder to use
    instead of the default bank (``None``: the default bank).
    """
    from hmmgait.util.reference import reference_dir

    ref = reference_dir()
    d = None if ref is None else ref / "uav-circle-h10"
    if d is None or not (d / "c4").is_dir() or not (d / "frames").is_dir():
        where = "no reference folder ($HMMGAIT_REFERENCE or ../shared/reference)" if ref is None \
            else f"{d} lacks c4/ or frames/"
        return {"present": False, "reason": f"the authors' data is absent: {where}"}
    from hmmgait.classify.matlab import load_matlab_bank
    from hmmgait.decode.registry import decode
    from hmmgait.decode.scores import BankScores
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS
    from hmmgait.run.pipeline import extract_features
    from hmmgait.run.streaming import score_features
    from hmmgait.run.workflow import default_bank
    from hmmgait.vision.segment import SegmentParams

    fs = extract_features(d / "frames", SegmentParams(roi=ROI), progress=False)
    theirs = load_matlab_bank(d / "c4")
    published = decode("dcs", BankScores(theirs, fs.features, fs.missing),
                       init_state=SS.from_label(INIT_LABEL))
    if models is None:
        bank = default_bank(progress=False, log=lambda *a: None)
    else:
        from hmmgait.classify.store import load_bank
        bank = load_bank(models)
    ours = score_features(bank, fs.features, fs.missing).to_scores(bank.state_space)
    return {"present": True, "dir": d, "features": fs, "theirs": theirs,
            "published": published, "ours": ours}


def authors_rows(log=None) -> dict:
    """``{"present": True, "frames", "missing", "rows": [...]}`` or ``{"present": False, "reason"}``."""
    data = authors_inputs()
    if not data["present"]:
        return data
    from hmmgait.decode.registry import available, decode
    from hmmgait.decode.scores import BankScores
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SS

    d, fs, theirs, published, ours = (data[k] for k in ("dir", "features", "theirs",
                                                        "published", "ours"))
    init = SS.from_label(INIT_LABEL)
    rows = []
    for bank, make in (("authors' C4s", lambda: BankScores(theirs, fs.features, fs.missing)),
                       ("ours (synthetic)", lambda: ours)):
        for name in available():
            # every decoder from the authors' start label (label 37), as they ran DCS
            try:
                r = decode(name, make(), init_state=init)
            except HmmgaitError as exc:     # the authors' release has no C64
                rows.append({"decoder": name, "bank": bank, "not_applicable": str(exc)})
                continue
            rows.append(_compare(name, bank, r, published))
    return {"present": True, "frames": int(len(fs.missing)), "missing": int(np.sum(fs.missing)),
            "roi": ",".join(map(str, ROI)), "init_label": INIT_LABEL, "reference": str(d),
            "rows": rows}


def main(argv=None) -> int:
    print(json.dumps(authors_rows(), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
