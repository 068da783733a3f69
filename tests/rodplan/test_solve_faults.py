"""Faults during ``rodplan solve`` into a folder holding an earlier run (real processes).

Signals at several moments, a write error (the file-size limit, as a full disk
would give), two runs into one folder, a folder that cannot be used, a closed
pipe: after each, the folder holds one complete, mutually consistent set —
the earlier one or the new one — and nothing else of ours.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rodplan.outputs import FAILED, locked, recover, set_problems

ROOT = Path(__file__).resolve().parents[2]
CASE1 = str(ROOT / "scenarios" / "paper_case1_ellipse.yaml")

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and limits")
HANG = 30.0
"""Seconds that tell a process that is starting from one that hangs (a guard, not a speed)."""


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "rodplan", *args]


def solve_args(out: Path, degree: str = "4,4", *extra: str) -> list[str]:
    return command("solve", CASE1, "--degree", degree, "--out", str(out), "--quiet", *extra)


def run(args: list[str], **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=ROOT, **kwargs)


@pytest.fixture(scope="module")
def earlier(tmp_path_factory) -> Path:
    """A folder holding a solved run (degree 4 x 4) and a user's own file."""
    folder = tmp_path_factory.mktemp("earlier") / "run"
    completed = run(solve_args(folder))
    assert completed.returncode == 0, completed.stderr
    (folder / "notes.txt").write_text("my notes\n")
    return folder


def copy_of(earlier: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "run"
    shutil.copytree(earlier, folder)
    return folder


def degree_of(folder: Path) -> list[int]:
    return json.loads((folder / "solution.json").read_text())["degree"]


def ours_left(folder: Path) -> list[str]:
    """Hidden files and folders of ours (stages, journals, temporary files)."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def assert_one_set(folder: Path, allowed: tuple[list[int], ...]) -> list[int]:
    assert set_problems(folder) == []
    assert (folder / "notes.txt").read_text() == "my notes\n"
    degree = degree_of(folder)
    assert degree in allowed
    return degree


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=["SIGINT", "SIGTERM", "SIGKILL"])
@pytest.mark.parametrize("moment", [0.5, 1.0, 1.6])
def test_a_signal_leaves_the_earlier_set_or_a_complete_new_one(earlier, tmp_path, number,
                                                               moment):
    folder = copy_of(earlier, tmp_path)
    process = subprocess.Popen(solve_args(folder, "5,5"), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    time.sleep(moment)
    process.send_signal(number)
    _, stderr = process.communicate(timeout=120)
    if number == signal.SIGKILL:
        recover(folder)  # what the next run into the folder does first
    else:
        assert "Traceback" not in stderr
        # 0: it had finished; -number: it was exiting (Python's finalization restores the
        # default handlers after the files were committed)
        assert process.returncode in (0, 128 + number, -number), stderr
        assert len(stderr.strip().splitlines()) <= 3, stderr
    degree = assert_one_set(folder, ([4, 4], [5, 5]))
    if "is as it was" in stderr:  # what the run says is what the folder holds
        assert degree == [4, 4]
    if "were written" in stderr:
        assert degree == [5, 5]
    assert ours_left(folder) == []


def test_a_write_error_keeps_the_earlier_set_and_says_so(earlier, tmp_path):
    """A file-size limit below the recording's size: its write fails as on a full disk."""
    import resource

    folder = copy_of(earlier, tmp_path)

    def limited():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process
        resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, 100_000))

    completed = run(solve_args(folder, "5,5"), preexec_fn=limited)
    assert completed.returncode == 2, completed.stderr
    assert "cannot write" in completed.stderr
    assert "is as it was" in completed.stderr
    assert "Traceback" not in completed.stderr
    assert "status: solved" in completed.stdout  # the plan is shown, though not saved
    assert assert_one_set(folder, ([4, 4],)) == [4, 4]
    assert ours_left(folder) == []


def test_a_solve_into_a_folder_another_run_holds_is_refused_at_once(earlier, tmp_path):
    """The lock is the one ``Outputs.open`` takes; held here, deterministically."""
    folder = copy_of(earlier, tmp_path)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    with locked(folder):
        completed = run(solve_args(folder, "5,5"))
    assert completed.returncode == 2, completed.stderr
    assert "another rodplan run is writing" in completed.stderr
    assert "Traceback" not in completed.stderr
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    assert ours_left(folder) == []


def test_two_solves_into_one_folder_do_not_interleave(earlier, tmp_path):
    """However the two runs overlap, each either writes its whole set or is refused."""
    folder = copy_of(earlier, tmp_path)
    runs = {degree: subprocess.Popen(solve_args(folder, degree), cwd=ROOT,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for degree in ("6,6", "5,5")}
    codes = {}
    for degree, process in runs.items():
        _, stderr = process.communicate(timeout=120)
        assert process.returncode in (0, 2), stderr
        if process.returncode == 2:
            assert "another rodplan run is writing" in stderr
        codes[degree] = process.returncode
    assert 0 in codes.values()
    written = [[int(n) for n in degree.split(",")] for degree, code in codes.items() if code == 0]
    assert assert_one_set(folder, tuple(written)) in written
    assert ours_left(folder) == []


def test_a_failed_rerun_keeps_the_solved_plan(earlier, tmp_path):
    folder = copy_of(earlier, tmp_path)
    completed = run(solve_args(folder, "5,5", "--max-time", "0.01"))
    assert completed.returncode == 3, completed.stderr
    assert f"kept the solved plan in {folder}" in completed.stdout
    assert assert_one_set(folder, ([4, 4],)) == [4, 4]
    assert json.loads((folder / "solution.json").read_text())["status"] == "solved"
    failed = folder / FAILED
    assert json.loads((failed / "solution.json").read_text())["status"] != "solved"
    assert set_problems(failed) == []


@pytest.mark.parametrize("kind", ["file", "dangling link", "under a file"])
def test_an_unusable_output_folder_is_refused_before_the_solve(tmp_path, kind):
    target = tmp_path / "out"
    if kind == "file":
        target.write_text("a user's file\n")
    elif kind == "dangling link":
        target.symlink_to(tmp_path / "nowhere")
    else:
        (tmp_path / "plain").write_text("x")
        target = tmp_path / "plain" / "out"
    completed = run(solve_args(target))
    assert completed.returncode == 2
    assert "status:" not in completed.stdout  # refused before the solve, not after it
    assert len(completed.stderr.strip().splitlines()) <= 2, completed.stderr
    if kind == "file":
        assert target.read_text() == "a user's file\n"


def test_a_closed_pipe_keeps_the_commands_exit_status(earlier):
    process = subprocess.Popen(command("verify", str(earlier / "solution.json")), cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()  # as `rodplan verify x | head -0`
    stderr = process.stderr.read().decode()
    assert process.wait(timeout=60) == 0, stderr
    assert "Traceback" not in stderr
    assert "Exception ignored" not in stderr


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupt_during_start_up_is_one_line(tmp_path, number):
    """While the command imports its modules and compiles (before IPOPT runs)."""
    process = subprocess.Popen(solve_args(tmp_path / "out"), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    handling(process)  # an interrupt before rodplan runs at all is the interpreter's to report
    process.send_signal(number)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode in (0, 128 + number)
    assert "Traceback" not in stderr
    if process.returncode:
        assert "interrupted" in stderr
        assert len(stderr.strip().splitlines()) <= 2, stderr
        assert not (tmp_path / "out").exists()


def handling(process: subprocess.Popen, timeout: float = HANG) -> None:
    """Wait until ``process`` has installed rodplan's signal handlers (``rodplan.cli.main``
    catches SIGTERM, which Python leaves alone): on Linux from ``/proc``, else briefly."""
    status = Path(f"/proc/{process.pid}/status")
    if not status.exists():
        time.sleep(0.3)
        return
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        caught = next((line.split()[1] for line in status.read_text().splitlines()
                       if line.startswith("SigCgt:")), "0")
        if int(caught, 16) >> (signal.SIGTERM - 1) & 1:
            return
        time.sleep(0.005)


@pytest.fixture
def small_disk(tmp_path):
    """A 640 KiB tmpfs (where this process may mount one, e.g. as root in a container)."""
    mount = tmp_path / "disk"
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=640k", "tmpfs", str(mount)],
                          capture_output=True)
    if made.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (the file-size-limit test covers this)")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def test_a_full_disk_keeps_the_earlier_set_and_says_so(earlier, small_disk):
    folder = small_disk / "run"
    shutil.copytree(earlier, folder)  # about 500 KB: the new recording does not fit beside it
    completed = run(solve_args(folder, "5,5"))
    assert completed.returncode == 2, completed.stderr
    assert "No space left on device" in completed.stderr
    assert "is as it was" in completed.stderr
    assert "Traceback" not in completed.stderr
    assert assert_one_set(folder, ([4, 4],)) == [4, 4]
    assert ours_left(folder) == []
