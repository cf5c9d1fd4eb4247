"""Loss-tolerant images by default: the MIT erasure code (core.camera.erasure_code), repeated
triggers and handshakes, a standard receiver still reading the default stream, and no GPL
package in the default install."""

from __future__ import annotations

import itertools
import re
from importlib.metadata import PackageNotFoundError, distribution

import numpy as np
import pytest
from packaging.requirements import Requirement

from core.camera import erasure_code
from core.vehicle_settings import CameraSettings, WorldSettings
from gcs.frames.reassembler import FrameReassembler
from sitl.camera.stream import CameraFeed

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize(("k", "r"), [(1, 1), (41, 21), (128, 64), (200, 56)])
def test_any_k_of_the_blocks_give_back_the_data(k: int, r: int) -> None:
    rng = np.random.default_rng(k)
    data = rng.integers(0, 256, (k, 253), dtype=np.uint8)
    parity = erasure_code.encode(data, r)
    blocks = list(data) + list(parity)
    for _ in range(20):
        keep = rng.choice(k + r, k, replace=False)
        got = erasure_code.recover(k, {int(i): blocks[i] for i in keep})
        np.testing.assert_array_equal(got, data)
    # parity block i does not depend on how many are made
    np.testing.assert_array_equal(erasure_code.encode(data, 1)[0], parity[0])
    with pytest.raises(ValueError, match="cannot rebuild"):
        erasure_code.recover(k, {i: blocks[i] for i in range(k - 1)})


def test_code_size_is_checked() -> None:
    with pytest.raises(ValueError, match="at most 256 blocks"):
        erasure_code.cauchy(200, 57)


@pytest.fixture(scope="module")
def frame():
    """A default-settings frame: 3 trigger + handshake copies, data, parity 0.5."""
    feed = CameraFeed(CameraSettings(), WorldSettings(texture_size_m=3.0), seed=5)
    return feed.capture(2.0, np.array([0.0, 0.0, 0.48]), LEVEL)


def test_default_stream_repeats_its_header_and_carries_parity(frame) -> None:
    kinds = [m.get_type() for m in frame.messages[:6]]
    assert kinds == ["CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE"] * 3
    packets = frame.handshake.packets
    parity = [m for m in frame.messages if m.get_type() == "ENCAPSULATED_DATA"][packets:]
    assert len(parity) == -(-packets // 2)


@pytest.mark.parametrize("lost", list(itertools.product((0, 1), repeat=6)))
def test_any_surviving_trigger_and_handshake_copy_announce_the_frame(frame, lost) -> None:
    header = frame.messages[:6]
    kept = [m for m, gone in zip(header, lost, strict=True) if not gone]
    has_trigger = any(m.get_type() == "CAMERA_TRIGGER" for m in kept)
    has_handshake = any(m.get_type() == "DATA_TRANSMISSION_HANDSHAKE" for m in kept)
    out = FrameReassembler()
    results = [out.feed(m) for m in [*kept, *frame.messages[6:]]]
    delivered = [r for r in results if r is not None]
    if has_trigger and has_handshake:
        assert len(delivered) == 1 and delivered[0].seq == frame.seq
        assert out.counters.dropped_incomplete == 0
    else:
        assert delivered == []
        assert out.counters.dropped_incomplete == (1 if has_handshake else 0)


def _standard_receiver(messages: list) -> bytes | None:
    """The protocol's plain reading: a handshake (re)starts the frame, packets with seqnr
    >= packets are not the image's; the JPEG is packets 0..N-1 joined, cut to size."""
    hs, chunks = None, {}
    for m in messages:
        if m.get_type() == "DATA_TRANSMISSION_HANDSHAKE":
            hs, chunks = m, {}
        elif m.get_type() == "ENCAPSULATED_DATA" and hs is not None and m.seqnr < hs.packets:
            chunks[m.seqnr] = bytes(m.data)
    if hs is None or len(chunks) < hs.packets:
        return None
    return b"".join(chunks[i] for i in range(hs.packets))[: hs.size]


def test_a_standard_receiver_reads_the_default_stream(frame) -> None:
    assert _standard_receiver(frame.messages) == frame.jpeg


def _closure(name: str, seen: dict[str, str]) -> None:
    key = re.sub(r"[-_.]+", "-", name).lower()
    if key in seen:
        return
    dist = distribution(name)
    classifiers = [c for c in dist.metadata.get_all("Classifier") or [] if "License" in c]
    license_text = dist.metadata.get("License-Expression") or dist.metadata.get("License") or ""
    seen[key] = " ".join([license_text[:200], *classifiers])
    for text in dist.requires or []:
        req = Requirement(text)
        if req.marker is None or req.marker.evaluate({"extra": ""}):
            try:
                _closure(req.name, seen)
            except PackageNotFoundError:  # a platform-specific requirement not installed here
                continue


def test_no_gpl_package_in_the_default_install() -> None:
    """pymavlink is LGPL-3 (imported as a library: no copyleft on this project); nothing GPL."""
    seen: dict[str, str] = {}
    _closure("gebridge", seen)
    assert "pymavlink" in seen and "numpy" in seen
    gpl = {
        name: text
        for name, text in seen.items()
        if re.search(r"(?<!L)GPL|General Public License", text.replace("Lesser General", ""))
    }
    assert gpl == {}, gpl
