"""A paced flight (``clock.gcs_latency_s``) over a lossy control link and through a short
blackout: a lost FRAME_ACK is sent again after two frame periods without a frame, instead of
stopping the simulation until the SITL's 2 s wall timeout while it waits for the ack and the
ground station for the next frame (a 30-minute soak at 2 % loss had 533 such stalls);
FRAME_NONE releases a frame the blackout took (``sitl.pacing``); and while landing the ground
station acks each frame at once, and says FRAME_END when its mission is over, so that the
vehicle does not wait for its timeout while the report is written. Built-in SITL, chaos
proxy, ~30 s wall."""

from __future__ import annotations

import asyncio
import re
from pathlib import Path

import pytest
from pymavlink import mavutil

from core.mavlink.encodings import FRAME_ACK, FRAME_END, FRAME_NONE
from lab.chaos.camera import IMAGE_IDS
from lab.chaos.proxy import ChaosProxy
from lab.chaos.spec import ChaosSpec
from lab.reliability.flight import ChaosCase, fly_case
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.e2e

LOSSY = ChaosCase("loss 5 % on the control link", ChaosSpec(drop=0.05, exempt_ids=IMAGE_IDS))
BLACKOUT_S = 0.5
"""Simulation seconds, in the hold: 1 s of wall time after the flight CSV's first rows."""
PACER = re.compile(
    r"waited for the GCS (\d+) times \((\d+) timeouts, (\d+) frames it never got\); FRAME_END (\d+)"
)


def test_a_lost_frame_ack_does_not_stall_the_paced_simulation(tmp_path: Path) -> None:
    settings = flight_settings({"scenario.duration_s": 10.0})
    csv = tmp_path / "run" / "flight.csv"

    async def black_out_in_the_hold(proxy: ChaosProxy) -> None:
        while not csv.is_file() or csv.stat().st_size < 2000:  # the vision loop's rows
            await asyncio.sleep(0.1)
        await asyncio.sleep(1.0)
        proxy.black_out(BLACKOUT_S)
        await asyncio.Event().wait()

    record = asyncio.run(
        fly_case(settings, LOSSY, 3, tmp_path / "run", monitor=black_out_in_the_hold)
    )
    assert record.completed and record.landed_safely, (record.error, record.events)
    lines = (tmp_path / "run" / "sitl.log").read_text(encoding="utf-8")
    waits, timeouts, not_received, ended = map(int, PACER.findall(lines)[-1])
    dropped = record.proxy["to_vehicle"]["dropped"]  # setpoints, acks, ...
    assert waits > 20 and dropped > 5, (waits, record.proxy)  # it was paced, and lossy
    # none a lost ack's or frame's, nor the landing's (it acks each frame at once), nor after
    # the mission (FRAME_END, below; on a loaded machine the report took over 2 s before the
    # SITL was stopped; when it is stopped at once, FRAME_END may arrive after its stop line)
    assert timeouts == 0, (timeouts, not_received, dropped, ended)
    # The blackout took an ack (FRAME_NONE then acks that frame) or, when it fell while a frame
    # travelled, a frame (FRAME_NONE releases it, counted by the SITL): either way FRAME_NONE.
    assert record.proxy["to_vehicle"]["blackout_dropped"] >= 1, record.proxy
    sent = mavutil.mavlink_connection(str(tmp_path / "run" / "flight.tlog"))
    names = []
    while (msg := sent.recv_match(type="NAMED_VALUE_INT")) is not None:
        names.append(msg.name)
    assert names.count(FRAME_NONE) >= 1 and names.count(FRAME_ACK) > 100, set(names)
    assert names[-1] == FRAME_END, names[-5:]
