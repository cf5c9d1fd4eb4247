"""Start a real SITL firmware as a child of the physics process, and stop it with it.

The binary comes from ``GEBRIDGE_ARDUCOPTER`` / ``GEBRIDGE_PX4`` (or an explicit path); unset,
:class:`FirmwareNotFound` names the build script. Each run gets a fresh scratch folder
(ArduPilot's eeprom, PX4's parameters persist there) and the vehicle parameters of
``sitl/data`` plus overrides:

- ArduCopter: ``arducopter --model JSON:127.0.0.1 --defaults PARM[,extra] -I0 -w --home ...
  --speedup X``: MAVLink on tcp:5760 (waits for a GCS there), servo packets to UDP 9002.
- PX4: ``PX4_SYS_AUTOSTART=10016 PX4_PARAM_<NAME>=value... px4 -d -w DIR BUILD/etc`` (airframe
  10016 none_iris starts ``simulator_mavlink``, the TCP client of 4560): MAVLink to UDP 14540
  (offboard/API link) and 14550 (GCS link). Its speed is the simulator's: lock-step.

The child gets SIGTERM if this process dies (``PR_SET_PDEATHSIG``), so no firmware outlives its
physics; :meth:`FirmwareProcess.stop` terminates it (then kills) and is safe to call twice.
"""

from __future__ import annotations

import ctypes
import logging
import os
import shutil
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Literal

from core.mavlink.frames import GeoPoint

Firmware = Literal["arducopter", "px4"]
DATA = Path(__file__).resolve().parents[1] / "data"
PR_SET_PDEATHSIG = 1


@dataclass(frozen=True, slots=True)
class FirmwareSpec:
    """What the project needs to know of one firmware."""

    env_var: str
    build_script: str
    params: Path
    ready_text: str
    gcs_url: str
    gcs_config: Path


SPECS: dict[str, FirmwareSpec] = {
    "arducopter": FirmwareSpec(
        "GEBRIDGE_ARDUCOPTER",
        "ArduPilot's `./waf configure --board sitl && ./waf copter` (docs/arducopter-firmware.md)",
        DATA / "arducopter-bebop.parm",
        "Waiting for connection",  # AP_HAL_SITL UARTDriver, SERIAL0 on tcp:5760
        "tcp:127.0.0.1:5760",
        DATA / "arducopter-bebop.gcs.yaml",
    ),
    "px4": FirmwareSpec(
        "GEBRIDGE_PX4",
        "PX4-Autopilot's `make px4_sitl` (docs/px4-firmware.md)",
        DATA / "px4-bebop.params",
        "Startup script returned successfully",  # platforms/posix/src/px4/common/main.cpp
        "udpin://0.0.0.0:14540",
        DATA / "px4-bebop.gcs.yaml",
    ),
}


class FirmwareNotFound(RuntimeError):
    """The firmware binary is not configured or not executable."""


def firmware_binary(firmware: Firmware, path: str | None = None) -> Path:
    """The binary at ``path`` or in the firmware's environment variable; FirmwareNotFound
    naming the variable and the build script otherwise."""
    spec = SPECS[firmware]
    path = path or os.environ.get(spec.env_var)
    if not path:
        raise FirmwareNotFound(
            f"{firmware}: set {spec.env_var} to a built SITL binary (build it with "
            f"{spec.build_script})"
        )
    binary = Path(path)
    if not binary.is_file() or not os.access(binary, os.X_OK):
        raise FirmwareNotFound(f"{firmware}: {spec.env_var}={path} is not an executable file")
    return binary


def read_params(path: Path) -> list[tuple[str, str]]:
    """``NAME VALUE`` lines (``#`` comments, blank lines skipped); ValueError on a bad line."""
    out = []
    for n, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").split()
        if len(parts) != 2:
            raise ValueError(f"{path}:{n}: want NAME VALUE, got {raw!r}")
        out.append((parts[0], parts[1]))
    return out


def parse_overrides(items: list[str]) -> list[tuple[str, str]]:
    """``NAME=VALUE`` items (``--firmware-param``) -> pairs; ValueError on a bad one."""
    out = []
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name or not value:
            raise ValueError(f"--firmware-param {item!r}: want NAME=VALUE")
        out.append((name.strip(), value.strip()))
    return out


def _die_with_parent() -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def firmware_command(
    firmware: Firmware,
    binary: Path,
    workdir: Path,
    home: GeoPoint,
    overrides: list[tuple[str, str]],
    speedup: float = 1.0,
) -> tuple[list[str], dict[str, str]]:
    """Command line and extra environment that start ``firmware`` in ``workdir``."""
    spec = SPECS[firmware]
    if firmware == "arducopter":
        defaults = str(spec.params)
        if overrides:
            extra = workdir / "overrides.parm"
            extra.write_text("".join(f"{k} {v}\n" for k, v in overrides), encoding="utf-8")
            defaults += f",{extra}"
        home_arg = f"{home.lat_deg},{home.lon_deg},{home.alt_amsl_m},0"
        cmd = [str(binary), "--model", "JSON:127.0.0.1", "--defaults", defaults, "-I0", "-w",
               "--home", home_arg, "--speedup", f"{speedup:g}"]  # fmt: skip
        return cmd, {}
    build = binary.resolve().parents[1]
    env = {"PX4_SYS_AUTOSTART": "10016"}
    for name, value in [*read_params(spec.params), *overrides]:
        env[f"PX4_PARAM_{name}"] = value
    return [str(binary), "-d", "-w", str(workdir), str(build / "etc")], env


class FirmwareProcess:
    """A running firmware: its process, scratch folder and log file."""

    def __init__(
        self,
        firmware: Firmware,
        binary: Path,
        run_dir: Path,
        home: GeoPoint,
        overrides: list[tuple[str, str]] | None = None,
        speedup: float = 1.0,
    ) -> None:
        self.firmware = firmware
        self.workdir = (run_dir / f"{firmware}-work").resolve()
        shutil.rmtree(self.workdir, ignore_errors=True)
        self.workdir.mkdir(parents=True)
        self.log_path = (run_dir / f"{firmware}.log").resolve()
        cmd, env = firmware_command(firmware, binary, self.workdir, home, overrides or [], speedup)
        self._log: IO[bytes] = self.log_path.open("wb")
        self.process = subprocess.Popen(
            cmd, cwd=self.workdir, env={**os.environ, **env}, stdout=self._log,
            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent,
        )  # fmt: skip

    def ready(self) -> bool:
        """True once the firmware logged that it is up (see :data:`SPECS`)."""
        self._log.flush()
        text = self.log_path.read_text(errors="replace")
        return SPECS[self.firmware].ready_text in text

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """Terminate (then kill) the firmware; its exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._log.close()
        return self.process.returncode


def watch(process: FirmwareProcess, on_exit: Callable[[], None], log: logging.Logger) -> None:
    """In a daemon thread: log ``FIRMWARE READY`` once the firmware is up (what launchers wait
    for), and call ``on_exit`` when the firmware process ends."""

    def run() -> None:
        announced = False
        while process.process.poll() is None:
            if not announced and process.ready():
                log.info("FIRMWARE READY: %s (log %s)", process.firmware, process.log_path)
                announced = True
            time.sleep(0.2)
        log.warning("firmware exited with code %s (log %s)", process.process.returncode,
                    process.log_path)  # fmt: skip
        on_exit()

    threading.Thread(target=run, name="firmware-watch", daemon=True).start()
