"""Sweeps: many runs (scenarios × seeds × heights × settings) through one runner.

:mod:`~hmmgait.sweep.runner` runs tasks in joblib processes or on Dask with a
per-task result cache (resume after interruption); :mod:`~hmmgait.sweep.scored`
caches scored scenarios so that sweeps over decoder settings score once;
:mod:`~hmmgait.sweep.tasks` holds the standard task functions.
"""
from hmmgait.sweep.runner import SweepError, Task, run_sweep, task_key  # noqa: F401

__all__ = ["SweepError", "Task", "run_sweep", "task_key"]
