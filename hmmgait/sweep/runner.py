"""One sweep runner for every multi-run job (``repro``, ``experiments/``, ``evaluate``).

A sweep is a list of :class:`Task` — an importable function named
``"package.module:function"`` and its keyword arguments (JSON values).
:func:`run_sweep` runs the tasks that have no cached result and returns
every result in task order:

* in this process (``workers=1``, no Dask) — easiest to debug;
* in ``workers`` joblib (loky) processes (the default for ``workers > 1``);
* on a Dask cluster (``dask="tcp://host:8786"``, or ``dask="local"`` for a
  :class:`distributed.LocalCluster` of ``workers`` processes started here).

Each finished task's result is written at once to
``cache_dir/<key>.json``, where the key hashes the function, its arguments
and the code version (the source of the ``hmmgait`` package and of the
task's own module).  An interrupted sweep (Ctrl-C, a killed machine)
therefore resumes where it stopped: run it again and only the unfinished
tasks run.  A task that raises is not cached; the others finish, and then
:class:`SweepError` lists every failed task with its error.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import hashlib
import importlib
import importlib.util
import json
from pathlib import Path
import sys
import time
import traceback

from hmmgait.errors import HmmgaitError
from hmmgait.util.atomic import write_text
from hmmgait.util.progress import progress_bar

__all__ = ["Task", "SweepError", "run_sweep", "code_version", "task_key", "default_sweep_cache"]


class SweepError(HmmgaitError):
    """Some tasks of a sweep failed (the message lists them; the rest are cached)."""


@dataclass(frozen=True)
class Task:
    """One unit of a sweep.

    fn : ``"package.module:function"`` — importable in every worker.
    kwargs : JSON-able keyword arguments; together with ``fn`` and the code
        version they are the task's identity (its cache key).
    label : short text for progress and error messages (not part of the key).
    """

    fn: str
    kwargs: dict = field(default_factory=dict)
    label: str = ""

    def __post_init__(self):
        if ":" not in self.fn:
            raise HmmgaitError(f"Task fn must look like 'package.module:function', got {self.fn!r}")
        try:
            json.dumps(self.kwargs, sort_keys=True)
        except TypeError as exc:
            raise HmmgaitError(f"task {self.fn}: arguments must be JSON values ({exc})") from None

    @property
    def name(self) -> str:
        return self.label or f"{self.fn.rpartition(':')[2]}({_short(self.kwargs)})"


def _short(kwargs: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in kwargs.items())


def default_sweep_cache() -> Path:
    """``$HMMGAIT_CACHE/sweeps`` (or ``~/.cache/hmmgait/sweeps``)."""
    from hmmgait.run.workflow import default_cache_dir
    return default_cache_dir() / "sweeps"


_CODE_CACHE: dict = {}


def code_version(fn: str) -> str:
    """Hash of the ``hmmgait`` package's source and of ``fn``'s module file.

    Any edit to the library or to the task's script gives new keys, so a
    cached result never outlives the code that produced it.
    """
    module = fn.partition(":")[0]
    if module in _CODE_CACHE:
        return _CODE_CACHE[module]
    from hmmgait.util.fingerprint import source_hash
    pkg = Path(__file__).resolve().parent.parent
    h = hashlib.sha1(source_hash(pkg.parent, [pkg.name]).encode())
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        raise HmmgaitError(f"task module {module!r} cannot be imported (is it on sys.path?)")
    origin = Path(spec.origin).resolve()
    if pkg not in origin.parents:                 # a script outside the package
        h.update(origin.read_bytes())
    _CODE_CACHE[module] = h.hexdigest()[:16]
    return _CODE_CACHE[module]


def task_key(task: Task, version: str | None = None) -> str:
    """The cache key of ``task`` (hex): function, arguments and code version."""
    version = code_version(task.fn) if version is None else version
    text = json.dumps({"fn": task.fn, "kwargs": task.kwargs, "code": version}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def execute(fn: str, kwargs: dict, blas_threads: int | None = 1,
            path: list | None = None) -> dict:
    """Run one task (in a worker): ``{"ok": result}`` or ``{"error": text}``.

    Errors are returned, not raised, so one failed task does not cancel
    the sweep; ``path`` lists the import roots of the tasks' modules (a
    script outside the package imports in a worker started elsewhere).
    """
    for p in path or []:
        if p not in sys.path:
            sys.path.append(p)
    try:
        module, _, name = fn.partition(":")
        func = getattr(importlib.import_module(module), name)
        if blas_threads is not None:
            from threadpoolctl import threadpool_limits
            with threadpool_limits(blas_threads):
                result = func(**kwargs)
        else:
            result = func(**kwargs)
        json.dumps(result)                       # must be cacheable
        return {"ok": result}
    except Exception as exc:                    # noqa: BLE001 - reported per task
        return {"error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(limit=8)}


def _import_root(fn: str):
    """The sys.path entry from which ``fn``'s module imports (None: not found)."""
    module = fn.partition(":")[0]
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        raise HmmgaitError(f"task module {module!r} cannot be imported (is it on sys.path?)")
    root = Path(spec.origin).resolve().parent
    if Path(spec.origin).name == "__init__.py":
        root = root.parent
    for _ in range(module.count(".")):
        root = root.parent
    return str(root)


def _cached(path: Path):
    try:
        return json.loads(path.read_text())["result"]
    except (OSError, ValueError, KeyError):
        return _MISSING


_MISSING = object()


def run_sweep(tasks, *, cache_dir=None, workers: int = 1, dask: str | None = None,
              progress: bool = True, desc: str = "tasks", resume: bool = True,
              log=None) -> list:
    """Run ``tasks`` (skipping those cached) and return their results in order.

    Parameters
    ----------
    tasks : sequence of :class:`Task`
    cache_dir : folder of per-task results (default :func:`default_sweep_cache`).
    workers : processes (joblib), or the LocalCluster's workers with ``dask="local"``.
    dask : None (joblib), ``"local"`` or a scheduler address.
    progress : a bar counting tasks (on a terminal).
    resume : reuse cached results (False: run everything again, overwrite).
    log : callable for one-line messages (default: stderr).

    Raises
    ------
    SweepError after all other tasks finished, when some task raised.
    """
    tasks = list(tasks)
    if int(workers) < 1:
        raise HmmgaitError(f"--workers must be ≥ 1, got {workers}")
    log = log or (lambda msg: print(msg, file=sys.stderr))
    cache = Path(cache_dir) if cache_dir is not None else default_sweep_cache()
    cache.mkdir(parents=True, exist_ok=True)
    keys = [task_key(t) for t in tasks]
    results: list = [_MISSING] * len(tasks)
    if resume:
        for i, k in enumerate(keys):
            results[i] = _cached(cache / f"{k}.json")
    todo = [i for i, r in enumerate(results) if r is _MISSING]
    done = len(tasks) - len(todo)
    if done:
        log(f"[sweep] {desc}: {done} of {len(tasks)} tasks cached in {cache}, "
            f"{len(todo)} to run")
    bar = progress_bar(total=len(tasks), desc=desc, enabled=progress, unit="task")
    bar.update(done)
    failures = []

    def finish(i, out, seconds):
        if "error" in out:
            failures.append((tasks[i], out))
        else:
            results[i] = out["ok"]
            write_text(cache / f"{keys[i]}.json", json.dumps(
                {"task": {"fn": tasks[i].fn, "kwargs": tasks[i].kwargs},
                 "code": code_version(tasks[i].fn), "seconds": seconds,
                 "result": out["ok"]}, default=float))
        bar.update(1)

    # workers must import each task's module: its import root goes with the task
    path_head = sorted({_import_root(t.fn) for t in tasks} - {None})
    try:
        if not todo:
            pass
        elif dask is not None:
            _run_dask(tasks, todo, dask, workers, finish, path_head)
        elif workers == 1 or len(todo) == 1:
            for i in todo:
                t0 = time.perf_counter()
                finish(i, execute(tasks[i].fn, tasks[i].kwargs, path=path_head),
                       time.perf_counter() - t0)
        else:
            _run_joblib(tasks, todo, workers, finish, path_head)
    finally:
        bar.close()
    if failures:
        # the first traceback goes to the log; the error itself stays short
        log(f"[sweep] first failed task, {failures[0][0].name}:\n"
            f"{failures[0][1].get('traceback', '')}")
        lines = [f"{t.name}: {out['error']}" for t, out in failures]
        err = SweepError(f"{len(failures)} of {len(tasks)} tasks failed "
                         f"({len(tasks) - len(failures)} finished and cached; run again to "
                         f"retry the failed ones): " + "; ".join(lines))
        err.tracebacks = [out.get("traceback") for _, out in failures]
        err.failures = {t.label: out["error"] for t, out in failures}   # {label: error}
        raise err
    return results


def _timed(fn, kwargs, path):
    t0 = time.perf_counter()
    out = execute(fn, kwargs, path=path)
    return out, time.perf_counter() - t0


#: library warnings that say nothing about the user's run: loky's "A worker
#: stopped while some jobs were given to the executor … memory leak" is
#: printed when it retires an idle worker, which is routine at the end of a
#: sweep (one result per task is checked, so nothing is lost)
QUIET_WARNINGS = (r"A worker stopped while some jobs were given to the executor",)


def _run_joblib(tasks, todo, workers, finish, path_head):
    import warnings

    from joblib import Parallel, delayed

    # unordered: each result is cached the moment it arrives
    par = Parallel(n_jobs=int(workers), return_as="generator_unordered", backend="loky")
    jobs = (delayed(_indexed)(i, tasks[i].fn, tasks[i].kwargs, path_head) for i in todo)
    with warnings.catch_warnings():
        for message in QUIET_WARNINGS:
            warnings.filterwarnings("ignore", message=message)
        for i, out, seconds in par(jobs):
            finish(i, out, seconds)


def _indexed(i, fn, kwargs, path):
    out, seconds = _timed(fn, kwargs, path)
    return i, out, seconds


def _run_dask(tasks, todo, address, workers, finish, path_head):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise HmmgaitError("--dask needs dask.distributed: pip install 'dask[distributed]'") from None
    cluster = None
    if address == "local":
        # processes, one thread each: the tasks are CPU-bound Python
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout="5s")
        except (OSError, TimeoutError) as exc:
            raise HmmgaitError(f"--dask {address}: cannot reach the scheduler ({exc})") from None
    try:
        futures = {client.submit(_indexed, i, tasks[i].fn, tasks[i].kwargs, path_head,
                                 pure=False): i for i in todo}
        for fut in as_completed(futures):
            i, out, seconds = fut.result()
            finish(i, out, seconds)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
