"""A paced flight (``clock.gcs_latency_s``) over a lossy control link: a lost FRAME_ACK is sent
again after a setpoint period without a frame, instead of stopping the simulation until the
SITL's 2 s wall timeout while it waits for the ack and the ground station for the next frame
(a 30-minute soak at 2 % loss had 533 such stalls). Built-in SITL, chaos proxy, ~25 s wall."""

from __future__ import annotations

import asyncio
import re
from pathlib import Path

import pytest

from lab.chaos.camera import IMAGE_IDS
from lab.chaos.spec import ChaosSpec
from lab.reliability.flight import ChaosCase, fly_case
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.e2e

LOSSY = ChaosCase("loss 5 % on the control link", ChaosSpec(drop=0.05, exempt_ids=IMAGE_IDS))
PACER = re.compile(r"waited for the GCS (\d+) times \((\d+) timeouts\)")


def test_a_lost_frame_ack_does_not_stall_the_paced_simulation(tmp_path: Path) -> None:
    settings = flight_settings({"scenario.duration_s": 10.0})
    record = asyncio.run(fly_case(settings, LOSSY, 3, tmp_path / "run"))
    assert record.completed and record.landed_safely, (record.error, record.events)
    lines = (tmp_path / "run" / "sitl.log").read_text(encoding="utf-8")
    waits, timeouts = map(int, PACER.findall(lines)[-1])
    dropped = record.proxy["to_vehicle"]["dropped"]  # setpoints, acks, ...
    assert waits > 50 and dropped > 5, (waits, record.proxy)  # it was paced, and lossy
    # one timeout is the end of the vision loop (the landing), none is a lost ack's
    assert timeouts <= 1, (timeouts, dropped)
