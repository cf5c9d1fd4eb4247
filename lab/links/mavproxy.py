"""MAVProxy (GPL-3, the optional ``mavproxy`` extra) as a separate process beside the built-in
SITL on loopback: what a user's third-party ground station or router sees. Nothing imports
MAVProxy; tests using it skip when ``mavproxy.py`` is not installed (``needs_mavproxy``)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))
HAVE_MAVPROXY = os.path.exists(MAVPROXY)
MISSING = "MAVProxy not installed (pip install -e '.[mavproxy]')"


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_sitl(
    personality: str, urls: list[str], log: Path, *extra: str
) -> subprocess.Popen[bytes]:
    """The built-in SITL in its own process (real time), on ``urls``."""
    args = [sys.executable, "-m", "sitl", "--personality", personality, "--log-level", "WARNING"]
    for url in urls:
        args += ["--url", url]
    return subprocess.Popen([*args, *extra], stdout=log.open("wb"), stderr=subprocess.STDOUT)


def wait_for_tcp(port: int, timeout_s: float = 60.0) -> None:
    """Until something listens on 127.0.0.1:port (the SITL's start-up takes seconds)."""
    end = time.monotonic() + timeout_s
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
            return
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.3)


def start_mavproxy(workdir: Path, master: str, *extra: str) -> subprocess.Popen[bytes]:
    """MAVProxy non-interactive on ``master``; its output in workdir/mavproxy.out, its .tlog
    in workdir/mavproxy.tlog."""
    args = [
        MAVPROXY,
        f"--master={master}",
        "--non-interactive",
        f"--state-basedir={workdir}",
        f"--logfile={workdir / 'mavproxy.tlog'}",
        *extra,
    ]
    out = (workdir / "mavproxy.out").open("wb")
    return subprocess.Popen(
        args, stdin=subprocess.PIPE, stdout=out, stderr=subprocess.STDOUT, cwd=workdir
    )


def stop(proc: subprocess.Popen[bytes], timeout_s: float = 10.0) -> None:
    """SIGINT (MAVProxy and the SITL shut down cleanly on it), then SIGKILL."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def wait_for_text(path: Path, text: str, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if path.exists() and text in path.read_text(errors="replace"):
            return True
        time.sleep(0.2)
    return False
