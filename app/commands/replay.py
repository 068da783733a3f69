"""``rodplan replay FILE``: open a recording in the rerun viewer shipped with rerun-sdk.

FILE is an ``.rrd`` or a ``solution.json``; a solution is re-certified and
recorded first (refused, exit 3, when its certificate fails, unless
``--unverified``), into a temporary folder removed when the viewer exits.
``--web`` serves the web viewer over HTTP instead (no display needed) and
prints its address.

The viewer (``python -m rerun``, which runs rerun's own binary as its child)
is started in a process group of its own.  SIGINT, SIGTERM and SIGHUP are
handled alike: the whole group is stopped (SIGTERM, then SIGKILL after
:data:`STOP_SECONDS`) before the command exits with 128 + the signal's number,
so no web server is left holding its ports.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated
from urllib.parse import quote

import typer

from rodplan.agents import RATE, sample_count
from rodplan.errors import CommandFailed, cannot_write
from rodplan.preflight import check_samples
from rodplan.solvers.sheet_solution import SheetSolution
from rodplan.trusted import load_plan

LOCAL = "127.0.0.1"
STOP_SECONDS = 5.0
"""How long the viewer is given to exit after SIGTERM before it is killed."""
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))
"""The signals that stop the viewer and then the command."""


def has_display() -> bool:
    """Whether a native window can open: always on macOS and Windows, else X11 or Wayland."""
    if sys.platform == "darwin" or os.name == "nt":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def viewer_command(path: Path, web: bool, web_port: int, grpc_port: int,
                   bind: str = LOCAL) -> list[str]:
    """The rerun CLI (``python -m rerun``, the binary shipped with rerun-sdk) for ``path``.

    The web viewer listens on ``bind`` only (this machine by default; rerun's
    own default is every interface).
    """
    command = [sys.executable, "-m", "rerun"]
    if web:
        command += ["--serve-web", "--web-viewer-port", str(web_port), "--port", str(grpc_port),
                    "--bind", bind]
    return [*command, str(path)]


def web_address(web_port: int, grpc_port: int, bind: str = LOCAL) -> str:
    """The web viewer's address, connected to the gRPC server that holds the recording."""
    host = LOCAL if bind in ("0.0.0.0", "::") else bind
    proxy = quote(f"rerun+http://{host}:{grpc_port}/proxy", safe="")
    return f"http://{host}:{web_port}/?url={proxy}"


class Stopped(BaseException):
    """A stop signal (:data:`STOP_SIGNALS`) received while the viewer runs.

    A ``BaseException``, like ``KeyboardInterrupt``, so that no ``except
    Exception`` swallows it and every ``with`` block (the temporary folder
    of a recorded solution) unwinds.
    """

    def __init__(self, number: int) -> None:
        super().__init__(number)
        self.number = number


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """While the block runs, SIGINT, SIGTERM and SIGHUP raise :class:`Stopped`.

    The previous handlers are restored afterwards.  Outside the main thread
    (where handlers cannot be set) the block runs unchanged.
    """
    def handler(number: int, frame: object) -> None:
        raise Stopped(number)

    previous = {}
    try:
        for number in STOP_SIGNALS:
            previous[number] = signal.signal(number, handler)
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for number, old in previous.items():
            signal.signal(number, old)


def stop_viewer(process: subprocess.Popen, seconds: float = STOP_SECONDS) -> None:
    """Stop the viewer and whatever it started: its process group gets SIGTERM, and SIGKILL
    what is still running after ``seconds``.  Further stop signals are ignored meanwhile."""
    def send(number: int) -> bool:
        """Signal the group (0: only whether it still has a process)."""
        try:
            if os.name == "posix":
                os.killpg(process.pid, number)
            elif number == signal.SIGTERM:
                process.terminate()
            elif number:
                process.kill()
        except OSError:  # no such group (any more)
            return False
        return True

    ignored = {}
    with contextlib.suppress(ValueError):  # not the main thread
        for number in STOP_SIGNALS:
            ignored[number] = signal.signal(number, signal.SIG_IGN)
    try:
        deadline = time.monotonic() + seconds
        send(signal.SIGTERM)
        try:
            process.wait(timeout=seconds)
        except subprocess.TimeoutExpired:
            send(getattr(signal, "SIGKILL", signal.SIGTERM))
            process.wait()
        if os.name == "posix":  # the group outlives its leader while rerun's binary runs
            while send(0) and time.monotonic() < deadline:
                time.sleep(0.05)
            send(signal.SIGKILL)
    finally:
        for number, old in ignored.items():
            signal.signal(number, old)


def run_viewer(command: list[str]) -> int:
    """Run the viewer until it exits or a stop signal comes; its exit status, or 128 + the
    signal's number (130 for Ctrl-C, 143 for SIGTERM) once the viewer is stopped.

    The viewer runs in a process group of its own, so that stopping it stops
    rerun's binary too (``python -m rerun`` runs it as a child, which a
    SIGTERM to the wrapper alone leaves running, web server and ports included).
    """
    with stop_signals():
        try:
            process = subprocess.Popen(command, start_new_session=os.name == "posix")
        except (Stopped, KeyboardInterrupt) as error:  # before it started
            return 128 + getattr(error, "number", signal.SIGINT)
        try:
            return process.wait()
        except (Stopped, KeyboardInterrupt) as error:
            stop_viewer(process)
            typer.echo("\ninterrupted: the viewer is stopped", err=True)
            return 128 + getattr(error, "number", signal.SIGINT)
        except BaseException:
            stop_viewer(process)
            raise


def _view(path: Path, web: bool, web_port: int, grpc_port: int, bind: str) -> int:
    if web:
        typer.echo(f"serving the web viewer at {web_address(web_port, grpc_port, bind)} "
                   "(open it in a browser; Ctrl-C to stop)")
    return run_viewer(viewer_command(path, web, web_port, grpc_port, bind))


def _record(plan, target: Path) -> Path:
    """The recording of a re-certified plan, a rod's or a sheet's, written to ``target``."""
    if isinstance(plan.solution, SheetSolution):
        from rodplan.sheets import record_sheet

        return record_sheet(plan.solution, plan.scenario, target)
    from rodplan.recording import record

    return record(plan.solution, plan.scenario, target, rate=RATE,
                  certificate=plan.certificate)


def replay_command(
    file: Annotated[str, typer.Argument(help="A recording (.rrd) or a solution.json.",
                                        metavar="FILE")],
    web: Annotated[bool, typer.Option(
        "--web", help="Serve the web viewer and print its address (no display needed).")] = False,
    web_port: Annotated[int, typer.Option(
        "--web-port", min=1, max=65535, help="HTTP port of the web viewer.")] = 9090,
    grpc_port: Annotated[int, typer.Option(
        "--grpc-port", min=1, max=65535, help="Port of the gRPC server the web viewer reads.")
    ] = 9876,
    bind: Annotated[str, typer.Option(
        "--bind", help="Address the web viewer listens on (0.0.0.0: every interface).")
    ] = LOCAL,
    unverified: Annotated[bool, typer.Option(
        "--unverified", help="Record a solution.json even when its recomputed certificate "
                             "fails (with a warning).")] = False,
) -> None:
    """Open a recording (or a solution.json, re-certified and recorded first) in the rerun
    viewer.

    Exits with the viewer's status; 1 when there is no display and no --web,
    2 for a file that is neither a recording nor a solution, 3 for a solution
    whose certificate fails (unless --unverified), 128 + the signal's number
    when stopped by SIGINT, SIGTERM or SIGHUP (the viewer is stopped first).
    """
    if not web and not has_display():
        raise CommandFailed("no display to open the viewer on: use `rodplan replay --web FILE` "
                            "and open the address it prints in a browser", code=1)
    path = Path(file)
    if path.suffix == ".rrd":
        if not path.is_file():
            raise CommandFailed(f"{file}: no such recording")
        code = _view(path, web, web_port, grpc_port, bind)
    else:
        plan = load_plan(file, unverified=unverified, use="replay", sheets=True)
        solution, scenario = plan.solution, plan.scenario
        sheet = isinstance(solution, SheetSolution)  # a sheet (issue 18): its own drawing
        if not sheet and math.isfinite(solution.horizon):  # else record says it cannot be
            check_samples(scenario.formation.agents, sample_count(solution.horizon, RATE),
                          f"{file}: formation.agents")  # drawn (exit 3)
        with tempfile.TemporaryDirectory(prefix="rodplan-replay-") as folder:
            target = Path(folder) / "recording.rrd"
            try:
                recorded = _record(plan, target)
            except OSError as error:  # a full temporary folder
                raise cannot_write(target, error) from None
            code = _view(recorded, web, web_port, grpc_port, bind)
    if code:
        raise typer.Exit(code=code)
