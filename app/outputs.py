"""The files of one run as one unit: staged, checked, then committed together.

``rodplan solve`` writes ``solution.json``, ``agents.csv`` and ``recording.rrd``;
they describe one plan, so a reader must never find two of them from different
runs.  :class:`Outputs` makes them one unit:

1. :meth:`Outputs.open` checks the output folder *before* any solving (it is a
   folder or can be made one, and can be written), takes an exclusive lock on
   it (``flock`` on the folder itself, no lock file: a second run into the
   same folder is refused at once, not interleaved), completes a commit an
   earlier run was killed in the middle of, and removes the staging folders of
   runs that never committed.
2. The run writes its files into a fresh staging folder inside the output
   folder (same file system, so renames are atomic); every write is checked
   (a full disk is an ``OSError`` here, not a short file later).
3. :meth:`Outputs.commit` writes a journal naming the staged files and the
   set's names the run does not produce, then moves the staged files into
   place and removes the others, then the journal.  SIGINT and SIGTERM are
   held back while it runs.  A kill (even SIGKILL) before the journal is
   complete (it is written to a draft and renamed) leaves the earlier set
   untouched, and the next open drops the draft; after it, the next :meth:`Outputs.open` of the
   folder (or :func:`recover`) rolls the commit forward.  Either way the folder
   ends with one complete set.

Only the names of :data:`SET` (and the hidden journal and staging folders)
are ever replaced or removed: a user's own files in the folder are left alone
(a folder the run made and left empty is removed again).  Each set's
``solution.json`` names the other files with their sizes and SHA-256
(``files``), so a reader can tell a consistent set.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from types import TracebackType

from rodplan.solvers.files import sync_folder

SET = ("solution.json", "agents.csv", "agents.parquet", "recording.rrd")
"""The names one ``rodplan solve`` run owns in its output folder."""

FAILED = "failed"
RECORDED_AGENTS = 1000
"""The most agents ``rodplan solve`` draws in its recording (more cannot be told apart in a
viewer, and would take the recording's time and size)."""
"""The subfolder that takes a failed run's set when the folder holds a solved plan."""

JOURNAL = ".rodplan-commit.json"
JOURNAL_DRAFT_PREFIX = ".rodplan-journal-"
"""A journal being written (renamed to :data:`JOURNAL` once complete); a kill leaves it."""
STAGE_PREFIX = ".rodplan-stage-"


class OutputError(Exception):
    """An output folder that cannot be used, or a write that failed (one line)."""


def _describe(error: OSError) -> str:
    return error.strerror or type(error).__name__


def check_folder(folder: Path) -> None:
    """Refuse, before any work, an output folder that cannot hold the outputs.

    It must be a folder or not exist yet (then its nearest existing ancestor
    must be a folder we can write into); a dangling symbolic link, an existing
    file, or a read-only folder is an :class:`OutputError`.
    """
    if folder.is_symlink() and not folder.exists():
        raise OutputError(f"{folder}: a symbolic link to nothing; give a folder")
    if folder.exists():
        if not folder.is_dir():
            raise OutputError(f"{folder}: exists and is not a folder; give a folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputError(f"{folder}: permission denied: the folder is not writable")
        return
    ancestor = folder.absolute().parent
    while not ancestor.exists():
        if ancestor.is_symlink():
            raise OutputError(f"{ancestor}: a symbolic link to nothing")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputError(f"{ancestor}: exists and is not a folder, so {folder} cannot be made")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(f"{ancestor}: permission denied: cannot make {folder} in it")


def file_entry(path: Path) -> dict[str, object]:
    """``{"bytes": size, "sha256": hex digest}`` of the file ``path``."""
    digest = hashlib.sha256()
    size = 0
    with path.open("rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
            size += len(chunk)
    return {"bytes": size, "sha256": digest.hexdigest()}


@contextmanager
def signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block is done (main thread, POSIX).

    Blocking them in this thread is not enough: a process-directed signal may be taken by
    another thread (rerun's, a BLAS pool's), and Python then runs its handler in the main
    thread all the same, inside the block.  So the block also swaps in handlers that only
    remember a signal, and delivers what they remembered once the earlier handlers are
    back (measured: ``tests/rodplan/test_solve_faults.py`` left a commit journal about
    once in 25 runs before)."""
    if os.name != "posix" or threading.current_thread() is not threading.main_thread():
        yield
        return
    held = (signal.SIGINT, signal.SIGTERM)
    remembered: list[int] = []
    handlers = {number: signal.signal(number, lambda got, frame: remembered.append(got))
                for number in held}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        for number, handler in handlers.items():
            signal.signal(number, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)  # blocked ones arrive now
        for number in dict.fromkeys(remembered):
            signal.raise_signal(number)


def recover(folder: Path) -> bool:
    """Finish a commit an earlier run was interrupted in, and drop uncommitted stages.

    Call with the folder's lock held.  Returns whether a commit was rolled forward.
    """
    journal = folder / JOURNAL
    rolled = False
    if journal.is_file():
        try:
            plan = json.loads(journal.read_text(encoding="utf-8"))
            name = str(plan["stage"])
            stage = folder / name
            moves = [str(item) for item in plan["files"]]
            removals = [str(item) for item in plan["remove"]]
        except (OSError, ValueError, KeyError, TypeError):
            plan = None
        # a journal is a file in the folder like any other: it may only name a stage
        # directly inside the folder and the names of the set
        if plan is not None and _plain_name(name) and name.startswith(STAGE_PREFIX) and \
                stage.is_dir() and not stage.is_symlink() and \
                all(item in SET for item in (*moves, *removals)):
            _apply(folder, stage, moves, removals)
            rolled = True
        journal.unlink(missing_ok=True)
    for entry in folder.iterdir():
        if entry.name.startswith(STAGE_PREFIX) and entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        elif entry.name.startswith(JOURNAL_DRAFT_PREFIX) and entry.is_file() and \
                not entry.is_symlink():  # killed before it was complete: nothing was moved
            entry.unlink(missing_ok=True)
    sync_folder(folder)
    return rolled


def _plain_name(name: str) -> bool:
    """Whether ``name`` is one path component (no separator, not ``.`` or ``..``)."""
    return bool(name) and name not in (".", "..") and Path(name).name == name and \
        "/" not in name and "\\" not in name


def _apply(folder: Path, stage: Path, moves: list[str], removals: list[str]) -> None:
    """Move the staged files into place and remove the set's names the run does not have.

    Idempotent: a file already moved is not in the stage any more.
    """
    for name in moves:
        staged = stage / name
        if staged.exists():
            os.replace(staged, folder / name)
    for name in removals:
        (folder / name).unlink(missing_ok=True)
    sync_folder(folder)


class Outputs:
    """The output folder of one run, locked, with a staging folder for its files.

    Use as a context manager: ``with Outputs.open(folder) as outputs: ...
    outputs.path("agents.csv") ... outputs.commit(...)``.  Leaving the block
    without a commit (an exception, an interrupt) removes the staging folder
    and leaves the folder as it was.
    """

    def __init__(self, folder: Path, lock: int, stage: Path, rolled: bool,
                 created: bool = False) -> None:
        self.folder = folder
        self.created = created
        self.stage = stage
        self.rolled_forward = rolled
        self.committed = False
        """Whether :meth:`commit` has put the new set in place."""
        self._lock = lock

    @classmethod
    def open(cls, folder: str | os.PathLike[str]) -> Outputs:
        """Check, make and lock ``folder``; recover it; make a fresh staging folder in it."""
        target = Path(folder)
        check_folder(target)
        created = not target.exists()
        try:
            target.mkdir(parents=True, exist_ok=True)
            lock = os.open(target, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        except OSError as error:
            raise OutputError(f"{target}: cannot write: {_describe(error)}") from None
        try:
            _lock_exclusive(lock, target)
            rolled = recover(target)
            failed = target / FAILED
            if failed.is_symlink() or (failed.exists() and not failed.is_dir()):
                raise OutputError(f"{failed}: exists and is not a folder (a failed run's "
                                  "files go there); move it away")
            if failed.is_dir():
                recover(failed)
            stage = Path(tempfile.mkdtemp(dir=target, prefix=STAGE_PREFIX))
        except OSError as error:
            os.close(lock)
            raise OutputError(f"{target}: cannot write: {_describe(error)}") from None
        except BaseException:
            os.close(lock)
            raise
        return cls(target, lock, stage, rolled, created)

    def path(self, name: str) -> Path:
        """Where to write the set's file ``name`` (in the staging folder)."""
        if name not in SET:
            raise ValueError(f"{name!r} is not one of the output set {SET}")
        return self.stage / name

    def manifest(self, names: list[str]) -> dict[str, dict[str, object]]:
        """Size and SHA-256 of the staged files ``names`` (for ``solution.json``'s ``files``)."""
        return {name: file_entry(self.stage / name) for name in names}

    def commit(self, subfolder: str | None = None, keep: tuple[str, ...] = ()) -> list[Path]:
        """Make the staged files the folder's set (or ``subfolder``'s): returns their paths.

        The set's names not staged are removed from the target, so no file of
        an earlier run is left beside the new ones, except those in ``keep``
        (``rodplan record`` replaces the recording and ``solution.json``'s
        ``files`` entry, and keeps ``agents.csv``).  ``subfolder`` (a plain
        name) puts the set one level down, e.g. a failed run beside a good plan.
        """
        staged = [name for name in SET if (self.stage / name).is_file()]
        for name in staged:  # flushed to disk before they can be seen
            with (self.stage / name).open("rb") as handle:
                os.fsync(handle.fileno())
        target = self.folder
        if subfolder is not None:
            if Path(subfolder).name != subfolder or subfolder.startswith("."):
                raise ValueError(f"not a plain folder name: {subfolder!r}")
            target = self.folder / subfolder
        removals = [name for name in SET if name not in staged and name not in keep]
        try:
            with signals_held():
                if subfolder is not None:
                    target.mkdir(exist_ok=True)
                    if target.is_symlink() or not target.is_dir():
                        raise OutputError(f"{target}: exists and is not a folder")
                    inner = Path(tempfile.mkdtemp(dir=target, prefix=STAGE_PREFIX))
                    for name in staged:
                        os.replace(self.stage / name, inner / name)
                    stage = inner
                else:
                    stage = self.stage
                journal = {"stage": stage.name, "files": staged, "remove": removals}
                _write_journal(target / JOURNAL, journal)
                _apply(target, stage, staged, removals)
                self.committed = True  # before a held signal can arrive
                (target / JOURNAL).unlink()
                sync_folder(target)
                if stage != self.stage:
                    stage.rmdir()
        except OSError as error:
            if self.committed:  # the set is in place; only the tidying failed
                return [target / name for name in staged]
            raise OutputError(f"{target}: cannot write: {_describe(error)}") from None
        return [target / name for name in staged]

    def close(self) -> None:
        """Remove the staging folder (and the folder, if this run made it and wrote nothing),
        and release the lock."""
        with signals_held():  # an interrupt now must not leave the stage half removed
            shutil.rmtree(self.stage, ignore_errors=True)
            if self.created and not self.committed:
                with suppress(OSError):
                    self.folder.rmdir()
            os.close(self._lock)

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()


def _write_journal(path: Path, content: dict[str, object]) -> None:
    descriptor, name = tempfile.mkstemp(dir=path.parent, prefix=JOURNAL_DRAFT_PREFIX)
    try:
        with os.fdopen(descriptor, "w", encoding="utf-8") as handle:
            json.dump(content, handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(name, path)
    except BaseException:
        Path(name).unlink(missing_ok=True)
        raise
    sync_folder(path.parent)


@contextmanager
def locked(folder: Path) -> Iterator[None]:
    """Hold the exclusive lock of the existing ``folder`` (as :meth:`Outputs.open` does) for
    the block: ``rodplan sweep`` into a folder another sweep or solve is writing is refused."""
    try:
        descriptor = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError as error:
        raise OutputError(f"{folder}: cannot write: {_describe(error)}") from None
    try:
        _lock_exclusive(descriptor, folder)
        yield
    finally:
        os.close(descriptor)


def _lock_exclusive(descriptor: int, folder: Path) -> None:
    """Take the folder's lock, or refuse at once when another run holds it."""
    try:
        import fcntl
    except ImportError:  # Windows: no advisory locks here; the stage still isolates runs
        return
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as error:
        if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise OutputError(f"{folder}: another rodplan run is writing this folder; wait for "
                              "it to finish or give another --out") from None
        raise


def set_problems(folder: Path) -> list[str]:
    """What makes the folder's set inconsistent (empty when it is one complete set).

    The set is ``solution.json`` and the files its ``files`` entry names, each
    with the size and SHA-256 it names; no other name of :data:`SET` may be
    there (it would belong to another run).  A folder with none of the set is
    consistent (nothing written yet).
    """
    from rodplan.dsl.untrusted import MAX_SOLUTION_BYTES, UntrustedFileError, read_json

    present = [name for name in SET if (folder / name).exists()]
    if not present:
        return []
    if "solution.json" not in present:
        return [f"{', '.join(present)} without solution.json"]
    try:
        document = read_json(folder / "solution.json", MAX_SOLUTION_BYTES)
    except UntrustedFileError as error:
        return [f"solution.json: {error}"]
    files = document.get("files") if isinstance(document, dict) else None
    if not isinstance(files, dict):
        return ["solution.json: no 'files' entry naming the set"]
    problems = []
    for name in present:
        if name != "solution.json" and name not in files:
            problems.append(f"{name}: not named by solution.json (another run's)")
    for name, expected in files.items():
        if name not in SET or name == "solution.json":
            problems.append(f"files: {name!r} is not a file of the set")
        elif not (folder / name).is_file():
            problems.append(f"{name}: named by solution.json but missing")
        elif file_entry(folder / name) != expected:
            problems.append(f"{name}: its size or SHA-256 differs from what solution.json says")
    return problems


def write_table(outputs: Outputs, solution, agents: int, rate: float,
                table: str = "auto") -> tuple[list[str], list[str]]:
    """Stage the agents' table of a solved plan (a rod's ``Solution`` or a sheet's
    ``SheetSolution``): ``agents.csv``, or ``agents.parquet`` (``table``: ``csv``,
    ``parquet``, or ``auto``: Parquet above :data:`rodplan.agents.PARQUET_ROWS` rows),
    streamed in batches; none beyond the sample limit.  Returns the names staged and
    notes (what was not written, and why)."""
    from rodplan.agents import (
        PARQUET_ROWS,
        TableTooLarge,
        check_table,
        sample_times,
        write_csv,
        write_parquet,
    )

    times = sample_times(solution.horizon, rate)
    parquet = table == "parquet" or (table == "auto" and agents * len(times) > PARQUET_ROWS)
    name = "agents.parquet" if parquet else "agents.csv"
    try:
        check_table(agents, len(times))
    except TableTooLarge as error:
        return [], [f"no {name}: {error}"]
    (write_parquet if parquet else write_csv)(outputs.path(name), solution, agents, times)
    notes = []
    if parquet and table == "auto":
        notes.append(f"{name}: {agents} agents x {len(times)} times is more than "
                     f"{PARQUET_ROWS} rows, so the table is Parquet (--table csv for CSV)")
    return [name], notes


def write_set(outputs: Outputs, plan, scenario, agents: int, rate: float,
              record: bool = True, table: str = "auto") -> tuple[list[Path], list[str]]:
    """Stage a plan's set (the agent table when solved, ``recording.rrd`` unless not
    ``record``, and ``solution.json`` last, naming the others with their sizes and
    hashes), then commit it as one unit.

    ``plan`` is a :class:`rodplan.pipeline.Plan`.  The table is ``agents.csv``,
    or ``agents.parquet`` (``table``: ``csv``, ``parquet``, or ``auto``: Parquet
    above :data:`rodplan.agents.PARQUET_ROWS` rows), streamed in batches.  The
    recording draws the rod at :data:`RECORDED_AGENTS` agents at most (a note
    says so).  A plan that is not solved, into a folder whose current plan is
    solved, is committed to the ``failed/`` subfolder, so the good plan is kept.
    A failed write (a full disk) raises ``OSError`` before anything is
    committed.  Returns the paths written and notes for the summary (what was
    not written, and why).
    """
    from rodplan.solvers.solution_file import write_solution

    solution, document = plan.solution, plan.document
    notes: list[str] = []
    names: list[str] = []
    if document["status"] == "solved":
        names, notes = write_table(outputs, solution, agents, rate, table)
    if record:  # solved or not: a failed plan is worth a look
        from rodplan.recording import RecordingError  # rerun: imported only when recording
        from rodplan.recording import record as record_plan

        drawn = min(agents, RECORDED_AGENTS)
        try:
            record_plan(solution, scenario, outputs.path("recording.rrd"), agents=drawn,
                        rate=rate, certificate=plan.certificate)
        except RecordingError as error:  # nothing to draw (non-finite values)
            notes.append(f"no recording: {error}")
        else:
            names.append("recording.rrd")
            if drawn < agents:
                notes.append(f"recording.rrd draws the rod at {drawn} evenly spaced agents of "
                             f"the {agents} (rodplan record --agents N draws more)")
    write_solution(outputs.path("solution.json"), {**document, "files": outputs.manifest(names)})
    keep = document["status"] != "solved" and read_status(outputs.folder) == "solved"
    written = outputs.commit(FAILED if keep else None)
    if keep:
        notes.append(f"kept the solved plan in {outputs.folder}: this run's files are in "
                     f"{outputs.folder / FAILED}")
    return written, notes


def read_status(folder: Path) -> str | None:
    """The ``status`` of the folder's current ``solution.json``, or ``None`` if unreadable."""
    from rodplan.dsl.untrusted import MAX_SOLUTION_BYTES, UntrustedFileError, read_json

    try:
        document = read_json(folder / "solution.json", MAX_SOLUTION_BYTES)
    except UntrustedFileError:
        return None
    status = document.get("status") if isinstance(document, dict) else None
    return status if isinstance(status, str) else None


__all__ = ["FAILED", "JOURNAL", "JOURNAL_DRAFT_PREFIX", "SET", "OutputError", "Outputs",
           "check_folder", "file_entry", "locked", "read_status", "recover", "set_problems",
           "write_set"]
