"""Toy task functions for tests/test_sweep.py (importable by sweep workers)."""
import os
import time


def square(x, log=None, fail=False, sleep=0.0):
    """``{"x": x, "sq": x * x}``; appends ``x`` to ``log`` (counts executions)."""
    if log:
        with open(log, "a") as f:
            f.write(f"{x}\n")
    if sleep:
        time.sleep(sleep)
    if fail:
        raise RuntimeError(f"task {x} was told to fail")
    return {"x": x, "sq": x * x, "pid": os.getpid()}
