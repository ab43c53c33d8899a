"""A hash of source files: the key of caches that must not outlive the code that made them."""
from __future__ import annotations

import hashlib
from pathlib import Path


def source_hash(root, names) -> str:
    """Hex SHA-1 of the ``.py`` files under ``root`` named by ``names`` (folders
    recursively, in sorted order), each with its path relative to ``root``.

    A named file that does not exist raises ``FileNotFoundError`` — a moved
    module must not silently drop out of a cache key.
    """
    root = Path(root)
    h = hashlib.sha1()
    for name in names:
        p = root / name
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()
