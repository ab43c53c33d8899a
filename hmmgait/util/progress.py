"""One progress-bar helper for long loops (tqdm on a terminal, silent otherwise)."""
from __future__ import annotations

import sys


def progress(iterable, total=None, desc: str = "", enabled: bool = True, unit: str = "frame"):
    """Wrap ``iterable`` in a tqdm bar when ``enabled`` and stderr is a terminal
    (a log file or CI output gets no bar rather than thousands of redraws)."""
    if not enabled or not sys.stderr.isatty():
        return iterable
    from tqdm.auto import tqdm
    return tqdm(iterable, total=total, desc=desc, unit=unit, leave=False)


class _NoBar:
    """What :func:`progress_bar` returns when disabled: the tqdm calls, doing nothing."""

    def update(self, n=1):
        pass

    def set_description(self, text):
        pass

    def close(self):
        pass


def progress_bar(total=None, desc: str = "", enabled: bool = True, unit: str = "frame"):
    """A manually advanced bar (``update``/``set_description``/``close``) with the
    same rule as :func:`progress`: tqdm only when ``enabled`` and stderr is a
    terminal."""
    if not enabled or not sys.stderr.isatty():
        return _NoBar()
    from tqdm.auto import tqdm
    return tqdm(total=total, desc=desc, unit=unit, leave=False)
