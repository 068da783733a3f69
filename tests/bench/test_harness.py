"""The benchmarks' shared helpers: a missing package of the bench extra is one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench"
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))

from harness import INSTALL, require  # noqa: E402


def test_a_missing_package_names_the_install_command():
    with pytest.raises(SystemExit) as stopped:
        require("numpy", "no_such_package_rodplan")
    assert str(stopped.value).endswith(f"needs no_such_package_rodplan, of the bench extra: "
                                       f"{INSTALL}")
    require("numpy")  # present: nothing happens


def test_the_scaling_benchmark_without_matplotlib_stops_in_one_line():
    hide = ("import importlib.util as u, runpy, sys; find = u.find_spec; "
            "u.find_spec = lambda name, *a: None if name == 'matplotlib' else find(name, *a); "
            "sys.argv = ['bench/scaling.py', '--quick']; "
            "runpy.run_path('bench/scaling.py', run_name='__main__')")
    completed = subprocess.run([sys.executable, "-c", hide], capture_output=True, text=True,
                               cwd=ROOT, timeout=120)
    assert completed.returncode == 1
    assert completed.stderr == f"scaling.py needs matplotlib, of the bench extra: {INSTALL}\n"
