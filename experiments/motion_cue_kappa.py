"""Motion cue: which strength κ?  The cue's strength against ground truth: rendered crowd scenes
(hmmgait.synth.crowd), where every walker's heading ψ is known, decoded through
the people front end and decode_people as `hmmgait decode --people all` does.
Per κ: heading MAE (decoded ψ vs true ψ) and view within one bin, on the rows
where a track is observed, matched (IoU ≥ 0.5, most rows) and the person walks.
The camera the cue assumes is the scene's own elevation and 46° HFOV (the
synth camera), so this measures the cue, not a wrong camera guess.

Answer (seeds 0,1, the base commit's default bank, 2034 rows): heading MAE
κ 0 / 8 / 16 / 32 = 13.9° / 10.5° / 10.1° / 12.7°, view within one bin
0.957 / 0.973 / 0.973 / 0.962: κ 16 is decode's default.

    PYTHONPATH=. python3 experiments/motion_cue_kappa.py SEEDS MODEL_DIR
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from hmmgait.run.decode_video import DecodeRequest, decode_people  # noqa: E402
from hmmgait.run.inputs import load_models  # noqa: E402
from hmmgait.run.people import score_people  # noqa: E402
from hmmgait.synth.camera import DEFAULT_HFOV_DEG  # noqa: E402
from hmmgait.synth.crowd import make_scene  # noqa: E402
from hmmgait.vision.people import PeopleParams  # noqa: E402
from hmmgait.evaluation.tracking import match_sequence  # noqa: E402

seeds = [int(s) for s in sys.argv[1].split(",")]
bank, feats = load_models(sys.argv[2], None, progress=False)
kappas = (0.0, 8.0, 16.0, 32.0)
acc = {k: [[], []] for k in kappas}
for seed in seeds:
    scene = make_scene("crowd", 150, seed)
    truth = scene.truth()
    seqs, tracks = score_people(scene.source(), bank, people_params=PeopleParams(),
                                features=feats, progress=False)
    seqs = list(seqs)
    elev = float(scene.camera.elevation_deg(0))
    for k in kappas:
        req = DecodeRequest(frames="crowd", decoder="pf-heading-lag", people="all", tracks=True,
                            progress=False, motion_cue=k, elevation=elev, hfov=DEFAULT_HFOV_DEG)
        runs = decode_people(seqs, tracks, range(len(seqs)), req, bank.state_space,
                             image_size=scene.image_size)
        for i, run in runs.items():
            q = seqs[i]
            idx = q.frame_numbers - 1
            p, match = match_sequence(q, truth)
            use = match[:, p] & ~q.missing & (truth.activity[idx, p] == "walking")
            if use.sum() < 15:
                continue
            dec = run.decoding
            err = np.abs((dec.heading_deg[use] - truth.heading_deg[idx[use], p] + 180) % 360 - 180)
            dv = np.abs(dec.views[use] - truth.view[idx[use], p]) % 8
            dv = np.minimum(dv, 8 - dv)
            acc[k][0].append(err)
            acc[k][1].append(dv <= 1)
    print(f"seed {seed}: {len(seqs)} tracks, elevation {elev:.1f}", flush=True)
for k in kappas:
    e = np.concatenate(acc[k][0])
    v = np.concatenate(acc[k][1])
    print(f"kappa {k:g}: rows {e.size}, heading MAE {e.mean():.1f} deg (median {np.median(e):.1f}), "
          f"view within one {v.mean():.3f}")
