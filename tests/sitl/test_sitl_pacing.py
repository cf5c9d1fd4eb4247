"""``clock.gcs_latency_s``: a real-time SITL waits for the ground station's FRAME_ACK of each
downward camera frame (sitl.pacing), and stops waiting when the acks stop."""

from __future__ import annotations

import itertools
import threading
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import FRAME_ACK, FRAME_END, FRAME_NONE
from core.settings import load_settings
from sitl.app import SitlApp
from sitl.mavlink.transports import open_transport
from sitl.pacing import GcsPacer
from tests.support.sitl_rig import Peer

FRAME_PERIOD_S = 1.0 / 15.0  # config.yaml's camera rate


def test_pacer_waits_only_for_an_unanswered_frame_past_its_latency() -> None:
    p = GcsPacer(0.02)
    p.frame_sent(0, 1.0)
    assert not p.must_wait(5.0)  # no ack ever: not paced (e.g. a GCS without acks)
    p.ack(0)
    p.frame_sent(1, 1.1)
    assert not p.must_wait(1.11) and p.must_wait(1.12)
    p.ack(1)
    assert not p.must_wait(1.2)
    p.frame_sent(2, 1.2)
    p.ack(3)  # a newer frame's ack answers the older one too
    assert not p.must_wait(1.3)
    p.frame_sent(4, 1.3)
    p.ack(3)  # an ordinary ack of an older frame: frame 4 still waits
    assert p.must_wait(1.4) and p.frames_not_received == 0
    p.ack(3, newest=True)  # FRAME_NONE: 3 is the GCS's newest, frame 4 never reached it
    assert not p.must_wait(1.4) and p.frames_not_received == 1
    p.frame_sent(5, 1.4)
    p.ack(5, newest=True)  # its ack was lost: FRAME_NONE acks it
    assert not p.must_wait(1.5) and p.frames_not_received == 1
    p.frame_sent(6, 1.5)
    p.gave_up()
    assert not p.must_wait(2.0) and p.timeouts == 1
    with pytest.raises(ValueError, match="gcs latency"):
        GcsPacer(0.0)


def test_the_pacing_messages_ack_release_and_end() -> None:
    p = GcsPacer(0.02)
    p.on_message(FRAME_ACK, 0)
    p.frame_sent(1, 1.0)
    assert p.must_wait(1.1)
    p.on_message(FRAME_NONE, 0)  # frame 1 never reached the ground station
    assert not p.must_wait(1.1) and p.frames_not_received == 1
    p.frame_sent(2, 1.2)
    assert p.must_wait(1.3)
    p.on_message(FRAME_END, 0)  # the mission ended: no wait, and not a timeout
    assert not p.must_wait(1.3) and p.ended == 1 and p.timeouts == 0
    p.on_message(FRAME_ACK, 2)  # a new mission's first ack paces again
    p.frame_sent(3, 1.4)
    assert p.must_wait(1.5)


def _triggers(peer: Peer, until_wall_s: float) -> list[tuple[float, int, float]]:
    """(wall time, seq, frame time [s]) of the CAMERA_TRIGGERs received until ``until_wall_s``."""
    out = []
    while time.monotonic() < until_wall_s:
        for m in peer.drain():
            if m.get_type() == "CAMERA_TRIGGER":
                out.append((time.monotonic(), int(m.seq), m.time_usec / 1e6))
        time.sleep(0.002)
    return out


@pytest.mark.e2e  # a real-time SITL on real sockets, ~10 s
def test_a_slow_ground_station_slows_the_simulation_and_a_silent_one_does_not() -> None:
    settings = load_settings(overrides={"clock.gcs_latency_s": 0.02})
    peer = Peer()
    transport = open_transport(f"udpout://127.0.0.1:{peer.port}")
    app = SitlApp(settings, transports=[transport])
    addr = ("127.0.0.1", transport.local_port)
    runner = threading.Thread(target=app.run, daemon=True)
    runner.start()
    try:
        acked: list[tuple[float, int, float]] = []
        deadline = time.monotonic() + 30.0
        while len(acked) < 6 and time.monotonic() < deadline:
            last = acked[-1][1] if acked else -1
            got = [g for g in _triggers(peer, time.monotonic() + 0.01) if g[1] > last]
            if not got:  # (each trigger comes header_copies times)
                continue
            time.sleep(0.2)  # a ground station taking 0.2 s per frame, 3x the frame period
            wall, seq, t_s = got[-1]
            peer.send(mav.MAVLink_named_value_int_message(0, FRAME_ACK.encode(), seq), addr)
            acked.append((wall, seq, t_s))
        assert len(acked) == 6, acked
        # each new frame waited for the ack of the previous one: 0.2 s wall per frame period
        # (frame times lie on the 10 ms control ticks)
        for (w0, s0, t0), (w1, s1, t1) in itertools.pairwise(acked[1:]):
            assert s1 == s0 + 1 and t1 - t0 == pytest.approx(FRAME_PERIOD_S, abs=0.011)
            assert w1 - w0 >= 0.2
        assert app.pacer is not None and app.pacer.waits >= 4
        silent = {g[1] for g in _triggers(peer, time.monotonic() + 4.0)}  # no more acks
        assert app.pacer.timeouts == 1 and not app.pacer.active
        assert len(silent) >= 10  # real time again after one timeout (15 Hz, 2 s lost)
    finally:
        app.stop()
        runner.join(5.0)
        app.close()
        peer.close()
