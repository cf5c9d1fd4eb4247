"""The chaos proxy: option parsing, seeded fates, real UDP forwarding on loopback, bounds, and
camera faults on real SITL camera frames."""

from __future__ import annotations

import asyncio
import socket

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import packet_message_id as message_id
from core.vehicle_settings import CameraSettings, WorldSettings
from gcs.app.frame_pump import FramePump
from gcs.frames.frame import Frame
from gcs.frames.reassembler import FrameReassembler
from lab.chaos.camera import CameraFaults, CameraFaultSpec, split_messages
from lab.chaos.impair import Impairment
from lab.chaos.proxy import TO_GCS, TO_VEHICLE, ChaosProxy
from lab.chaos.spec import (
    ChaosSpec,
    ChaosSpecError,
    Window,
    parse_address,
    parse_delay,
    parse_window,
)
from sitl.camera.stream import CameraFeed


def test_options_parse_with_units_and_reject_bad_values():
    assert parse_delay("20ms±10") == pytest.approx((0.02, 0.01))
    assert parse_delay("20ms+-5ms") == pytest.approx((0.02, 0.005))
    assert parse_delay("0.2") == (0.2, 0.0)
    w = parse_window("2s@30s")
    assert (w.start_s, w.duration_s) == (30.0, 2.0) and w.contains(31.9) and not w.contains(32.0)
    assert parse_window("500ms@1.5").duration_s == pytest.approx(0.5)
    assert parse_address("udp://127.0.0.1:14540", "listen") == ("127.0.0.1", 14540)
    for bad, call in (
        ("20 parsecs", parse_delay),
        ("2s", parse_window),
        ("x@3s", parse_window),
    ):
        with pytest.raises(ChaosSpecError):
            call(bad)
    with pytest.raises(ChaosSpecError, match="listen"):
        parse_address("localhost", "listen")
    with pytest.raises(ChaosSpecError, match="drop"):
        ChaosSpec(drop=1.5)
    with pytest.raises(ChaosSpecError, match="duration"):
        Window(1.0, 0.0)


def _fates(spec: ChaosSpec, seed: int, n: int = 4000) -> list[list[tuple[float, bytes]]]:
    imp = Impairment(spec, np.random.default_rng(seed))
    datagrams = [bytes([i % 256]) * 40 for i in range(n)]
    return [
        [(d.due_s - 0.001 * i, d.data) for d in imp.decide(x, 0.001 * i)]
        for i, x in enumerate(datagrams)
    ]


def test_fates_are_deterministic_for_a_seed_and_rates_match():
    spec = ChaosSpec(drop=0.2, dup=0.05, reorder=0.05, delay_s=0.02, jitter_s=0.01, corrupt=0.01)
    a, b, c = _fates(spec, 7), _fates(spec, 7), _fates(spec, 8)
    assert a == b and a != c
    n = len(a)
    lost = sum(not f for f in a)
    dup = sum(len(f) == 2 for f in a)
    # binomial counts within 4 standard deviations of their expectation
    assert abs(lost - 0.2 * n) < 4 * np.sqrt(n * 0.2 * 0.8)
    assert abs(dup - 0.05 * 0.8 * n) < 4 * np.sqrt(n * 0.04 * 0.96)
    delays = [f[0][0] for f in a if f]
    assert min(delays) >= 0.0 and max(delays) <= 0.02 + 0.01 + spec.reorder_s + 1e-9


def test_jitter_keeps_order_unless_reordered_and_blackouts_drop_everything():
    spec = ChaosSpec(delay_s=0.05, jitter_s=0.04, blackouts=(Window(1.0, 0.5),))
    imp = Impairment(spec, np.random.default_rng(1))
    due = []
    for i in range(2000):
        t = 0.001 * i
        out = imp.decide(b"x", t)
        if 1.0 <= t < 1.5:
            assert out == []
        else:
            due.append(out[0].due_s)
    assert np.all(np.diff(due) >= 0.0)  # FIFO: jitter never reorders
    assert imp.stats.blackout_dropped == 500


def test_bursts_lose_runs_of_datagrams_fixed_in_time():
    spec = ChaosSpec(burst_rate_hz=0.5, burst_s=0.2)
    imp = Impairment(spec, np.random.default_rng(3))
    t = np.arange(0.0, 2000.0, 0.01)
    lost = np.array([not imp.decide(b"x", ti) for ti in t])
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0])))[::2]
    assert lost.mean() == pytest.approx(0.2 / (0.2 + 1.0 / 0.5), rel=0.15)  # renewal process
    assert runs.mean() * 0.01 == pytest.approx(0.2, rel=0.15)
    other = Impairment(spec, np.random.default_rng(3))  # same seed, every other datagram
    assert [not other.decide(b"x", ti) for ti in t[::2]] == list(lost[::2])


def _heartbeat(seq: int, sysid: int = 1) -> bytes:
    enc = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
    enc.seq = seq % 256
    return bytes(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 0, 3).pack(enc))


def test_exempt_ids_pass_unimpaired_except_in_blackouts():
    spec = ChaosSpec(
        drop=1.0, exempt_ids=frozenset({mav.MAVLINK_MSG_ID_HEARTBEAT}), blackouts=(Window(5, 1),)
    )
    imp = Impairment(spec, np.random.default_rng(0))
    assert message_id(_heartbeat(0)) == 0 and message_id(b"\x00garbage") is None
    assert imp.decide(_heartbeat(0), 0.0) and not imp.decide(b"other", 0.0)
    assert not imp.decide(_heartbeat(1), 5.5)


def _udp(bind: tuple[str, int] = ("127.0.0.1", 0)) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(bind)
    s.setblocking(False)
    return s


async def _recv_all(sock: socket.socket, quiet_s: float = 0.3) -> list[tuple[bytes, tuple]]:
    loop = asyncio.get_running_loop()
    out = []
    while True:
        try:
            out.append(await asyncio.wait_for(loop.sock_recvfrom(sock, 65536), quiet_s))
        except TimeoutError:
            return out


def test_proxy_forwards_both_ways_over_loopback_with_seeded_loss():
    async def main() -> tuple[list[bytes], list[bytes], dict[str, dict[str, int]]]:
        gcs = _udp()
        proxy = await ChaosProxy.start(
            ChaosSpec(drop=0.3), 5, ("127.0.0.1", 0), gcs.getsockname()[:2]
        )
        vehicle = _udp()
        loop = asyncio.get_running_loop()
        sent = [_heartbeat(i) for i in range(300)]
        for d in sent:
            await loop.sock_sendto(vehicle, d, proxy.listen_address)
            await asyncio.sleep(0.0005)
        got_gcs = await _recv_all(gcs)
        await loop.sock_sendto(gcs, b"reply", got_gcs[0][1])  # a GCS answers where it heard
        replies = await _recv_all(vehicle)
        stats = {d: proxy.stats[d].as_dict() for d in (TO_GCS, TO_VEHICLE)}
        await proxy.close()
        gcs.close()
        vehicle.close()
        return [d for d, _ in got_gcs], [d for d, _ in replies], stats

    got, replies, stats = asyncio.run(main())
    down = stats[TO_GCS]
    assert down["received"] == 300 and down["delivered"] == len(got)
    assert down["dropped"] == 300 - len(got) and 50 < down["dropped"] < 130
    assert set(got) <= {_heartbeat(i) for i in range(300)}
    assert replies in ([b"reply"], [])  # 30 % loss applies to the reply too
    assert stats[TO_VEHICLE]["received"] == 1


def test_proxy_is_bounded_and_discards_pending_on_close():
    async def main() -> tuple[dict[str, int], dict[str, int]]:
        gcs = _udp()
        spec = ChaosSpec(delay_s=10.0, max_in_flight=50)
        proxy = await ChaosProxy.start(spec, 0, ("127.0.0.1", 0), gcs.getsockname()[:2])
        vehicle = _udp()
        loop = asyncio.get_running_loop()
        for i in range(200):
            await loop.sock_sendto(vehicle, _heartbeat(i), proxy.listen_address)
        await asyncio.sleep(0.2)
        waiting = proxy.in_flight()
        stats = proxy.stats[TO_GCS].as_dict()
        await proxy.close()
        gcs.close()
        vehicle.close()
        return waiting, stats | {"after_close": sum(proxy.in_flight().values())}

    waiting, stats = asyncio.run(main())
    assert waiting[TO_GCS] == 50 and stats["overflow"] == 150 and stats["delivered"] == 0
    assert stats["after_close"] == 0


class _Receiver(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        self.got: list[bytes] = []

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.got.append(data)


def test_delayed_jittered_camera_frames_arrive_whole_and_in_order(camera_datagrams):
    """Found by the chaos matrix: delays turned into wall times per datagram reordered equal
    delivery times by float rounding, which lost every frame."""

    async def main() -> list[bytes]:
        loop = asyncio.get_running_loop()
        transport, receiver = await loop.create_datagram_endpoint(
            _Receiver, local_addr=("127.0.0.1", 0)
        )
        spec = ChaosSpec(delay_s=0.05, jitter_s=0.02, time_scale=2.0)
        proxy = await ChaosProxy.start(
            spec, 1, ("127.0.0.1", 0), transport.get_extra_info("sockname")[:2]
        )
        vehicle = _udp()
        for d in camera_datagrams:
            await loop.sock_sendto(vehicle, d, proxy.listen_address)
            await asyncio.sleep(0.0005)
        await asyncio.sleep(0.3)
        await proxy.close()
        transport.close()
        vehicle.close()
        return receiver.got

    got = asyncio.run(main())
    assert got == camera_datagrams and len(_reassemble(got)) == 12


def _camera_datagrams(n_frames: int) -> list[bytes]:
    """The datagrams a SITL sends for ``n_frames`` real rendered camera frames (moving)."""
    feed = CameraFeed(CameraSettings(), WorldSettings(), seed=2)
    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    out = []
    for i in range(n_frames):
        frame = feed.capture(i / 15.0, np.array([0.02 * i, 0.0, 1.0]), np.array([1.0, 0, 0, 0]))
        for msg in frame.messages:
            out.append(bytes(msg.pack(enc)))
            enc.seq = (enc.seq + 1) % 256
    return out


def _reassemble(datagrams: list[bytes]) -> list[Frame]:
    parser = mav.MAVLink(None)
    re = FrameReassembler()
    frames = []
    for d in datagrams:
        for msg in parser.parse_buffer(d) or []:
            frame = re.feed(msg)
            if frame is not None:
                frames.append(frame)
    return frames


@pytest.fixture(scope="module")
def camera_datagrams() -> list[bytes]:
    return _camera_datagrams(12)


def _through(spec: CameraFaultSpec, datagrams: list[bytes]) -> tuple[list[Frame], CameraFaults]:
    faults = CameraFaults(spec, np.random.default_rng(0))
    out = []
    frame_i, previous = -1, None
    for d in datagrams:
        if message_id(d) == 112 and previous not in (112, 130):  # not a trigger copy
            frame_i += 1
        previous = message_id(d)
        out.extend(faults(d, float(frame_i)))  # frame i at proxy time i s
    return _reassemble(out), faults


def test_camera_faults_freeze_black_and_stop_real_frames(camera_datagrams):
    clean = _reassemble(camera_datagrams)
    assert len(clean) == 12
    frozen, f = _through(CameraFaultSpec(freeze=(Window(3.0, 4.0),)), camera_datagrams)
    assert len(frozen) == 12 and f.stats.frozen == 4
    for i in range(3, 7):  # frames 3..6 repeat frame 2's image with their own timestamps
        assert np.array_equal(frozen[i].image, clean[2].image)
        assert frozen[i].t_s == clean[i].t_s
    assert not np.array_equal(frozen[7].image, clean[2].image)
    black, f = _through(CameraFaultSpec(black=(Window(5.0, 2.0),)), camera_datagrams)
    assert [int(x.image.max()) == 0 for x in black].count(True) == 2 and f.stats.blackened == 2
    assert black[5].image.shape == clean[5].image.shape
    stopped, f = _through(CameraFaultSpec(stop=(Window(8.0, 100.0),)), camera_datagrams)
    assert len(stopped) == 8 and f.stats.stopped == 4
    lossy, f = _through(CameraFaultSpec(chunk_loss=0.05), camera_datagrams)
    assert f.stats.chunks_dropped > 0 and len(lossy) == 12  # the default parity rebuilds them
    lossy, f = _through(CameraFaultSpec(chunk_loss=0.6), camera_datagrams)
    assert len(lossy) < 12  # more lost than the parity 0.5 (1/3 of the chunks) covers


def test_duplicated_chunks_keep_the_frame_but_reordered_ones_lose_it(camera_datagrams):
    """Found by the chaos matrix: 5 % duplicates lost ~99 % of the ~40-chunk frames."""
    dup = [d for d in camera_datagrams for d in ([d, d] if message_id(d) == 131 else [d])]
    assert len(_reassemble(dup)) == 12
    swapped = list(camera_datagrams)
    first = next(i for i, d in enumerate(swapped) if message_id(d) == 131)
    swapped[first], swapped[first + 1] = swapped[first + 1], swapped[first]
    assert len(_reassemble(swapped)) == 11  # in order, by design: no splicing of frames


def test_split_messages_refuses_garbage_and_truncation():
    hb = _heartbeat(0)
    assert [m for m, _ in split_messages(hb + hb)] == [0, 0]
    assert split_messages(hb[:-1]) is None and split_messages(b"\x01\x02") is None


def test_frame_pump_does_not_deliver_a_frozen_camera():
    pump = FramePump()
    image = np.random.default_rng(0).integers(0, 255, (24, 32), dtype=np.uint8)
    for i in range(5):
        pump._deliver(Frame(t_s=0.1 * i, seq=i, image=image.copy()), 0.1 * i)
    assert pump.received == 5 and pump.frozen == 4 and pump.frozen_run == 4
    assert pump.latest.qsize() == 1 and pump.latest.get_nowait().frame.seq == 0
    pump._deliver(Frame(t_s=1.0, seq=9, image=image + 1), 1.0)
    assert pump.frozen_run == 0 and pump.latest.get_nowait().frame.seq == 9


def test_black_out_now_drops_both_ways_for_its_duration():
    async def main() -> tuple[int, int, dict[str, int]]:
        gcs = _udp()
        proxy = await ChaosProxy.start(ChaosSpec(), 0, ("127.0.0.1", 0), gcs.getsockname()[:2])
        vehicle = _udp()
        loop = asyncio.get_running_loop()
        await loop.sock_sendto(vehicle, _heartbeat(0), proxy.listen_address)
        before = len(await _recv_all(gcs, 0.1))
        window = proxy.black_out(0.3)
        for i in range(5):
            await loop.sock_sendto(vehicle, _heartbeat(i + 1), proxy.listen_address)
        during = len(await _recv_all(gcs, 0.1))
        await asyncio.sleep(max(0.0, window.end_s - proxy.now_s()) + 0.05)
        await loop.sock_sendto(vehicle, _heartbeat(9), proxy.listen_address)
        after = len(await _recv_all(gcs, 0.1))
        stats = proxy.stats[TO_GCS].as_dict()
        await proxy.close()
        gcs.close()
        vehicle.close()
        return before + 10 * after, during, stats

    passed, during, stats = asyncio.run(main())
    assert passed == 11 and during == 0 and stats["blackout_dropped"] == 5
