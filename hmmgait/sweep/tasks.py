"""Task functions the sweeps run (each takes JSON arguments and returns JSON).

:func:`evaluate_task` is the unit of ``repro`` and of ``evaluate`` over
seeds and heights: one scenario × height × seed × features × perspective,
scored once (cached by :func:`hmmgait.sweep.scored.scored_scenario`) and
decoded by each decoder named, returning DESIGN.md report records.
"""
from __future__ import annotations

__all__ = ["evaluate_task", "evaluate_tasks"]


def evaluate_task(scenario: str, height=None, seed: int = 0, frames=None,
                  perspective: str = "off", features: str = "hog", decoders=None,
                  decoder_options=None, init_label=None, motion_cue: float = 0.0,
                  decoder_seed: int = 0, models: str | None = None) -> list:
    """Report records (one per decoder) of one scored scenario.

    ``decoders`` defaults to every registered decoder; ``decoder_options``
    is ``{decoder: {option: value}}``; ``init_label`` a 1-based MATLAB label
    every decoder starts from (None: each decoder's own start); ``models``
    a bank folder instead of the default bank.
    """
    from hmmgait.decode import registry
    from hmmgait.evaluation.scenarios import decode_and_score
    from hmmgait.graph.states import DEFAULT_STATE_SPACE
    from hmmgait.sweep.scored import default_models, scored_scenario

    prepared = scored_scenario(scenario, height=height, seed=seed, frames=frames,
                               perspective=perspective, features=features, models=models)
    bank, _ = default_models(features, models)
    init_state = None if init_label is None else DEFAULT_STATE_SPACE.from_label(int(init_label))
    records, _, _ = decode_and_score(prepared, bank, list(decoders or registry.available()),
                                     decoder_options or {}, init_state=init_state,
                                     seed=decoder_seed, motion_cue=float(motion_cue))
    return records


def evaluate_tasks(scenarios, heights=(None,), seeds=(0,), **common):
    """The :class:`~hmmgait.sweep.runner.Task` list of a scenario × height × seed grid.

    Defaults are resolved before they become a task's arguments (its cache
    key): a height of None is the scenario's own, and no decoders / no options
    is every registered decoder with its defaults — so the same run asked for
    in two spellings is one cached result.
    """
    from hmmgait.decode import registry
    from hmmgait.sweep.runner import Task
    from hmmgait.sweep.scored import resolved_height

    common = dict(common)
    if "decoders" in common:
        common["decoders"] = list(common["decoders"] or registry.available())
    if "decoder_options" in common:
        common["decoder_options"] = {k: v for k, v in (common["decoder_options"] or {}).items()
                                     if v}
    tasks = []
    for s in scenarios:
        for h in dict.fromkeys(resolved_height(s, h) for h in heights):
            for seed in seeds:
                tasks.append(Task("hmmgait.sweep.tasks:evaluate_task",
                                  dict(scenario=s, height=h, seed=int(seed), **common),
                                  label=f"{s}{'' if h is None else f' h{h:g}'} seed {seed}"))
    return tasks
