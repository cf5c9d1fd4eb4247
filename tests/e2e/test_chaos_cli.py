"""``gcs chaos`` as a process: forwards real UDP with the given faults, prints its counts as
JSON when its duration ends, and rejects bad options with exit code 2 naming the option."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest

from gcs.app.builtin_sitl import free_udp_port

GCS = [sys.executable, "-c", "from lab.cli import app; app()"]


@pytest.mark.e2e
def test_chaos_command_forwards_with_loss_and_reports_counts():
    listen = free_udp_port()
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(0.2)
    args = ["chaos", "--listen", f"127.0.0.1:{listen}", "--forward"]
    args += [f"127.0.0.1:{gcs.getsockname()[1]}", "--drop", "0.5", "--delay", "5ms±2"]
    args += ["--seed", "4", "--duration", "6"]
    proc = subprocess.Popen([*GCS, *args], stdout=subprocess.PIPE, text=True)
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    got = 0
    try:
        time.sleep(2.5)  # start-up (imports)
        for i in range(200):
            vehicle.sendto(b"\xfd" + bytes([i]) * 20, ("127.0.0.1", listen))
            time.sleep(0.002)
        while True:
            try:
                gcs.recv(100)
                got += 1
            except TimeoutError:
                break
        out, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
        vehicle.close()
        gcs.close()
    stats = json.loads(out[out.index("{") :])
    down = stats["to_gcs"]
    assert down["received"] == 200 and down["delivered"] == got
    assert down["dropped"] + down["delivered"] == 200 and 60 < down["dropped"] < 140


def test_bad_options_exit_2_naming_the_option():
    for bad in (["--delay", "soon"], ["--blackout", "2s"], ["--drop", "3"]):
        args = ["chaos", "--listen", "127.0.0.1:1", "--forward", "127.0.0.1:2", *bad]
        r = subprocess.run([*GCS, *args], capture_output=True, text=True, timeout=30)
        assert r.returncode == 2, r
        assert bad[0].lstrip("-") in r.stdout + r.stderr
