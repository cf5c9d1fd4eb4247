"""Start real SITL firmware on the project's physics for ``gcs fly --firmware``: one child,
``python -m sitl --px4-sim|--ardupilot-json --start-firmware``, which serves the physics and
starts (and stops) the firmware itself; the ground station never imports the simulator.

The firmware binary comes from ``GEBRIDGE_PX4`` / ``GEBRIDGE_ARDUCOPTER`` in the environment
(the simulator checks it and names the build script when it is unset). Ready = the simulator
logged ``FIRMWARE READY``; the ground station then connects where the firmware talks:
PX4's offboard/API link (it sends to UDP 14540) or ArduCopter's SERIAL0 (TCP 5760). The camera
and the simulator's truth come on the companion link, UDP 14561.
"""

from __future__ import annotations

import contextlib
import ctypes
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Literal

Firmware = Literal["arducopter", "px4"]
FIRMWARES: tuple[Firmware, ...] = ("arducopter", "px4")
SITL_DATA = Path(__file__).resolve().parents[2] / "sitl" / "data"
"""The vehicle files beside the simulator (read as files: the GCS settings for a firmware)."""
READY_TEXT = "FIRMWARE READY"
READY_TIMEOUT_S = 120.0
CAMERA_SEND = "udpout://127.0.0.1:14561"
CAMERA_LISTEN = "udpin://0.0.0.0:14561"
PR_SET_PDEATHSIG = 1


@dataclass(frozen=True, slots=True)
class FirmwareLink:
    """Where the ground station meets one firmware, and its settings file."""

    bridge_flag: str
    url: str
    gcs_config: Path


LINKS: dict[str, FirmwareLink] = {
    "arducopter": FirmwareLink(
        "--ardupilot-json", "tcp:127.0.0.1:5760", SITL_DATA / "arducopter-bebop.gcs.yaml"
    ),
    "px4": FirmwareLink("--px4-sim", "udpin://0.0.0.0:14540", SITL_DATA / "px4-bebop.gcs.yaml"),
}


class FirmwareStartError(RuntimeError):
    """The simulator or the firmware did not come up (the message quotes its log)."""


def _die_with_parent() -> None:
    ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


class FirmwareSitl:
    """The physics + firmware process for one flight; :meth:`stop` ends both."""

    def __init__(
        self,
        firmware: Firmware,
        seed: int,
        run_dir: Path,
        speed: float | None = None,
        params: tuple[str, ...] = (),
    ) -> None:
        if firmware not in LINKS:
            raise ValueError(f"--firmware {firmware!r}: choose from {', '.join(FIRMWARES)}")
        self.link = LINKS[firmware]
        run_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = run_dir / "physics-firmware.log"
        cmd = [
            sys.executable, "-m", "sitl", self.link.bridge_flag, "--start-firmware",
            "--seed", str(seed), "--camera-url", CAMERA_SEND, "--run-dir", str(run_dir),
        ]  # fmt: skip
        if speed is not None:
            cmd += ["--speed", f"{speed:g}"]
        for p in params:
            cmd += ["--firmware-param", p]
        self._log: IO[bytes] = self.log_path.open("wb")
        self.process = subprocess.Popen(
            cmd, stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            preexec_fn=_die_with_parent,
        )  # fmt: skip

    def wait_ready(self, timeout_s: float = READY_TIMEOUT_S) -> None:
        """Return once the firmware is up; FirmwareStartError (with the log's tail) if the
        process exits first or ``timeout_s`` passes."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._log.flush()
            text = self.log_path.read_text(errors="replace")
            if READY_TEXT in text:
                return
            if self.process.poll() is not None:
                raise FirmwareStartError(self._tail(text, "exited"))
            time.sleep(0.2)
        raise FirmwareStartError(self._tail(self.log_path.read_text(errors="replace"), "not ready"))

    def _tail(self, text: str, what: str) -> str:
        lines = "\n".join(text.strip().splitlines()[-8:])
        return f"physics + firmware {what} (log {self.log_path}):\n{lines}"

    def stop(self, timeout_s: float = 10.0) -> int | None:
        """SIGTERM (the simulator stops its firmware), then kill; the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        with contextlib.suppress(OSError):
            self._log.close()
        return self.process.returncode
