"""What kind of folder a path is, without reading it (below every package that
needs to know: the front end tells a synth folder from an image folder
without importing :mod:`hmmgait.synth`)."""
from __future__ import annotations

from pathlib import Path

__all__ = ["is_synth_folder"]


def is_synth_folder(directory) -> bool:
    """True when ``directory`` holds a synth folder (labels.csv + silhouettes.npz)."""
    d = Path(directory)
    return d.is_dir() and (d / "labels.csv").is_file() and (d / "silhouettes.npz").is_file()
