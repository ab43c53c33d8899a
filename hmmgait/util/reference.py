"""Where the authors' reference data lives (never inside this repository).

``$HMMGAIT_REFERENCE`` if set, else ``../shared/reference`` relative to the
project root (the checkout) or to the current directory.
"""
from __future__ import annotations

import os
from pathlib import Path

_PROJECT_ROOT = Path(__file__).resolve().parents[2]


def reference_dir() -> Path | None:
    """The reference folder, or None when it is absent."""
    env = os.environ.get("HMMGAIT_REFERENCE")
    candidates = [Path(env)] if env else []
    candidates += [_PROJECT_ROOT.parent / "shared" / "reference",
                   Path.cwd().parent / "shared" / "reference"]
    for c in candidates:
        if c.is_dir():
            return c
    return None
