"""What ``hmmgait evaluate`` does, as one library call: decoders side by side on
synthetic scenarios (through the sweep runner, one cached task per scenario ×
height × seed) and on recorded motions (in this process), and the report.

The command (:mod:`hmmgait.commands.evaluate`) parses and checks the
arguments, builds the decoder configurations once and calls
:func:`run_evaluation`; :func:`report` is the JSON it writes.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["Evaluation", "run_evaluation", "report"]


@dataclass(frozen=True)
class Evaluation:
    """One ``evaluate`` run, checked.

    scenarios, motions : scenario names; motion files (``.npz``).
    heights : camera heights in m (None: the scenario's own).
    seeds : scenario seeds (subjects).
    configs : decoder configurations of the scenario runs (the decoders' seed 0,
        as :func:`hmmgait.sweep.tasks.evaluate_task`'s ``decoder_seed``).
    motion_configs : those of the motion runs (a recording's run: the decoders
        take its seed); None: ``configs``.
    init_state : 0-based state every decoder starts from, or None.
    features, models : ``"hog"``/``"cnn"``; a bank folder (None: the default bank).
    workers, dask, resume : the sweep runner's (``resume`` False: ``--no-cache``).
    out : folder for per-decoder CSVs and plots, or None.
    """

    scenarios: tuple = ()
    motions: tuple = ()
    heights: tuple = (None,)
    seeds: tuple = (0,)
    configs: tuple = ()
    motion_configs: tuple | None = None
    init_label: int | None = None
    init_state: int | None = None
    frames: int | None = None
    perspective: str = "off"
    features: str = "hog"
    models: str | None = None
    motion_cue: float = 0.0
    distance: float = 30.0
    control: bool = False
    workers: int = 1
    dask: str | None = None
    resume: bool = True
    out: str | None = None
    progress: bool = True


def run_evaluation(ev: Evaluation, log=print) -> list:
    """The report records (DESIGN.md) of every scenario and motion run of ``ev``."""
    from hmmgait.errors import HmmgaitError
    from hmmgait.sweep.scored import default_models

    bank, features = default_models(ev.features, ev.models, progress=ev.progress, log=log)
    if ev.features == "hog" and (getattr(bank, "feature_info_", None) or {}).get("name") == "cnn":
        raise HmmgaitError(f"--models {ev.models}: the bank was trained on CNN features; "
                           f"add --features cnn")
    records = _scenario_records(ev)
    if ev.motions:
        records += _motion_records(ev, bank, features)
    return records


def report(records) -> dict:
    """The JSON report of ``records``: ``{"results": …}`` and, over several seeds,
    ``"summary"`` (mean ± sd rows)."""
    from hmmgait.evaluation.tables import seed_summary

    out = {"results": records}
    summary = seed_summary(records)
    if summary:
        out["summary"] = summary
    return out


def _motion_records(ev: Evaluation, bank, features) -> list:
    from hmmgait.evaluation.outputs import write_scenario_outputs
    from hmmgait.evaluation.scenarios import decode_and_score, prepare_motion

    configs = list(ev.configs if ev.motion_configs is None else ev.motion_configs)
    records = []
    for m in ev.motions:
        for h in ev.heights:
            for control in ((False, True) if ev.control else (False,)):
                prepared = prepare_motion(m, height=10.0 if h is None else h,
                                          distance=ev.distance, seed=ev.seeds[0],
                                          control=control, perspective=ev.perspective,
                                          features=features, progress=ev.progress)
                recs, decs, trajs = decode_and_score(prepared, bank, configs,
                                                     init_state=ev.init_state, seed=ev.seeds[0],
                                                     motion_cue=ev.motion_cue)
                records += recs
                if ev.out:
                    write_scenario_outputs(Path(ev.out), prepared, decs, trajs)
    return records


def _scenario_records(ev: Evaluation) -> list:
    """The scenario × height × seed runs, through the sweep runner (cached per run).

    Serially (one worker, no Dask) each scenario is first scored here with
    frame progress bars; the tasks then find it in the score cache.
    """
    from hmmgait.decode.registry import spec
    from hmmgait.sweep import run_sweep
    from hmmgait.sweep.scored import scored_scenario
    from hmmgait.sweep.tasks import evaluate_tasks

    if not ev.scenarios:
        return []
    feats, models = ev.features, ev.models
    # a task's arguments are JSON (its cache key): each configuration crosses as
    # its name and the options that rebuild it
    specs = [spec(c) for c in ev.configs]
    common = dict(frames=ev.frames, perspective=ev.perspective, features=feats,
                  decoders=[name for name, _ in specs],
                  decoder_options={name: opts for name, opts in specs if opts},
                  init_label=ev.init_label, motion_cue=float(ev.motion_cue),
                  models=models)
    tasks = evaluate_tasks(ev.scenarios, ev.heights, ev.seeds, **common)
    if ev.workers == 1 and ev.dask is None:
        for t in tasks:
            k = t.kwargs
            scored_scenario(k["scenario"], height=k["height"], seed=k["seed"], frames=k["frames"],
                            perspective=k["perspective"], features=feats, models=models,
                            progress=ev.progress)
    results = run_sweep(tasks, workers=ev.workers, dask=ev.dask, progress=ev.progress,
                        desc="evaluate", resume=ev.resume)
    records = [r for rs in results for r in rs]
    if ev.out:
        from hmmgait.evaluation.outputs import write_scenario_outputs
        from hmmgait.evaluation.scenarios import decode_and_score
        from hmmgait.sweep.scored import default_models
        bank, _ = default_models(feats, models)
        for t in tasks:
            k = t.kwargs
            prepared = scored_scenario(k["scenario"], height=k["height"], seed=k["seed"],
                                       frames=k["frames"], perspective=k["perspective"],
                                       features=feats, models=models)
            _, decs, trajs = decode_and_score(prepared, bank, list(ev.configs),
                                              init_state=ev.init_state, seed=0,
                                              motion_cue=ev.motion_cue)
            write_scenario_outputs(Path(ev.out), prepared, decs, trajs,
                                   with_seed=len(ev.seeds) > 1)
    return records
