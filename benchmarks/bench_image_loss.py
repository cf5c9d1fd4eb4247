"""Camera frames delivered complete through a lossy link: the plain stream, and with parity
chunks and repeated triggers / handshakes (the default settings: parity 0.5, 3 copies).

Real rendered SITL frames (config.yaml camera and floor, a slow pass at 0.48 m) are sent as
one UDP datagram per MAVLink message through the project's chaos proxy (``lab.chaos``, random
loss per datagram, seeded) to a real GCS connection (udpin) and reassembled. For each loss
rate and stream: frames delivered complete and pixel-identical to the sent JPEG, out of the
frames of which at least one CAMERA_TRIGGER and one handshake copy arrived (parity cannot
save the others), and the bytes sent relative to the plain stream.

Run: python benchmarks/bench_image_loss.py [--frames 200] [--seed 1]
"""

from __future__ import annotations

import argparse
import asyncio
import socket
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from core.settings import load_settings
from gcs.frames.reassembler import FrameReassembler
from gcs.link.connection import MavlinkConnection
from lab.chaos.proxy import TO_GCS, ChaosProxy
from lab.chaos.spec import ChaosSpec
from sitl.camera.stream import CameraFeed

LOSSES = (0.0, 0.05, 0.20)
STREAMS = {  # label -> (camera.fec_parity_fraction, camera.header_copies)
    "plain": (0.0, 1),
    "parity 0.2": (0.2, 1),
    "parity 0.5": (0.5, 1),
    "default: parity 0.5, 3 headers": (0.5, 3),
}
HEIGHT_M = 0.48
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
IDS = {"target_system": 1, "target_component": 1, "own_system": 255, "own_component": 190}
IMAGE_TYPES = ("CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE", "ENCAPSULATED_DATA")


@dataclass(frozen=True, slots=True)
class Stream:
    """The datagrams of ``n`` frames and what a receiver should decode from them."""

    datagrams: list[bytes]
    images: dict[int, np.ndarray]  # frame seq -> decoded sent JPEG
    data_chunks: int


def render_stream(n_frames: int, fraction: float, copies: int, seed: int) -> Stream:
    """The SITL camera's messages for ``n_frames`` frames, packed as the vehicle sends them."""
    s = load_settings(
        overrides={"camera.fec_parity_fraction": fraction, "camera.header_copies": copies}
    )
    feed = CameraFeed(s.camera, s.world, seed)
    packer = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    datagrams, images, data_chunks = [], {}, 0
    for k in range(n_frames):
        cap = feed.capture(k / s.camera.rate_hz, np.array([0.01 * k, 0.0, HEIGHT_M]), LEVEL)
        data_chunks += cap.handshake.packets
        images[cap.seq] = cv2.imdecode(np.frombuffer(cap.jpeg, np.uint8), cv2.IMREAD_UNCHANGED)
        for m in cap.messages:
            datagrams.append(bytes(m.pack(packer)))
            packer.seq = (packer.seq + 1) % 256
    return Stream(datagrams, images, data_chunks)


@dataclass(slots=True)
class Outcome:
    """Frames of one run: announced = a trigger and a handshake copy arrived (the most any
    parity can deliver); good = delivered and pixel-identical to the sent JPEG; wrong =
    delivered but not."""

    announced: set[int] = field(default_factory=set)
    good: int = 0
    wrong: int = 0


async def through_proxy(stream: Stream, loss: float, seed: int) -> Outcome:
    """Send ``stream`` through a chaos proxy dropping ``loss`` of the datagrams."""
    conn = await MavlinkConnection.open("udpin://127.0.0.1:0", heartbeat=False, **IDS)
    out, result = FrameReassembler(), Outcome()
    header: dict[str, object] = {}  # what arrived of the current frame's trigger / handshake

    def on_image(msg: object) -> None:
        kind = msg.get_type()  # type: ignore[attr-defined]
        if kind == "ENCAPSULATED_DATA":
            header.clear()
        else:
            header[kind] = msg.seq if kind == "CAMERA_TRIGGER" else True  # type: ignore[attr-defined]
            if len(header) == 2:
                result.announced.add(header["CAMERA_TRIGGER"])  # type: ignore[arg-type]
        frame = out.feed(msg)
        if frame is not None:
            if np.array_equal(frame.image, stream.images[frame.seq]):
                result.good += 1
            else:
                result.wrong += 1

    for kind in IMAGE_TYPES:
        conn.bus.add_listener(kind, on_image)
    gcs = conn.transport.local_address  # type: ignore[attr-defined]
    proxy = await ChaosProxy.start(ChaosSpec(drop=loss), seed, ("127.0.0.1", 0), gcs)
    loop = asyncio.get_running_loop()
    seen = proxy.stats[TO_GCS]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle:
        vehicle.setblocking(False)
        for i, d in enumerate(stream.datagrams, 1):
            await loop.sock_sendto(vehicle, d, proxy.listen_address)
            if i % 32 == 0 or i == len(stream.datagrams):
                await _until(
                    lambda i=i: seen.received == i and conn.stats.accepted == seen.delivered
                )
    await proxy.close()
    await conn.close()
    assert seen.received == len(stream.datagrams), "loopback itself lost datagrams"
    assert conn.stats.accepted == seen.delivered, "loopback itself lost datagrams"
    return result


async def _until(done: Callable[[], bool], timeout_s: float = 2.0) -> None:
    """Wait until ``done()`` (the proxy and the GCS read all sent so far): a paced sender,
    so that no kernel socket buffer overflows; the loss measured is the proxy's alone."""
    for _ in range(int(timeout_s / 0.001)):
        if done():
            return
        await asyncio.sleep(0.001)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    n = args.frames
    streams = {label: render_stream(n, f, c, args.seed) for label, (f, c) in STREAMS.items()}
    plain_bytes = sum(map(len, streams["plain"].datagrams))
    chunks = streams["plain"].data_chunks / n
    print(f"{n} frames, {chunks:.1f} data chunks per frame on average, seed {args.seed}")
    print("cells: frames delivered complete and identical (of those of which a trigger and a")
    print("handshake copy arrived, the most parity can deliver)")
    print()
    print("| loss | " + " | ".join(STREAMS) + " |")
    print("|---|" + "---|" * len(STREAMS))
    for loss in LOSSES:
        cells = []
        for label in STREAMS:
            r = asyncio.run(through_proxy(streams[label], loss, args.seed))
            cells.append(f"{r.good}/{n} = {100 * r.good / n:.0f} % (of {len(r.announced)})")
            if r.wrong:
                cells[-1] += f", {r.wrong} WRONG"
        print(f"| {100 * loss:.0f} % | " + " | ".join(cells) + " |")
    print()
    for label in list(STREAMS)[1:]:
        extra = sum(map(len, streams[label].datagrams)) / plain_bytes - 1
        print(f"{label}: {100 * extra:.1f} % more bytes on the wire than the plain stream")


if __name__ == "__main__":
    main()
