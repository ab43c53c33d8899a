"""The sweep runner: order, per-task cache, resume after a kill, failures, joblib and Dask."""
from __future__ import annotations

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from hmmgait.errors import HmmgaitError
from hmmgait.sweep import SweepError, Task, run_sweep, task_key

HERE = Path(__file__).resolve().parent


def tasks(n, log=None, **extra):
    return [Task("sweep_toy:square", {"x": i, "log": str(log) if log else None, **extra})
            for i in range(n)]


def results_in(cache) -> list:
    """The cache's result files (an interrupted atomic write leaves a hidden
    ``.NAME.*.tmp.json`` beside them, which is not a result)."""
    return [f for f in Path(cache).glob("*.json") if not f.name.startswith(".")]


def executions(log) -> list[int]:
    return [int(s) for s in Path(log).read_text().split()] if Path(log).exists() else []


def test_results_in_task_order_and_cached(tmp_path):
    log = tmp_path / "log"
    out = run_sweep(tasks(5, log), cache_dir=tmp_path / "c", progress=False)
    assert [r["sq"] for r in out] == [0, 1, 4, 9, 16]
    assert sorted(executions(log)) == [0, 1, 2, 3, 4]
    files = sorted(results_in(tmp_path / "c"))
    assert len(files) == 5
    saved = json.loads(files[0].read_text())
    assert saved["task"]["fn"] == "sweep_toy:square" and "result" in saved
    # again: nothing runs, same results
    again = run_sweep(tasks(5, log), cache_dir=tmp_path / "c", progress=False)
    assert again == out and len(executions(log)) == 5
    # resume=False runs everything again
    run_sweep(tasks(5, log), cache_dir=tmp_path / "c", progress=False, resume=False)
    assert len(executions(log)) == 10


def test_key_depends_on_arguments_and_code_version():
    t = Task("sweep_toy:square", {"x": 1})
    assert task_key(t, "v1") == task_key(Task("sweep_toy:square", {"x": 1}, label="other"), "v1")
    assert task_key(t, "v1") != task_key(t, "v2")
    assert task_key(t, "v1") != task_key(Task("sweep_toy:square", {"x": 2}), "v1")


def test_bad_tasks_are_refused_clearly():
    with pytest.raises(HmmgaitError, match="package.module:function"):
        Task("no_colon", {})
    with pytest.raises(HmmgaitError, match="JSON"):
        Task("sweep_toy:square", {"x": object()})
    with pytest.raises(HmmgaitError, match="cannot be imported"):
        run_sweep([Task("no_such_module_xyz:f", {})], progress=False)
    with pytest.raises(HmmgaitError, match="--workers"):
        run_sweep(tasks(1), workers=0, progress=False)


def test_a_failing_task_does_not_lose_the_others(tmp_path):
    log = tmp_path / "log"
    ts = tasks(4, log)
    ts[2] = Task("sweep_toy:square", {"x": 2, "log": str(log), "fail": True})
    with pytest.raises(SweepError, match=r"1 of 4 tasks failed.*told to fail"):
        run_sweep(ts, cache_dir=tmp_path / "c", progress=False)
    assert len(results_in(tmp_path / "c")) == 3
    # fixed: only the failed one runs again
    ts[2] = Task("sweep_toy:square", {"x": 2, "log": str(log), "fail": False})
    before = len(executions(log))
    out = run_sweep(ts, cache_dir=tmp_path / "c", progress=False)
    assert [r["sq"] for r in out] == [0, 1, 4, 9]
    assert executions(log)[before:] == [2]


def test_a_killed_sweep_resumes_without_redoing_finished_tasks(tmp_path):
    log, cache = tmp_path / "log", tmp_path / "c"
    script = (f"import sys; sys.path.insert(0, {str(HERE)!r})\n"
              "from hmmgait.sweep import run_sweep, Task\n"
              f"run_sweep([Task('sweep_toy:square', {{'x': i, 'log': {str(log)!r}, 'sleep': 0.4}})"
              f" for i in range(8)], cache_dir={str(cache)!r}, progress=False)\n")
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.time() + 60
        while len(results_in(cache)) < 3 and time.time() < deadline:
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)          # no clean-up: as a killed machine
    finally:
        proc.wait()
    finished = {json.loads(f.read_text())["result"]["x"] for f in results_in(cache)}
    assert 3 <= len(finished) < 8, finished
    before = executions(log)
    out = run_sweep(tasks(8, log, sleep=0.4), cache_dir=cache, progress=False)
    assert [r["sq"] for r in out] == [i * i for i in range(8)]
    rerun = executions(log)[len(before):]
    assert not finished & set(rerun), "a finished task ran again"
    assert set(rerun) == set(range(8)) - finished


def test_joblib_processes_give_the_serial_results(tmp_path):
    serial = run_sweep(tasks(4), cache_dir=tmp_path / "a", progress=False)
    par = run_sweep(tasks(4), cache_dir=tmp_path / "b", workers=2, progress=False)
    assert [r["sq"] for r in par] == [r["sq"] for r in serial]
    assert {r["pid"] for r in par} != {os.getpid()}        # really in other processes


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
    try:
        out = run_sweep(tasks(5), cache_dir=tmp_path / "c", dask=cluster.scheduler_address,
                        progress=False)
    finally:
        cluster.close()
    assert [r["sq"] for r in out] == [0, 1, 4, 9, 16]
    assert os.getpid() not in {r["pid"] for r in out}
    # "local" starts (and closes) its own cluster
    out2 = run_sweep(tasks(6), cache_dir=tmp_path / "c", dask="local", workers=2, progress=False)
    assert [r["sq"] for r in out2] == [i * i for i in range(6)]


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path):
    pytest.importorskip("distributed")
    with pytest.raises(HmmgaitError, match="--dask tcp://127.0.0.1:1.*cannot reach"):
        run_sweep(tasks(1), cache_dir=tmp_path / "c", dask="tcp://127.0.0.1:1", progress=False)
