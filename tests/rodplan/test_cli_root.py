"""The root of the command line: help and version, in-process and as a real process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from rodplan import __version__
from rodplan.cli import app

ROOT = Path(__file__).resolve().parents[2]

runner = CliRunner()


def test_version_prints_the_package_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"rodplan {__version__}"


def test_help_describes_the_method():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "Cosserat rod" in result.output


def test_the_module_runs_as_a_program():
    completed = subprocess.run(
        [sys.executable, "-m", "rodplan", "--version"], capture_output=True, text=True, check=False
    )
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.strip() == f"rodplan {__version__}"


def test_the_console_script_imports_only_the_command_it_runs():
    import subprocess
    import sys

    probe = ("import sys; sys.argv = ['rodplan', 'check', '--help']\n"
             "from rodplan import cli\n"
             "try:\n    cli.main()\nexcept SystemExit:\n    pass\n"
             "loaded = [name for name in cli.COMMANDS\n"
             "          if cli.COMMANDS[name].split(':')[0] in sys.modules]\n"
             "print(','.join(loaded))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip().splitlines()[-1] == "check"


def test_solving_a_rod_imports_no_sheet_or_sweep_models(tmp_path):
    """What a rod's solve does not use stays unimported (each took tens of ms of every
    command's start), and pydantic does not read field docstrings at import."""
    import subprocess
    import sys

    probe = ("import sys; sys.argv = ['rodplan', 'solve', sys.argv[1], '--out', sys.argv[2],\n"
             "                         '--no-record', '-q']\n"
             "from rodplan import cli\n"
             "try:\n    cli.main()\nexcept SystemExit as exit:\n    assert not exit.code\n"
             "from rodplan.dsl.models import Model\n"
             "print(sorted(name for name in ('rodplan.dsl.sheet', 'rodplan.dsl.sweep',\n"
             "                               'rodplan.compiler.sheet', 'numpy.ma')\n"
             "             if name in sys.modules),\n"
             "      bool(Model.model_config.get('use_attribute_docstrings')))")
    case = str(ROOT / "scenarios" / "paper_case1_ellipse.yaml")
    result = subprocess.run([sys.executable, "-c", probe, case, str(tmp_path / "run")],
                            capture_output=True, text=True, check=True)
    assert result.stdout.strip().splitlines()[-1] == "[] False"


def test_dash_h_is_help_for_the_root_and_every_command():
    from rodplan.cli import COMMANDS

    for args in ([], *([name] for name in COMMANDS)):
        short, long = runner.invoke(app, [*args, "-h"]), runner.invoke(app, [*args, "--help"])
        assert short.exit_code == 0, (args, short.output)
        assert short.output == long.output
