"""Atomic outputs: a file is either the old one or the complete new one.

Every writer goes through a temporary file *in the destination's folder*
(same file system, so the final :func:`os.replace` is an atomic rename)
that is flushed and fsynced before it takes the destination's name.  An
interrupted process (Ctrl-C, ``kill -9``, a full disk) therefore leaves
the previous file untouched, plus at worst a hidden ``.NAME.*.tmp`` file
beside it — never a truncated CSV, JSON, plot or bank.

* :func:`atomic_path` — a temporary path to hand to a library writer
  (``fig.savefig``, ``np.savez``, ``cv2.imwrite``); it keeps the
  destination's suffix so format detection still works;
* :func:`atomic_open` — a file object (``"w"``/``"wb"``), like ``open``;
* :func:`write_text`, :func:`write_bytes` — one call each;
* :func:`atomic_directory` — build a whole folder (the default-bank cache)
  under a temporary name and rename it into place in one step.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(directory: Path) -> None:
    # the rename itself must reach the disk, else a crash can undo it
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _temp_name(path: Path, directory: bool = False) -> Path:
    prefix = f".{path.name}."
    if directory:
        return Path(tempfile.mkdtemp(dir=path.parent, prefix=prefix, suffix=".tmp"))
    # keep the real suffix last: np.savez appends ".npz" and savefig picks the
    # format from it
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=prefix, suffix=".tmp" + path.suffix)
    os.close(fd)
    return Path(name)


def _commit(tmp: Path, path: Path) -> None:
    # mkstemp makes 0600 files: give the output the permissions open() would
    os.chmod(tmp, 0o666 & ~_umask())
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; on success it replaces ``path``.

    Parameters
    ----------
    path : destination file (its folder is created if needed).

    On an exception inside the block the temporary file is removed and
    ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temp_name(path)
    try:
        yield tmp
        if not tmp.is_file():
            raise FileNotFoundError(f"{path}: the writer produced no file")
        _commit(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", **kwargs):
    """``open(path, mode)`` whose content appears at ``path`` only when the block ends."""
    if mode not in ("w", "wb", "wt"):
        raise ValueError(f"atomic_open writes whole files: mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as tmp:
        with open(tmp, mode, **kwargs) as fh:
            yield fh


def write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Atomically write ``text`` to ``path``; returns the path."""
    with atomic_open(path, "w", encoding=encoding) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path, data: bytes) -> Path:
    """Atomically write ``data`` to ``path``; returns the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


@contextlib.contextmanager
def atomic_directory(path):
    """Yield a temporary folder beside ``path``; on success it becomes ``path``.

    If ``path`` appeared meanwhile (another process finished first), the
    existing folder is kept and the new one discarded: both are complete.
    On an exception the temporary folder is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temp_name(path, directory=True)
    try:
        yield tmp
        try:
            os.rename(tmp, path)     # atomic; fails if path is a non-empty folder
        except OSError:
            if not path.exists():
                raise
            shutil.rmtree(tmp, ignore_errors=True)
        _fsync_dir(path.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
