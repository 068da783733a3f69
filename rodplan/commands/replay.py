"""``rodplan replay FILE``: open a recording in the rerun viewer shipped with rerun-sdk.

FILE is an ``.rrd`` or a ``solution.json``; a solution is recorded first, into
a temporary folder removed when the viewer exits.  ``--web`` serves the web
viewer over HTTP instead (no display needed) and prints its address.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Annotated
from urllib.parse import quote

import typer

from rodplan.agents import RATE
from rodplan.commands.record import RECORDING_NAME, load, write_recording

LOCAL = "127.0.0.1"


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


def run_viewer(command: list[str]) -> int:
    """Run the viewer until it exits (or Ctrl-C); its exit status (130 when interrupted)."""
    process = subprocess.Popen(command)
    try:
        return process.wait()
    except KeyboardInterrupt:
        process.terminate()
        process.wait()
        return 130


def _view(path: Path, web: bool, web_port: int, grpc_port: int, bind: str) -> int:
    if web:
        typer.echo(f"serving the web viewer at {web_address(web_port, grpc_port, bind)} "
                   "(open it in a browser; Ctrl-C to stop)")
    return run_viewer(viewer_command(path, web, web_port, grpc_port, bind))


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
) -> None:
    """Open a recording (or a solution.json, recorded first) in the rerun viewer.

    Exits with the viewer's status; 1 when there is no display and no --web,
    2 for a file that is neither a recording nor a solution.
    """
    if not web and not has_display():
        typer.echo("no display to open the viewer on: use `rodplan replay --web FILE` and open "
                   "the address it prints in a browser", err=True)
        raise typer.Exit(code=1)
    path = Path(file)
    if path.suffix == ".rrd":
        if not path.is_file():
            typer.echo(f"{file}: no such recording", err=True)
            raise typer.Exit(code=2)
        code = _view(path, web, web_port, grpc_port, bind)
    else:
        solution, scenario, certificate = load(file)
        with tempfile.TemporaryDirectory(prefix="rodplan-replay-") as folder:
            recorded = write_recording(solution, scenario, Path(folder) / RECORDING_NAME,
                                       None, RATE, certificate=certificate)
            code = _view(recorded, web, web_port, grpc_port, bind)
    if code:
        raise typer.Exit(code=code)
