"""Screenshot of a flight recording in rerun's web viewer, as a user would see it (for the docs;
not part of CI).

Serves FLIGHT.rrd with the installed rerun's own web viewer on localhost, opens it in headless
Chromium through chromedriver (Debian: ``apt-get install chromium chromium-driver``; Python:
``pip install selenium``), waits for the recording to load, optionally clicks once
(``--click x,y``, e.g. on the time bar to move the time cursor), and saves a PNG.

    python docs/tools/rerun_screenshot.py runs/<run>/flight.rrd docs/rerun-view.png
        [--click 830,793] [--wait-s 120]
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

from selenium import webdriver
from selenium.common.exceptions import TimeoutException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.actions.action_builder import ActionBuilder

CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",  # software WebGL: the viewer renders without a GPU
)


def wait_http(url: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            urllib.request.urlopen(url, timeout=2).close()
            return
        except OSError:
            if time.monotonic() > deadline:
                raise SystemExit(f"the rerun web viewer did not answer on {url}") from None
            time.sleep(0.5)


def save_screenshot(driver: webdriver.Chrome, png: Path, attempts: int = 5) -> None:
    """The software renderer can be busy for longer than chromedriver waits: retry."""
    for attempt in range(attempts):
        try:
            driver.save_screenshot(str(png))
            return
        except TimeoutException:
            if attempt == attempts - 1:
                raise
            time.sleep(5.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", type=Path)
    ap.add_argument("png", type=Path)
    ap.add_argument("--web-port", type=int, default=19090)
    ap.add_argument("--grpc-port", type=int, default=19876)
    ap.add_argument("--size", default="1600,1000", help="window width,height [px]")
    ap.add_argument("--wait-s", type=float, default=40.0, help="time for the viewer to load")
    ap.add_argument(
        "--click",
        default=None,
        help="x,y [px] to click once loaded, e.g. on the time bar to move the time cursor",
    )
    ap.add_argument("--rerun", default=shutil.which("rerun"), help="the rerun CLI")
    args = ap.parse_args()
    if args.rerun is None:
        raise SystemExit("no rerun CLI found: give --rerun (it comes with rerun-sdk)")
    rerun = args.rerun
    server = subprocess.Popen(
        [
            rerun, str(args.rrd), "--web-viewer", "--bind", "127.0.0.1",
            "--web-viewer-port", str(args.web_port), "--port", str(args.grpc_port),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={"BROWSER": "true", "PATH": "/usr/bin:/bin"},
        start_new_session=True,  # the CLI wrapper starts the viewer binary as a child
    )  # fmt: skip
    profile = tempfile.mkdtemp(prefix="rerun-shot-")
    try:
        base = f"http://127.0.0.1:{args.web_port}"
        wait_http(base, 60.0)
        opts = webdriver.ChromeOptions()
        opts.binary_location = "/usr/bin/chromium"
        for flag in CHROMIUM_FLAGS:
            opts.add_argument(flag)
        opts.add_argument(f"--user-data-dir={profile}")
        opts.add_argument(f"--window-size={args.size}")
        driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
        try:
            source = f"rerun+http://127.0.0.1:{args.grpc_port}/proxy"
            driver.get(f"{base}/?url={urllib.parse.quote(source, safe='')}")
            time.sleep(args.wait_s)
            if args.click:
                x, y = (int(v) for v in args.click.split(","))
                clicks = ActionBuilder(driver)
                clicks.pointer_action.move_to_location(x, y).click()
                clicks.perform()
                time.sleep(10.0)
            args.png.parent.mkdir(parents=True, exist_ok=True)
            save_screenshot(driver, args.png)
        finally:
            driver.quit()
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=10)
        shutil.rmtree(profile, ignore_errors=True)
    print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
