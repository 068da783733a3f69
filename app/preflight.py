"""Options and output paths checked before any work: exit 2 with one line, nothing lost.

``rodplan export``, ``record``, ``verify`` and ``replay`` refuse a bad option
value (``--rate inf``, ``--agents 1e20``) as ``OPTION: message`` on one line of
stderr and exit 2 (:func:`rodplan.errors.bad_option`), before a file is read.

They also only ever replace the files they name, so the path they write to
(given or next to the solution) is checked before anything is read or
sampled: a file target must not be a folder, a device, FIFO or socket (as
root, an atomic write would replace ``/dev/null`` itself) or the file being
read, and its folder must exist and be writable; a folder target must be a
folder (or not exist, in an existing writable folder).  So no result is
computed only to be lost.
"""

from __future__ import annotations

import math
import os
import stat
from pathlib import Path

from rodplan.agents import RATE, TableTooLarge, check_table
from rodplan.dsl.limits import MAX_RATE
from rodplan.errors import CommandFailed, bad_option


def check_rate(rate: float | None) -> float:
    """``--rate`` as samples per second (default :data:`rodplan.agents.RATE`): a finite
    number in ``(0, MAX_RATE]``, else one line on stderr and exit 2."""
    if rate is None:
        return RATE
    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE):
        raise bad_option("--rate", f"expected samples per second in (0, {MAX_RATE:g}], "
                                   f"found {rate:g}")
    return rate


def check_agents(agents: int | None) -> None:
    """``--agents`` within :data:`dsl.limits.MAX_AGENTS` (else one line and exit 2)."""
    if agents is None:
        return
    try:
        check_table(agents, 1)
    except TableTooLarge as error:
        raise bad_option("--agents", str(error)) from None


def check_samples(agents: int, samples: int, source: str) -> None:
    """Exit 2 with one line when ``agents`` x ``samples`` exceeds the limits; ``source`` names
    where the agents come from (``--agents`` or ``FILE: formation.agents``)."""
    try:
        check_table(agents, samples)
    except TableTooLarge as error:
        raise CommandFailed(f"{source}: {error}") from None


def _fail(message: str) -> None:
    raise CommandFailed(message)


def _parent(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _writable_folder(folder: Path, path: Path) -> None:
    """Exit 2 unless ``folder`` (where ``path`` goes) is an existing, writable folder."""
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        _fail(f"{path}: cannot write: the folder {folder} {what}")
    if not os.access(folder, os.W_OK | os.X_OK):
        _fail(f"{path}: cannot write: the folder {folder} is not writable")


def check_file_target(path: Path, option: str = "--out", source: str | None = None) -> None:
    """Exit 2 (one line) unless a file can be written atomically at ``path``.

    ``path`` may exist as a regular file (it is replaced) or a symbolic link
    (the link is replaced, never what it points to); not as a folder or any
    other kind of file, nor as the file ``source`` the command reads.
    """
    try:
        info = path.lstat()
    except FileNotFoundError:
        info = None
    except OSError as error:
        _fail(f"{path}: {option}: cannot be examined ({error.strerror})")
    if info is not None and not stat.S_ISLNK(info.st_mode):
        if stat.S_ISDIR(info.st_mode):
            _fail(f"{path}: {option}: is a folder, expected a file name")
        if not stat.S_ISREG(info.st_mode):
            _fail(f"{path}: {option}: is not a regular file (a device, FIFO or socket)")
        if source is not None and _same_file(path, Path(source)):
            _fail(f"{path}: {option}: is the file being read, it is not replaced")
    _writable_folder(_parent(path), path)


def _same_file(first: Path, second: Path) -> bool:
    try:
        return os.path.samefile(first, second)
    except OSError:
        return False


def check_folder_target(path: Path, option: str = "--out") -> None:
    """Exit 2 (one line) unless files can be written into the folder ``path``.

    The folder may exist (its other files are left alone) or not (it will be
    made, in an existing, writable folder).
    """
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            _fail(f"{path}: cannot write: the folder is not writable")
        return
    if path.is_symlink():
        _fail(f"{path}: {option}: is a symbolic link to no folder, expected a folder")
    if path.exists():
        _fail(f"{path}: {option}: exists and is not a folder (this format writes one file "
              "per agent into a folder)")
    _writable_folder(_parent(path), path)


def check_names_in(folder: Path, names: list[str]) -> None:
    """Exit 2 unless each of ``names`` in ``folder`` is absent, a regular file or a link."""
    if not folder.is_dir():
        return
    wanted = set(names)
    with os.scandir(folder) as entries:
        for entry in entries:
            if entry.name in wanted and not entry.is_symlink() and \
                    not entry.is_file(follow_symlinks=False):
                _fail(f"{folder / entry.name}: exists and is not a file: it is not replaced")


__all__ = ["check_agents", "check_file_target", "check_folder_target", "check_names_in",
           "check_rate", "check_samples"]
