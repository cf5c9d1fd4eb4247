"""Physics rate and CPU of the ``sitl`` process, idle and under a command storm.

Runs the SITL (default settings, camera on unless ``--no-camera``) as a subprocess with two
UDP links on free ports, like its default 14540/14550 pair, and for each phase measures from
the outside:

- physics rate: simulation time advanced (ATTITUDE.time_boot_ms) per wall second, times the
  physics steps per simulated second (1 / clock.physics_dt_s); baseline = the nominal rate;
- CPU of the SITL process (psutil: user + system time per wall second; 1.0 = one core);
- camera frames: frames announced (CAMERA_TRIGGER) and frames whose every ENCAPSULATED_DATA
  chunk arrived, per second;
- under the storm: messages sent at the vehicle per second (a mix of COMMAND_LONGs it must
  answer, garbage datagrams, bad CRCs and setpoints for another system) and COMMAND_ACKs back.

Usage: python benchmarks/bench_sitl_load.py [--seconds 10] [--no-camera]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import socket
import struct
import subprocess
import sys
import time
from typing import Any

import numpy as np
import psutil
from pymavlink.dialects.v20 import common as mav

PHYSICS_DT_S = 0.001  # clock.physics_dt_s of the default config
ID_ATTITUDE = mav.MAVLINK_MSG_ID_ATTITUDE
ID_TRIGGER = mav.MAVLINK_MSG_ID_CAMERA_TRIGGER
ID_HANDSHAKE = mav.MAVLINK_MSG_ID_DATA_TRANSMISSION_HANDSHAKE
ID_CHUNK = mav.MAVLINK_MSG_ID_ENCAPSULATED_DATA
ID_ACK = mav.MAVLINK_MSG_ID_COMMAND_ACK


def bind_udp() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 24)
    s.bind(("127.0.0.1", 0))
    return s


def msg_id(datagram: bytes) -> int:
    """Message id of a single-frame MAVLink 2 datagram (-1 otherwise)."""
    if len(datagram) < 10 or datagram[0] != 0xFD:
        return -1
    return datagram[7] | (datagram[8] << 8) | (datagram[9] << 16)


class Monitor:
    """Receives one link's telemetry and keeps the figures of the current phase."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.sock.settimeout(0.05)
        self.parser = mav.MAVLink(None)
        self.vehicle_addr: tuple[str, int] | None = None
        self.reset()

    def reset(self) -> None:
        self.first_ms: int | None = None
        self.last_ms = 0
        self.triggers = 0
        self.complete = 0
        self._expected = 0
        self._chunks = 0

    def pump(self, until: float) -> None:
        while time.monotonic() < until:
            try:
                data, addr = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            self.vehicle_addr = addr
            mid = msg_id(data)
            if mid == ID_CHUNK:
                self._chunks += 1
                if self._expected and self._chunks == self._expected:
                    self.complete += 1
            elif mid == ID_HANDSHAKE:
                m = self.parser.decode(bytearray(data))
                self._expected, self._chunks = m.packets, 0
            elif mid == ID_TRIGGER:
                self.triggers += 1
                self._expected = 0
            elif mid == ID_ATTITUDE:
                ms = struct.unpack_from("<I", data, 10)[0]
                self.first_ms = ms if self.first_ms is None else self.first_ms
                self.last_ms = ms


def storm(addr: tuple[str, int], seconds: float, rate_hz: float, counts: Any) -> None:
    """Send a mix of bad and good traffic at ``addr`` at ``rate_hz`` messages per second and
    count the COMMAND_ACKs that come back. ``counts`` = [sent, acks]."""
    rng = np.random.default_rng(0)
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    other = mav.MAVLink(None, srcSystem=2, srcComponent=1)
    frames = [
        bytes(mav.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0).pack(gcs)),
        bytes(mav.MAVLink_command_long_message(1, 1, 185, 0, 1, 0, 0, 0, 0, 0, 0).pack(gcs)),
        bytes(mav.MAVLink_param_request_read_message(1, 1, b"COM_OF_LOSS_T", -1).pack(gcs)),
        bytes(
            mav.MAVLink_set_position_target_local_ned_message(
                0, 2, 1, 1, 3527, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0
            ).pack(other)
        ),
        rng.integers(0, 256, 120, dtype=np.uint8).tobytes(),
    ]
    bad_crc = bytearray(frames[0])
    bad_crc[-1] ^= 0xFF
    frames.append(bytes(bad_crc))
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 24)
    s.setblocking(False)
    sent = acks = 0
    t0 = time.monotonic()
    end = t0 + seconds
    while (now := time.monotonic()) < end:
        due = int((now - t0) * rate_hz)
        while sent < due:
            s.sendto(frames[sent % len(frames)], addr)
            sent += 1
        while True:
            try:
                data = s.recv(65536)
            except BlockingIOError:
                break
            acks += msg_id(data) == ID_ACK
        time.sleep(0.001)
    counts[0], counts[1] = sent, acks


def phase(
    name: str,
    mon: Monitor,
    proc: psutil.Process,
    seconds: float,
    storm_addr: tuple[str, int] | None = None,
    storm_rate_hz: float = 0.0,
) -> dict[str, Any]:
    mon.reset()
    mon.pump(time.monotonic() + 0.3)  # let the phase settle
    mon.reset()
    cpu0 = sum(proc.cpu_times()[:2])
    t0 = time.monotonic()
    sender = None
    counts = mp.Array("q", 2)
    if storm_addr is not None:
        sender = mp.Process(target=storm, args=(storm_addr, seconds, storm_rate_hz, counts))
        sender.start()
    mon.pump(t0 + seconds)
    wall = time.monotonic() - t0
    cpu = (sum(proc.cpu_times()[:2]) - cpu0) / wall
    if sender is not None:
        sender.join()
    sim_s = (mon.last_ms - (mon.first_ms or 0)) * 1e-3
    return {
        "phase": name,
        "physics_hz": sim_s / wall / PHYSICS_DT_S,
        "cpu": cpu,
        "frames_announced_hz": mon.triggers / wall,
        "frames_complete_hz": mon.complete / wall,
        "storm_msgs_hz": counts[0] / wall,
        "acks_hz": counts[1] / wall,
    }


def run(seconds: float, camera: bool, storm_rates_hz: list[float]) -> list[dict[str, Any]]:
    a, b = bind_udp(), bind_udp()
    args = [sys.executable, "-m", "sitl", "--log-level", "WARNING"]
    for s in (a, b):
        args += ["--url", f"udpout://127.0.0.1:{s.getsockname()[1]}"]
    if not camera:
        args.append("--no-camera")
    sitl = subprocess.Popen(args)
    try:
        proc = psutil.Process(sitl.pid)
        mon = Monitor(a)
        other = Monitor(b)  # drain the second link so its socket never fills
        mon.pump(time.monotonic() + 3.0)
        if mon.vehicle_addr is None:
            raise SystemExit("the SITL sent nothing in 3 s")
        other.sock.setblocking(False)
        results = [phase("idle", mon, proc, seconds)]
        # the vehicle answers whoever talks to it: storm from a third socket at its port
        for rate in storm_rates_hz:
            name = f"storm {rate:g}/s"
            results.append(phase(name, mon, proc, seconds, mon.vehicle_addr, rate))
        return results
    finally:
        sitl.terminate()
        sitl.wait(10)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--no-camera", action="store_true")
    p.add_argument(
        "--storm-rates",
        type=float,
        nargs="+",
        default=[2000.0, 10000.0],
        help="messages per second thrown at the vehicle in each storm phase",
    )
    args = p.parse_args()
    baseline = 1.0 / PHYSICS_DT_S
    cam = "camera off" if args.no_camera else "camera on (default)"
    print(f"sitl load, default settings, {cam}, {args.seconds:g} s per phase, 2 CPU cores shared")
    print(f"baseline (nominal) physics rate: {baseline:.0f} Hz")
    for r in run(args.seconds, not args.no_camera, args.storm_rates):
        print(
            f"{r['phase']:>14}: physics {r['physics_hz']:7.1f} Hz "
            f"({r['physics_hz'] / baseline:5.3f} x baseline), "
            f"cpu {100 * r['cpu']:5.1f} % of a core, "
            f"frames {r['frames_complete_hz']:.1f}/{r['frames_announced_hz']:.1f} Hz complete/sent"
            + (
                f", {r['storm_msgs_hz']:.0f} msg/s in, {r['acks_hz']:.0f} acks/s back"
                if r["storm_msgs_hz"]
                else ""
            )
        )


if __name__ == "__main__":
    main()
