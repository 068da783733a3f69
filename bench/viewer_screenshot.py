"""Screenshots of a recording in rerun's web viewer, as a person opening it would see it.

    python bench/viewer_screenshot.py [RECORDING] [--out DIR] [--wait SECONDS]

RECORDING is an ``.rrd`` or a ``solution.json``; by default the paper's Case 1
is solved at degree (6, 6) into a temporary folder (``rodplan solve ... --degree
6,6``) and its ``recording.rrd`` is used.  The recording is served with
``rodplan replay --web`` on two free ports of 127.0.0.1, opened in headless
Chromium (Debian's ``/usr/bin/chromium``, driven by Playwright's Python
package; WebGL through SwiftShader, no GPU needed), and two screenshots are
written into ``bench/results/`` (or ``--out``):

* ``viewer-plan.png``: the first tab, the 3-D world (the target curves, the
  agents, the certificate's marks without their labels, the certificate's
  table under it) and the bounds' time series;
* ``viewer-surfaces.png``: the second tab, the four bound surfaces, each whole.

Look at them.  Needs ``apt-get install -y chromium`` and ``pip install '.[bench]'``
(Playwright and Pillow; no ``playwright install``: the system's Chromium is used).
It fails when the second tab does not open (:func:`tab_selected`): the viewer
then shows a layout of its own, not the recording's blueprint.  Each screenshot is
taken once the page has stopped changing (two equal screenshots in a row, at
least ``--settle`` seconds after loading) or after ``--wait`` seconds.

The viewer's pages are drawn on one canvas, so the second tab is opened by
clicking where its title is: :data:`SURFACES_TAB`, in CSS pixels from the
top left, which does not depend on the window's size (the left panel has a
fixed width).  The web viewer and ``rodplan replay`` are stopped on exit.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
CASE1 = ROOT / "scenarios" / "paper_case1_ellipse.yaml"
SIZE = (1600, 1000)
"""The browser window (CSS pixels)."""
SURFACES_TAB = (333, 50)
"""Where the title of the tab ``bound surfaces`` is (CSS pixels)."""
CHROMIUM_ARGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--ignore-gpu-blocklist", "--no-sandbox"]
"""Software WebGL: the viewer runs without a GPU (it says "Software rasterizer")."""


def chromium() -> str | None:
    """The system's Chromium, if installed."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def solve_case1(folder: Path) -> Path:
    """Case 1 solved at degree (6, 6) into ``folder``; its ``recording.rrd``."""
    subprocess.run([sys.executable, "-m", "rodplan", "solve", str(CASE1), "--degree", "6,6",
                    "--out", str(folder), "--quiet"], check=True)
    return folder / "recording.rrd"


@contextlib.contextmanager
def served(recording: Path, seconds: float = 60.0) -> Iterator[str]:
    """``rodplan replay --web RECORDING`` running; yields the address it prints.

    It runs in a process group of its own, its standard error into a temporary
    file (shown if it fails); on exit it gets SIGTERM (it stops its viewer, then
    exits), and its group SIGKILL if it has not exited 10 s later.
    """
    web, grpc = free_port(), free_port()
    with tempfile.TemporaryFile("w+") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "rodplan", "replay", "--web", str(recording),
             "--web-port", str(web), "--grpc-port", str(grpc)],
            stdout=subprocess.PIPE, stderr=log, text=True, start_new_session=True)
        try:
            yield _address(process, web, seconds, log)
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    with contextlib.suppress(OSError):
                        os.killpg(process.pid, signal.SIGKILL)
                    process.wait()
            if process.stdout:
                process.stdout.close()


def _address(process: subprocess.Popen, web: int, seconds: float, log) -> str:
    """The address ``rodplan replay --web`` prints, once its web server answers."""
    def failed(why: str) -> RuntimeError:
        log.seek(0)
        return RuntimeError(f"{why}\n{log.read()}")

    line = process.stdout.readline() if process.stdout else ""
    if " at " not in line:
        raise failed(f"rodplan replay --web printed no address: {line!r}")
    deadline = time.monotonic() + seconds
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=2):
                return line.split(" at ", 1)[1].split()[0]
        except OSError:
            if time.monotonic() > deadline or process.poll() is not None:
                raise failed("the web viewer did not start") from None
            time.sleep(0.5)


def settled_screenshot(page, path: Path, settle: float, wait: float) -> None:
    """A screenshot once two in a row are equal (after ``settle`` s), or after ``wait`` s."""
    start = time.monotonic()
    time.sleep(settle)
    previous = None
    while True:
        shot = page.screenshot()
        digest = hashlib.sha256(shot).digest()
        if digest == previous or time.monotonic() - start > wait:
            break
        previous = digest
        time.sleep(2.0)
    path.write_bytes(shot)


def screenshots(recording: Path, out: Path = RESULTS, *, prefix: str = "viewer",
                settle: float = 10.0, wait: float = 60.0,
                size: tuple[int, int] = SIZE, browser: str | None = None) -> list[Path]:
    """Serve ``recording``, screenshot both tabs into ``out``; the PNGs' paths."""
    from playwright.sync_api import sync_playwright

    executable = browser or chromium()
    if executable is None:
        raise RuntimeError("no chromium: apt-get install -y chromium")
    out.mkdir(parents=True, exist_ok=True)
    plan, surfaces = out / f"{prefix}-plan.png", out / f"{prefix}-surfaces.png"
    with served(recording) as address, sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        try:
            page = launched.new_page(viewport={"width": size[0], "height": size[1]})
            page.goto(address)
            settled_screenshot(page, plan, settle, wait)
            page.mouse.click(*SURFACES_TAB)
            settled_screenshot(page, surfaces, 3.0, wait)
        finally:
            launched.close()
    if not tab_selected(surfaces) or tab_selected(plan):
        raise RuntimeError(f"the tab 'bound surfaces' did not open (see {plan}): is the "
                           "recording's blueprint applied?")
    return [plan, surfaces]


def tab_selected(png: Path) -> bool:
    """Whether the tab at :data:`SURFACES_TAB` is the selected one: rerun draws its title on
    blue (the viewer's own heuristic layout, without the recording's blueprint, has no tabs
    there)."""
    from PIL import Image

    x, y = SURFACES_TAB
    with Image.open(png) as image:
        box = image.convert("RGB").crop((x - 30, y - 6, x + 30, y + 6))
        blue = sum(count for count, (r, g, b) in box.getcolors(box.width * box.height)
                   if b > 180 and r < 80 and g < 150)
    return blue > 0.5 * box.width * box.height


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("recording", nargs="?", type=Path,
                        help="an .rrd or a solution.json (default: Case 1 solved at (6, 6))")
    parser.add_argument("--out", type=Path, default=RESULTS, help="folder of the PNGs")
    parser.add_argument("--prefix", default="viewer", help="start of the PNGs' names")
    parser.add_argument("--settle", type=float, default=10.0,
                        help="seconds before the first screenshot is compared")
    parser.add_argument("--wait", type=float, default=60.0,
                        help="seconds at most before each screenshot")
    parser.add_argument("--chromium", default=None, help="the browser (default: chromium)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="rodplan-viewer-") as folder:
        recording = args.recording or solve_case1(Path(folder) / "case1")
        paths = screenshots(recording, args.out, prefix=args.prefix, settle=args.settle,
                            wait=args.wait, browser=args.chromium)
    for path in paths:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
