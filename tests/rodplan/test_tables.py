"""Agent tables that scale: streamed in batches, Parquet above a threshold, one curves file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import rodplan
from rodplan import agents as agents_module
from rodplan import outputs as outputs_module
from rodplan.agents import AGENT_COLUMNS, agents_table, sample_times, table_batches
from rodplan.cli import app
from rodplan.outputs import set_problems

pq = pytest.importorskip("pyarrow.parquet")
ROOT = Path(__file__).resolve().parents[2]
CASE1 = ROOT / "scenarios" / "paper_case1_ellipse.yaml"


def test_the_batches_are_the_table_in_order_and_bounded(case1_solved):
    solution, _ = case1_solved
    times = sample_times(solution.horizon, 20.0)
    batches = list(table_batches(solution, 23, times, batch=5))
    assert [len(rows) for rows in batches] == [5 * len(times)] * 4 + [3 * len(times)]
    assert np.array_equal(np.vstack(batches), agents_table(solution, 23, times))


def test_a_large_table_is_parquet_with_the_csv_columns(tmp_path, monkeypatch):
    monkeypatch.setattr(agents_module, "PARQUET_ROWS", 100)  # "large" for a quick test
    monkeypatch.setattr(outputs_module, "RECORDED_AGENTS", 5)
    scenario = rodplan.with_overrides(rodplan.load(CASE1), degree=(4, 4))
    saved = rodplan.solve_into(scenario, tmp_path / "run", agents=40)
    names = sorted(path.name for path in saved.written)
    assert names == ["agents.parquet", "recording.rrd", "solution.json"]
    assert any("so the table is Parquet (--table csv for CSV)" in note for note in saved.notes)
    assert any("draws the rod at 5 evenly spaced agents of the 40" in note
               for note in saved.notes)
    assert set_problems(tmp_path / "run") == []
    table = pq.read_table(tmp_path / "run" / "agents.parquet")
    assert table.column_names == list(AGENT_COLUMNS)
    solution = saved.plan.solution
    expected = agents_table(solution, 40, sample_times(solution.horizon, 20.0))
    assert np.array_equal(np.column_stack([table.column(k).to_numpy() for k in range(16)]),
                          expected)
    # a later run with a small table replaces the whole set: no stale agents.parquet
    rodplan.solve_into(scenario, tmp_path / "run", agents=4, table="csv")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [
        "agents.csv", "recording.rrd", "solution.json"]
    assert set_problems(tmp_path / "run") == []


@pytest.mark.parametrize(("option", "name"), [("csv", "agents.csv"),
                                              ("parquet", "agents.parquet")])
def test_the_table_option_chooses_the_format(tmp_path, option, name):
    result = CliRunner().invoke(app, ["solve", str(CASE1), "--degree", "4,4", "--out",
                                      str(tmp_path), "--no-record", "-q", "--table", option],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([name, "solution.json"])


def test_export_writes_parquet_and_every_curve_in_one_file(tmp_path):
    rodplan.save(rodplan.plan(rodplan.with_overrides(rodplan.load(CASE1), degree=(4, 4))),
                 rodplan.load(CASE1), tmp_path / "run", record=False)
    source = str(tmp_path / "run" / "solution.json")
    for fmt, name in (("parquet", "agents-7.parquet"), ("curves", "curves-7.npz")):
        result = CliRunner().invoke(app, ["export", source, "--agents", "7", "--format", fmt],
                                    catch_exceptions=False)
        assert result.exit_code == 0, result.output
        assert (tmp_path / "run" / name).is_file()
    assert pq.read_table(tmp_path / "run" / "agents-7.parquet").num_rows == 7 * len(
        sample_times(rodplan.read(source)[0].horizon, 20.0))
    with np.load(tmp_path / "run" / "curves-7.npz", allow_pickle=False) as curves:
        plan = rodplan.read(source)[0]
        assert np.array_equal(curves["control_points"], plan.agent_curves(7))
        assert float(curves["duration"]) == plan.horizon
        assert int(curves["degree"]) == plan.degree[1]
