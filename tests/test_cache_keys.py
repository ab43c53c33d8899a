"""Caches that hit: the same run asked for in two spellings is one cache entry."""
import json

import pytest

from hmmgait.sweep.runner import task_key
from hmmgait.sweep.tasks import evaluate_tasks


def _one(scenario, height, **kw):
    (t,) = evaluate_tasks([scenario], [height], [0], frames=None, decoders=None,
                          decoder_options=None, **kw)
    return t


@pytest.mark.parametrize("scenario,default", [("s1", 2.0), ("s2", 10.0), ("mobo", 1.2),
                                              ("toward", 10.0)])
def test_default_height_and_explicit_height_are_one_task(scenario, default):
    a, b = _one(scenario, None), _one(scenario, default)
    assert a.kwargs == b.kwargs and a.kwargs["height"] == default
    assert task_key(a, "v") == task_key(b, "v")


def test_another_height_or_decoder_set_is_another_task():
    assert task_key(_one("s2", None), "v") != task_key(_one("s2", 20.0), "v")
    (a,) = evaluate_tasks(["s2"], [None], [0], decoders=None)
    (b,) = evaluate_tasks(["s2"], [None], [0], decoders=["dcs"])
    assert task_key(a, "v") != task_key(b, "v")
    from hmmgait.decode import registry
    (c,) = evaluate_tasks(["s2"], [None], [0], decoders=registry.available())
    assert task_key(a, "v") == task_key(c, "v")          # "all decoders", spelled out


def test_default_height_twice_in_a_list_runs_once():
    assert len(evaluate_tasks(["s1"], [None, 2.0], [0, 1])) == 2


def test_scored_scenario_key_resolves_the_height(tmp_path, monkeypatch):
    """The score cache (shared by evaluate, repro and the experiments) keys s1 and
    s1 at 2 m alike, and s2 at 20 m apart."""
    from hmmgait.sweep import scored

    keys = []

    class Built(Exception):
        pass

    def build(stem, *a, **k):
        keys.append(stem.name)
        raise Built

    monkeypatch.setattr(scored, "_build", build)
    for h in (None, 2.0):
        with pytest.raises(Built):
            scored.scored_scenario("s1", height=h, frames=5, cache_dir=tmp_path)
    with pytest.raises(Built):
        scored.scored_scenario("s2", height=20.0, frames=5, cache_dir=tmp_path)
    assert keys[0] == keys[1] != keys[2]


@pytest.mark.slow
def test_readme_dask_line_after_the_workers_line_recomputes_nothing(tmp_path, capsys):
    """The README's two sweep lines, on a tiny scenario: joblib workers first,
    then the same seeds on a Dask LocalCluster, spelled without --height —
    every task comes from the cache and the records are the same."""
    from hmmgait.cli import main

    common = ["--frames", "12", "--seeds", "0,1", "--decoders", "dcs,hmm-smooth",
              "--no-progress"]
    assert main(["evaluate", "--scenario", "mobo", "--height", "1.2", "--workers", "2",
                 "--json", str(tmp_path / "a.json")] + common) == 0
    capsys.readouterr()
    assert main(["evaluate", "--scenario", "mobo", "--dask", "local", "--workers", "2",
                 "--json", str(tmp_path / "b.json")] + common) == 0
    err = capsys.readouterr().err
    assert "2 of 2 tasks cached" in err and "0 to run" in err, err
    a = json.loads((tmp_path / "a.json").read_text())
    b = json.loads((tmp_path / "b.json").read_text())
    assert a["results"] == b["results"] and len(a["results"]) == 4
    assert [s["seeds"] for s in a["summary"]] == [[0, 1], [0, 1]]
