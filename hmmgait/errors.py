"""Errors hmmgait raises for bad input.

All derive from ``ValueError`` so callers can catch one type; the CLI
prints their message (which names the file, frame or argument) without a
traceback.
"""
from contextlib import contextmanager


class HmmgaitError(ValueError):
    """Bad input: the message says which file/frame/argument and what was expected."""


class FrameError(HmmgaitError):
    """A frame could not be read or decoded (names the file and frame number)."""

    def __init__(self, message: str, frame: int | None = None, path: str | None = None):
        super().__init__(message)
        self.frame = frame
        self.path = path


class ModelFileError(HmmgaitError):
    """A model file is not what it should be (names the file and what was found)."""


@contextmanager
def reading(path, what: str, error: type = HmmgaitError):
    """Context for parsing an untrusted file: any failure becomes ``error`` naming ``path``.

    Readers validate what they can with specific messages; this catches the
    rest (a damaged archive's ``BadZipFile``, a wrong type's ``TypeError``,
    a size field that asks for terabytes: ``MemoryError`` …) so that a
    damaged file never surfaces as a raw traceback.  hmmgait's own errors
    and a missing file pass through unchanged.
    """
    try:
        yield
    except (HmmgaitError, FileNotFoundError):
        raise
    except MemoryError:
        raise error(f"{path}: not a valid {what} (it declares more data than can be "
                    "loaded)") from None
    except Exception as exc:                     # noqa: BLE001 — untrusted input, see above
        raise error(f"{path}: not a valid {what} ({type(exc).__name__}: {exc})") from None
