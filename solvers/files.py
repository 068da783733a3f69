"""Atomic file writes: a temporary file in the same folder, flushed, then renamed.

A reader (or a crash, or Ctrl-C) sees either the old file or the new one, never
a partial one: the text goes to a temporary file next to the target, is
flushed to disk (``fsync``), and replaces the target with ``os.replace``, which
is atomic within one file system.  Any exception, ``KeyboardInterrupt``
included, removes the temporary file before it propagates.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _mode(base: int = 0o666) -> int:
    """The permissions a plain ``open`` (or ``mkdir`` with 0o777) would give: less the umask."""
    umask = os.umask(0)
    os.umask(umask)
    return base & ~umask


def sync_folder(folder: Path) -> None:
    """Make a rename in ``folder`` durable (POSIX only; Windows has no folder handles)."""
    if os.name != "posix":
        return
    descriptor = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path next to ``path`` that replaces ``path`` when the block completes.

    For writers that want a file name rather than bytes (a rerun recording).
    The block writes the temporary file; it is then flushed to disk and renamed
    over ``path``.  On any exception, ``KeyboardInterrupt`` included, it is
    removed and ``path`` is left as it was.  The folder must exist.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    descriptor, name = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    os.close(descriptor)
    temporary = Path(name)
    try:
        yield temporary
        with temporary.open("rb") as handle:
            os.fsync(handle.fileno())
        os.chmod(temporary, _mode())
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    sync_folder(folder)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; the folder must exist.  Returns the path."""
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8, newlines unchanged) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))
