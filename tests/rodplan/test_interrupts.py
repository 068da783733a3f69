"""``rodplan.interrupts``: a signal during a solve is a flag and one exception, and the
process then ends with the status it chose (real processes)."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from rodplan.interrupts import Interrupt, interrupt_flag

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

LANDS_IN_EXEC = """
    import os, signal
    from rodplan.interrupts import interrupt_flag

    with interrupt_flag() as flag:
        try:  # as a dataclass is made during a lazy import: code run by exec of a string
            exec("os.kill(os.getpid(), signal.SIGTERM)\\nfor _ in range(10**6): pass")
        except KeyboardInterrupt:
            pass
    assert flag["interrupted"] and flag["signal"] == signal.SIGTERM
    raise SystemExit(143)
"""


def test_an_interrupt_handled_inside_exec_keeps_the_exit_status(tmp_path: Path):
    """Run as ``python -m`` (as the tests and some users run rodplan), CPython 3.11 marks an
    interrupt unhandled when code run by ``exec`` of a string ends with exactly
    ``KeyboardInterrupt``, and at exit kills the process with SIGINT whatever it chose:
    with the handler raising the plain type this process ended -2, not 143.  The
    handler's :class:`Interrupt` is caught as a ``KeyboardInterrupt`` and leaves no mark."""
    package = tmp_path / "lands_in_exec"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "__main__.py").write_text(textwrap.dedent(LANDS_IN_EXEC))
    process = subprocess.run([sys.executable, "-m", "lands_in_exec"], cwd=tmp_path,
                             capture_output=True, text=True, timeout=60)
    assert process.returncode == 143, process.stderr


def test_the_handler_raises_a_keyboard_interrupt_that_is_not_the_exact_type():
    with interrupt_flag() as flag, pytest.raises(KeyboardInterrupt) as raised:
        signal.raise_signal(signal.SIGINT)
    assert type(raised.value) is Interrupt
    assert flag == {"interrupted": True, "signal": signal.SIGINT}
