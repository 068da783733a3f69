"""The output set of one run as one unit (rodplan.outputs): staged, locked, committed whole."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from rodplan import outputs as outputs_module
from rodplan.outputs import (
    FAILED,
    JOURNAL,
    JOURNAL_DRAFT_PREFIX,
    SET,
    STAGE_PREFIX,
    OutputError,
    Outputs,
    check_folder,
    recover,
    set_problems,
)


def write_set(folder: Path, tag: str, names=("agents.csv", "recording.rrd"),
              subfolder: str | None = None) -> list[Path]:
    """One run's set, each file holding ``tag``, solution.json naming the others."""
    with Outputs.open(folder) as outputs:
        for name in names:
            outputs.path(name).write_text(f"{tag} {name}\n")
        document = {"status": "solved", "tag": tag, "files": outputs.manifest(list(names))}
        outputs.path("solution.json").write_text(json.dumps(document))
        return outputs.commit(subfolder)


def tag_of(folder: Path) -> str:
    return json.loads((folder / "solution.json").read_text())["tag"]


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_a_commit_makes_one_set_and_leaves_the_users_files(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine\n")
    write_set(folder, "first")
    assert set_problems(folder) == []
    write_set(folder, "second", names=("agents.csv",))
    assert tag_of(folder) == "second"
    assert set_problems(folder) == []
    assert not (folder / "recording.rrd").exists()  # the first run's, not left beside
    assert (folder / "notes.txt").read_text() == "mine\n"
    assert hidden(folder) == []


def test_leaving_without_a_commit_changes_nothing(tmp_path):
    folder = tmp_path / "run"
    write_set(folder, "first")
    before = {p.name: p.read_bytes() for p in folder.iterdir()}

    def interrupted_run():
        with Outputs.open(folder) as outputs:
            outputs.path("agents.csv").write_text("half")
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted_run()
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


def test_a_folder_made_and_left_empty_is_removed_again(tmp_path):
    folder = tmp_path / "new" / "run"
    with Outputs.open(folder):
        assert folder.is_dir()
    assert not folder.exists()


def test_a_second_run_into_a_locked_folder_is_refused(tmp_path):
    folder = tmp_path / "run"
    with Outputs.open(folder), pytest.raises(OutputError, match="another rodplan run"):
        Outputs.open(folder)
    with Outputs.open(folder):  # released
        pass


@pytest.mark.parametrize("stop_after", [0, 1, 2])
def test_a_kill_during_the_commit_is_rolled_forward(tmp_path, monkeypatch, stop_after):
    """A run killed after ``stop_after`` of its renames (the journal already written):
    the next open of the folder completes the commit."""
    folder = tmp_path / "run"
    (folder).mkdir()
    (folder / "notes.txt").write_text("mine\n")
    write_set(folder, "first")
    renames = []
    real_replace = os.replace

    class Killed(BaseException):
        pass

    def replace(source, target):
        if Path(target).parent == folder and Path(source).parent.name.startswith(STAGE_PREFIX):
            if len(renames) == stop_after:
                raise Killed
            renames.append(target)
        return real_replace(source, target)

    monkeypatch.setattr(outputs_module.os, "replace", replace)
    monkeypatch.setattr(outputs_module.shutil, "rmtree", lambda *a, **k: None)  # as if killed
    outputs = Outputs.open(folder)
    for name in ("agents.csv", "recording.rrd"):
        outputs.path(name).write_text(f"second {name}\n")
    outputs.path("solution.json").write_text(json.dumps(
        {"tag": "second", "files": outputs.manifest(["agents.csv", "recording.rrd"])}))
    with pytest.raises(Killed):
        outputs.commit()
    monkeypatch.undo()
    assert (folder / JOURNAL).exists()
    os.close(outputs._lock)  # the process is gone, and its lock with it
    with Outputs.open(folder) as again:
        assert again.rolled_forward
    assert tag_of(folder) == "second"
    assert set_problems(folder) == []
    assert hidden(folder) == []
    assert (folder / "notes.txt").read_text() == "mine\n"


@pytest.mark.parametrize("draft", [None, '{"stage": ".rodplan-st'],
                         ids=["before the journal", "while the journal is written"])
def test_a_kill_before_the_journal_is_complete_keeps_the_earlier_set(tmp_path, draft):
    """A stage half written, and (SIGKILL between the journal's draft and its rename, seen
    once in CI at 1.0 s) a journal draft beside it: both are dropped, the set kept."""
    folder = tmp_path / "run"
    write_set(folder, "first")
    stage = folder / f"{STAGE_PREFIX}dead"
    stage.mkdir()
    (stage / "agents.csv").write_text("half")
    if draft is not None:
        (folder / f"{JOURNAL_DRAFT_PREFIX}x1y2").write_text(draft)
    assert recover(folder) is False
    assert tag_of(folder) == "first"
    assert set_problems(folder) == []
    assert hidden(folder) == []


def test_a_failed_run_can_go_to_a_subfolder(tmp_path):
    folder = tmp_path / "run"
    write_set(folder, "good")
    written = write_set(folder, "bad", names=("recording.rrd",), subfolder=FAILED)
    assert written == [folder / FAILED / "solution.json", folder / FAILED / "recording.rrd"]
    assert tag_of(folder) == "good"
    assert tag_of(folder / FAILED) == "bad"
    assert set_problems(folder) == []
    assert set_problems(folder / FAILED) == []
    assert not (folder / FAILED / "agents.csv").exists()


def test_set_problems_names_a_mixed_set(tmp_path):
    folder = tmp_path / "run"
    write_set(folder, "first")
    (folder / "agents.csv").write_text("another run\n")
    assert set_problems(folder) == ["agents.csv: its size or SHA-256 differs from what "
                                    "solution.json says"]
    (folder / "solution.json").unlink()
    assert set_problems(folder) == ["agents.csv, recording.rrd without solution.json"]


def test_only_the_names_of_the_set_are_staged(tmp_path):
    with Outputs.open(tmp_path / "run") as outputs, pytest.raises(ValueError, match="not one of"):
        outputs.path("../escape.txt")
    assert SET == ("solution.json", "agents.csv", "agents.parquet", "recording.rrd")


@pytest.mark.parametrize("kind", ["file", "dangling", "under a file"])
def test_an_output_folder_that_cannot_be_used_is_refused_before_any_work(tmp_path, kind):
    target = tmp_path / "out"
    if kind == "file":
        target.write_text("a user's file\n")
    elif kind == "dangling":
        target.symlink_to(tmp_path / "nowhere")
    else:
        (tmp_path / "plain").write_text("x")
        target = tmp_path / "plain" / "out"
    with pytest.raises(OutputError):
        check_folder(target)
    if kind == "file":
        assert target.read_text() == "a user's file\n"


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0,
                    reason="permissions do not bind root")
def test_a_read_only_folder_is_refused(tmp_path):
    target = tmp_path / "ro"
    target.mkdir()
    target.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="not writable"):
            check_folder(target)
    finally:
        target.chmod(0o755)


@pytest.mark.parametrize("stage", ["/elsewhere/.rodplan-stage-x", "../.rodplan-stage-x",
                                   ".rodplan-stage-x/../..", "."])
def test_a_journal_naming_anything_but_a_stage_inside_is_ignored(tmp_path, stage):
    """A journal is a file in the folder like any other: it cannot move files in."""
    folder = tmp_path / "run"
    write_set(folder, "good")
    outside = tmp_path / "elsewhere" / ".rodplan-stage-x"
    outside.mkdir(parents=True)
    (outside / "agents.csv").write_text("planted\n")
    journal = {"stage": str(outside) if stage.startswith("/") else stage,
               "files": ["agents.csv"], "remove": ["recording.rrd"]}
    (folder / JOURNAL).write_text(json.dumps(journal))
    assert recover(folder) is False
    assert tag_of(folder) == "good"
    assert set_problems(folder) == []
    assert (outside / "agents.csv").read_text() == "planted\n"
    assert not (folder / JOURNAL).exists()


@pytest.mark.parametrize("kind", ["link", "file"])
def test_a_failed_folder_that_is_not_a_folder_is_refused_at_open(tmp_path, kind):
    folder = tmp_path / "run"
    write_set(folder, "good")
    if kind == "link":
        (folder / FAILED).symlink_to(tmp_path)
    else:
        (folder / FAILED).write_text("mine\n")
    with pytest.raises(OutputError, match="failed: exists and is not a folder"):
        Outputs.open(folder)
