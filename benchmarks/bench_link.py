"""Link throughput: messages/s the GCS receive path sustains, against bare pymavlink parsing.

1. In-process: the same datagrams through ``pymavlink parse_buffer`` alone (baseline) and
   through the link's whole receive path (parser + target filter + bus publish to one
   subscriber + tlog tee) -> messages/s and the ratio.
2. Over loopback UDP: a sender socket bursts the datagrams at the GCS's udpin endpoint;
   received messages/s and the fraction lost (the kernel drops what the loop cannot read).

Run: python benchmarks/bench_link.py
"""

from __future__ import annotations

import asyncio
import socket
import tempfile
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.bus import ANY
from gcs.link.connection import MavlinkConnection
from gcs.link.tlog import TlogWriter

N_DATAGRAMS = 30_000
IDS = {"target_system": 1, "target_component": 1, "own_system": 255, "own_component": 190}


def make_datagrams(n: int) -> list[bytes]:
    """A telemetry-like mix: ATTITUDE, LOCAL_POSITION_NED, HIGHRES_IMU, ENCAPSULATED_DATA."""
    mav = mavlink.MAVLink(None, 1, 1)
    chunk = bytes(range(253))
    makers = [
        lambda i: mav.attitude_encode(i, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0),
        lambda i: mav.local_position_ned_encode(i, 1.0, 2.0, -1.0, 0.0, 0.0, 0.0),
        lambda i: mav.highres_imu_encode(i, 0, 0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        lambda i: mav.encapsulated_data_encode(i & 0xFFFF, chunk),
    ]
    return [bytes(makers[i % 4](i).pack(mav)) for i in range(n)]


def bench_parser(datagrams: list[bytes]) -> float:
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    t0 = time.perf_counter()
    n = sum(len(mav.parse_buffer(d) or ()) for d in datagrams)
    dt = time.perf_counter() - t0
    assert n == len(datagrams)
    return n / dt


async def bench_link_path(datagrams: list[bytes], tlog_path: Path) -> float:
    conn = await MavlinkConnection.open("udpin://127.0.0.1:0", heartbeat=False, **IDS)
    q = conn.bus.subscribe(ANY, 64)
    with TlogWriter(tlog_path) as tlog:
        conn.add_tap(tlog.write)
        src = ("127.0.0.1", 1)
        t0 = time.perf_counter()
        for d in datagrams:
            conn._on_data(d, src)
        dt = time.perf_counter() - t0
    await conn.close()
    assert conn.stats.accepted == len(datagrams) and q.qsize() == 64
    return len(datagrams) / dt


async def bench_udp(datagrams: list[bytes], burst: int) -> tuple[float, float]:
    """Send bursts of ``burst`` datagrams, each after the link has read the previous one."""
    conn = await MavlinkConnection.open("udpin://127.0.0.1:0", heartbeat=False, **IDS)
    conn.bus.subscribe(ANY, 64)
    port = conn.transport.local_address[1]  # type: ignore[attr-defined]
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    st = conn.stats
    t0 = time.perf_counter()
    for i in range(0, len(datagrams), burst):
        for d in datagrams[i : i + burst]:
            tx.sendto(d, ("127.0.0.1", port))
        sent, spins = i + burst, 0
        while st.accepted + st.malformed < sent and spins < 1000:
            await asyncio.sleep(0)
            spins += 1
    dt = time.perf_counter() - t0
    tx.close()
    await conn.close()
    return st.accepted / dt, 1.0 - st.accepted / len(datagrams)


def main() -> None:
    datagrams = make_datagrams(N_DATAGRAMS)
    base = bench_parser(datagrams)
    with tempfile.TemporaryDirectory() as tmp:
        link = asyncio.run(bench_link_path(datagrams, Path(tmp) / "bench.tlog"))
    print(f"messages: {N_DATAGRAMS} (ATTITUDE, LOCAL_POSITION_NED, HIGHRES_IMU, ENCAPSULATED_DATA)")
    print(f"pymavlink parse_buffer alone      : {base:10.0f} msg/s")
    print(f"link receive path (+filter,bus,tlog): {link:10.0f} msg/s  ratio {link / base:.2f}")
    for burst in (1, 16, 64):
        rate, lost = asyncio.run(bench_udp(datagrams, burst))
        print(
            f"loopback UDP in, bursts of {burst:3d}    : {rate:10.0f} msg/s  lost {lost:.1%}"
            " (sender in the same loop)"
        )


if __name__ == "__main__":
    main()
