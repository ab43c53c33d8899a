"""``hmmgait train``: fit the classifier bank (C64 + 64 C4) on labelled silhouettes.

    hmmgait train --data DIR [DIR …] --features hog --out MODEL_DIR [--seed N]
                  [--masks clean|front-end|both] [--front-end-scenes N]
                  [--front-end-frames F] [--front-end-per-class K]
                  [--front-end-samples FILE.npz]
                  [--calibration-fraction F] [--coding onevsone|onevsall] [--no-c64]
                  [--no-refit] [--n-jobs N] [--quiet]

``--masks clean`` (the default) reads one or more synth folders (``hmmgait
synth``: ``silhouettes.npz`` and ``labels.csv``) and turns every mask into
features (:func:`hmmgait.run.training.load_training_data`); ``--masks
front-end`` renders RGB training scenes and trains on the silhouettes the
people front end cuts from them, each with the label of the rendered person
it matches (:mod:`hmmgait.run.front_end_data`; no ``--data``); ``--masks
both`` uses the ``--data`` folders and the front-end source together.  Then
it fits, calibrates and saves
the bank (:func:`hmmgait.run.training.fit_bank`), which writes
``MODEL_DIR/training_report.json``: sample counts, absent
states, held-out accuracy of C64 and of the C4s, calibration figures
(ECE, Brier, log loss) before and after, timings and the model's size.
"""
from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

from hmmgait.commands._checks import input_folder, output_folder
from hmmgait.errors import HmmgaitError
# the command's library calls (tests replace load_training_data here)
from hmmgait.run.training import REPORT_NAME, fit_bank, load_training_data  # noqa: F401


def add_arguments(parser) -> None:
    parser.add_argument("--data", nargs="+", default=None, metavar="DIR",
                        help="synth folder(s) with silhouettes.npz and labels.csv "
                             "(e.g. from `hmmgait synth --scenario train --no-rgb`); needed "
                             "by --masks clean and both")
    parser.add_argument("--masks", choices=("clean", "front-end", "both"), default="clean",
                        help="training silhouettes: the --data folders' clean masks (default), "
                             "the people front end's masks of rendered RGB scenes "
                             "(run/front_end_data.py; seeded by --seed), or both")
    parser.add_argument("--front-end-scenes", type=int, default=40, metavar="N",
                        help="--masks front-end/both: training scenes rendered (default 40)")
    parser.add_argument("--front-end-frames", type=int, default=90, metavar="F",
                        help="--masks front-end/both: frames per scene, 30 fps (default 90)")
    parser.add_argument("--front-end-per-class", type=int, default=48, metavar="K",
                        help="--masks front-end/both: at most K front-end silhouettes per "
                             "state (default 48, as the clean train preset; 0 = all)")
    parser.add_argument("--front-end-samples", metavar="FILE.npz", default=None,
                        help="--masks front-end/both: read the front-end silhouettes from FILE "
                             "when it exists (made with the same seed, settings and code), "
                             "else make them and save them there (.npz + JSON, no pickle)")
    parser.add_argument("--features", choices=("hog", "cnn"), default="hog",
                        help="feature extractor (default hog, the paper's 32292-value HOG)")
    parser.add_argument("--cnn-weights", metavar="FILE",
                        help="--features cnn: AlexNet weights (.npz, `hmmgait convert` writes "
                             "them from torchvision/Caffe layouts) or a small-CNN file; default "
                             "the small CNN hmmgait trains on the built-in train preset (cached)")
    parser.add_argument("--out", required=True, metavar="MODEL_DIR", help="output model folder")
    parser.add_argument("--seed", type=int, default=0, help="held-out split seed (default 0)")
    parser.add_argument("--calibration-fraction", type=float, default=0.2,
                        help="fraction of each state's samples held out for calibration "
                             "(default 0.2; 0 = no calibration)")
    parser.add_argument("--coding", choices=("onevsone", "onevsall"), default=None,
                        help="ECOC coding of C64 and the C4s (default: onevsone for hog, "
                             "onevsall for cnn, as the paper)")
    parser.add_argument("--no-refit", action="store_true",
                        help="keep the classifiers fitted without the held-out part (default: "
                             "refit on all samples after calibrating, keeping the temperatures)")
    parser.add_argument("--no-c64", action="store_true",
                        help="train the 64 C4s only (as the authors' release)")
    parser.add_argument("--n-jobs", type=int, default=None,
                        help="threads fitting binary learners (default 1)")
    parser.add_argument("--quiet", action="store_true", help="print only the summary line")


def run(args) -> int:
    log = (lambda *a, **k: None) if args.quiet else (lambda *a, **k: print(*a, **k))
    progress = sys.stderr.isatty() and not args.quiet
    masks = getattr(args, "masks", "clean")
    if masks == "front-end" and args.data:
        raise HmmgaitError("--masks front-end renders its own scenes: drop --data (or use "
                           "--masks both to add the folders' clean masks)")
    if masks != "front-end" and not args.data:
        raise HmmgaitError(f"--masks {masks} needs --data DIR [DIR …] (synth folders of clean "
                           "masks); --masks front-end needs none")
    for d in args.data or ():
        input_folder(d, "--data", "a synth folder with silhouettes.npz and labels.csv")
    out = Path(args.out)
    output_folder(out, "--out")
    cnn_weights = getattr(args, "cnn_weights", None)
    if cnn_weights is not None and args.features != "cnn":
        raise HmmgaitError("--cnn-weights needs --features cnn")
    if masks != "clean" and args.features != "hog":
        raise HmmgaitError(f"--masks {masks} needs --features hog (the front end cuts "
                           "silhouettes, not the RGB crops a CNN reads)")
    fe_params = None
    if getattr(args, "front_end_samples", None) and masks == "clean":
        raise HmmgaitError("--front-end-samples needs --masks front-end or both")
    if masks != "clean":
        from hmmgait.run.front_end_data import FrontEndDataParams
        for flag, v in (("--front-end-scenes", args.front_end_scenes),
                        ("--front-end-frames", args.front_end_frames)):
            if v < 1:
                raise HmmgaitError(f"{flag} must be ≥ 1, got {v}")
        if args.front_end_per_class < 0:
            raise HmmgaitError(f"--front-end-per-class must be ≥ 0, got "
                               f"{args.front_end_per_class}")
        fe_params = FrontEndDataParams(n_scenes=args.front_end_scenes,
                                       frames=args.front_end_frames,
                                       per_class=args.front_end_per_class or None)
    if not 0.0 <= args.calibration_fraction < 1.0:
        raise HmmgaitError(f"--calibration-fraction must be in [0, 1), got "
                           f"{args.calibration_fraction}")
    coding = args.coding or ("onevsone" if args.features == "hog" else "onevsall")

    t0 = time.perf_counter()
    extractor = None
    if args.features == "cnn":          # the RGB crop through a fixed CNN (cnn_workflow)
        from hmmgait.run.cnn_workflow import resolve_extractor, synth_training_data
        extractor = resolve_extractor(cnn_weights, seed=args.seed, progress=progress, log=log)
        t0 = time.perf_counter()
        X, y, per, params = synth_training_data(args.data, extractor, progress, log)
    else:
        X, y, per, params = training_data(args.data or [], masks, fe_params, args.seed,
                                          progress, log,
                                          getattr(args, "front_end_samples", None))
    t_feat = time.perf_counter() - t0
    log(f"[train] fitting {'C4s' if args.no_c64 else 'C64 + 64 C4'} ({coding}) on {len(y)} "
        f"samples × {X.shape[1]} features…")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        try:
            bank, report = fit_bank(X, y, per, params, out, features=args.features,
                                    extractor=extractor, seed=args.seed,
                                    calibration_fraction=args.calibration_fraction,
                                    coding=coding, fit_c64=not args.no_c64,
                                    refit=not args.no_refit, n_jobs=args.n_jobs,
                                    progress=progress, seconds_features=t_feat)
        finally:                             # one line each, not Python's file:line + source
            for w in caught:
                print(f"hmmgait train: warning: {w.message}", file=sys.stderr)
    rep = report

    if rep["absent_states"]:
        log(f"[train] states without training samples (never predicted): {rep['absent_states']}")
    if "c64" in rep:
        c = rep["c64"]
        log(f"[train] C64 held-out accuracy {100 * c['after']['accuracy']:.1f} % "
            f"(n={c['after']['n']}); τ {c['temperature_after']:.4g}: ECE "
            f"{c['before']['ece']:.3f}→{c['after']['ece']:.3f}, Brier "
            f"{c['before']['brier']:.3f}→{c['after']['brier']:.3f}, log loss "
            f"{c['before']['log_loss']:.3f}→{c['after']['log_loss']:.3f}")
        if "coupling" in c:
            k = c["coupling"]["after"]
            log(f"[train] C64 pairwise coupling (slope {c['coupling']['pair_slope']:.3g}): "
                f"accuracy {100 * k['accuracy']:.1f} %, ECE {k['ece']:.3f}, Brier "
                f"{k['brier']:.3f}, log loss {k['log_loss']:.3f} → C64 uses "
                f"{rep['c64_calibration']}")
    if "c4" in rep:
        c = rep["c4"]
        tau = c["temperature_after"]
        tau_s = f"{tau:.4g}" if isinstance(tau, float) else "per C4"
        log(f"[train] C4 held-out accuracy mean {100 * rep['c4_heldout_accuracy_mean']:.1f} %, "
            f"worst {100 * rep['c4_heldout_accuracy_worst']:.1f} %; τ {tau_s}: ECE "
            f"{c['before']['ece']:.3f}→{c['after']['ece']:.3f}, Brier "
            f"{c['before']['brier']:.3f}→{c['after']['brier']:.3f}, log loss "
            f"{c['before']['log_loss']:.3f}→{c['after']['log_loss']:.3f}")
    for line in verdicts(rep):
        log(line)
    print(f"trained {out}: {len(y)} samples, {bank.c64_n_learners} C64 + "
          f"{rep['c4_learners']} C4 learners in {rep['seconds_fit']:.1f} s "
          f"(with calibration{' and refit' if rep['refit_on_all'] else ''} "
          f"{rep['seconds_fit_calibrate_refit']:.1f} s; features {t_feat:.1f} s), "
          f"{report['model_bytes'] / 1e6:.1f} MB")
    return 0


def training_data(dirs, masks: str, fe_params, seed: int, progress: bool, log,
                  samples_file=None):
    """HOG features and states of the ``--masks`` choice: the clean folders, the
    front-end source, or both stacked (one per-source record each)."""
    import numpy as np

    from hmmgait.run.front_end_data import load_front_end_data

    Xs, ys, per, params = [], [], [], None
    if masks in ("clean", "both"):
        X, y, per, params = load_training_data(dirs, "hog", progress, log)
        Xs.append(X)
        ys.append(y)
    if masks in ("front-end", "both"):
        X, y, rec, fe_seg = load_front_end_data(seed, fe_params, "hog", progress, log,
                                                samples_file=samples_file)
        if params is not None and params != fe_seg:       # pragma: no cover
            raise HmmgaitError("the clean folders and the front-end source were normalised "
                               "with different segmentation settings")
        params = fe_seg
        Xs.append(X)
        ys.append(y)
        per = list(per) + [rec]
    return np.concatenate(Xs), np.concatenate(ys), per, params


def verdicts(rep: dict) -> list:
    """What the held-out figures mean, one line each (definitions: docs/metrics.md).

    Accuracy is judged against chance (1/64 for the C64, 1/4 for a C4) and
    against what the built-in benchmark gives (C64 ≈ 50 %: neighbouring poses
    and the mirrored view look alike from one frame, which is why the paper
    decodes sequences); calibration by the expected calibration error (ECE,
    the gap between the stated probability and the observed frequency:
    < 0.05 good, < 0.10 fair).  τ is the temperature that turns SVM losses
    into probabilities, fitted on the held-out split; it has no good or bad
    value of its own.
    """
    out = []

    def ece_word(e):
        return "good" if e < 0.05 else ("fair" if e < 0.10 else "POOR: probabilities overstate or understate")

    if "c64" in rep:
        c = rep["c64"]["after"]
        acc = 100 * c["accuracy"]
        if acc >= 35:
            word = ("fine: single frames of neighbouring poses look alike; the decoders use "
                    "the sequence and do much better")
        elif acc >= 15:
            word = "low: expect weak decoding (too few samples per class?)"
        else:
            word = "ALARMING: near chance — wrong labels, features or data"
        out.append(f"[train] verdict: C64 held-out accuracy {acc:.1f} % vs chance 1.6 % — {word}; "
                   f"calibration (ECE {c['ece']:.3f}) {ece_word(c['ece'])}")
    if "c4" in rep and "c4_heldout_accuracy_mean" in rep:
        acc = 100 * rep["c4_heldout_accuracy_mean"]
        word = ("fine" if acc >= 60 else "low" if acc >= 35 else "ALARMING: near chance")
        e = rep["c4"]["after"]["ece"]
        out.append(f"[train] verdict: C4 held-out accuracy {acc:.1f} % vs chance 25 % (the four "
                   f"successors of a state) — {word}; calibration (ECE {e:.3f}) {ece_word(e)}")
    return out
