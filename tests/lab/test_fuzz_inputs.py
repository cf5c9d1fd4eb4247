"""Property tests of the other inputs: the image reassembler (absurd handshakes - 65535
packets, huge, zero or negative sizes, ill-typed fields - and chunk sequences), the config
loader (random YAML text and mappings) and the flight-log importers (CSV, .tlog, .ulg: random,
truncated and mutated files). Each gives its result or its documented clear error, never
another exception, and the reassembler's buffer stays bounded."""

from __future__ import annotations

import contextlib

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from core.camera.image_protocol import frame_messages, jpeg_encode
from gcs.frames.reassembler import FrameReassembler
from gcs.link.tlog import _STAMP
from lab.reliability.fuzz_targets import (
    FakeImageMessage,
    clear_errors,
    config_file,
    config_mapping,
    log_file,
    reassemble,
)
from tests.support.fuzz_settings import FUZZ
from tests.support.ulog import ulog_bytes

CLEAR = clear_errors()
WEIRD = st.one_of(
    st.integers(-(2**40), 2**40),
    st.sampled_from([0, -1, 65535, 2**32 - 1, 2**64]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.none(),
    st.text(max_size=5),
    st.binary(max_size=300),
)


def _real_frame(seq: int) -> list[object]:
    image = np.random.default_rng(seq).integers(0, 255, (48, 64), dtype=np.uint8)
    return frame_messages(jpeg_encode(image, 80), 64, 48, 80, 1.0 + seq, seq)


REAL = _real_frame(1)
FIELDS = ("time_usec", "seq", "type", "size", "width", "height", "packets", "payload")
FIELDS += ("jpg_quality", "seqnr", "data")
fake = st.builds(
    FakeImageMessage,
    st.sampled_from(["CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE", "ENCAPSULATED_DATA"]),
    st.fixed_dictionaries({k: WEIRD for k in FIELDS}),
)


@FUZZ
@given(st.lists(st.one_of(fake, st.sampled_from(REAL)), max_size=60))
def test_reassembler_survives_absurd_messages_and_stays_bounded(messages: list[object]) -> None:
    reassemble(messages)
    # and a good frame after any of that still arrives
    assert reassemble([*messages, *_real_frame(1000)]) >= 1


def test_a_handshake_claiming_65535_packets_allocates_nothing() -> None:
    r = FrameReassembler(max_size_bytes=64 * 1024)
    r.feed(mav.MAVLink_camera_trigger_message(1_000_000, 1))
    r.feed(mav.MAVLink_data_transmission_handshake_message(0, 65535 * 253, 64, 48, 65535, 253, 80))
    assert r.buffered_bytes == 0 and r.counters.bad_handshake == 1


yaml_text = st.one_of(
    st.text(max_size=200).map(str.encode),
    st.binary(max_size=100),  # not even UTF-8 (found by fuzzing)
    st.recursive(
        st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
        lambda inner: (
            st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3)
        ),
        max_leaves=10,
    ).map(lambda v: repr(v).encode()),
)
SECTIONS = ("vehicle", "camera", "autopilot", "safety", "link", "slam", "clock", "scenario")
config_value = st.recursive(
    WEIRD | st.booleans(),
    lambda inner: (
        st.lists(inner, max_size=3)
        | st.dictionaries(st.sampled_from(["mass_kg", "urls", "name", "x", "rate_hz"]), inner)
    ),
    max_leaves=8,
)


@FUZZ
@given(yaml_text)
def test_config_file_gives_settings_or_a_config_error(content: bytes) -> None:
    with contextlib.suppress(*CLEAR):
        config_file(content)


@FUZZ
@given(st.dictionaries(st.sampled_from(SECTIONS), config_value, max_size=3) | config_value)
def test_config_mapping_gives_settings_or_a_config_error(data: object) -> None:
    with contextlib.suppress(*CLEAR):
        config_mapping(data)


csv_cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", "nan", "x", '"', "1e999", "-0"]),
)
csv_text = st.tuples(
    st.lists(st.sampled_from(["t", "alt", "z_ref", "vz", "junk", ""]), min_size=1, max_size=5),
    st.lists(st.lists(csv_cell, max_size=6), max_size=30),
    st.booleans(),
).map(
    lambda t: ",".join(t[0]) + "\n" + "\n".join(",".join(r) for r in t[1]) + ("\n" if t[2] else "")
)


@FUZZ
@given(csv_text)
def test_csv_log_gives_a_log_or_a_clear_error(text: str) -> None:
    with contextlib.suppress(*CLEAR):
        log_file(text.encode(), ".csv")


def _tlog_bytes() -> bytes:
    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    out = b""
    for k in range(60):
        msg = mav.MAVLink_local_position_ned_message(k * 50, 0, 0, -1.0 - 0.01 * k, 0, 0, -0.1)
        out += _STAMP.pack(1_700_000_000_000_000 + k * 50_000) + bytes(msg.pack(enc))
        enc.seq = (enc.seq + 1) % 256
    return out


def _mutations(base: bytes) -> st.SearchStrategy[bytes]:
    return st.one_of(
        st.binary(max_size=400),
        st.integers(0, len(base)).map(lambda n: base[:n]),
        st.lists(st.tuples(st.integers(0, len(base) - 1), st.integers(1, 255)), max_size=8).map(
            lambda flips: _flip_all(base, flips)
        ),
    )


def _flip_all(base: bytes, flips: list[tuple[int, int]]) -> bytes:
    b = bytearray(base)
    for at, xor in flips:
        b[at] ^= xor
    return bytes(b)


@FUZZ
@given(_mutations(_tlog_bytes()))
def test_tlog_gives_a_log_or_a_clear_error(content: bytes) -> None:
    with contextlib.suppress(*CLEAR):
        log_file(content, ".tlog")


@FUZZ
@given(_mutations(ulog_bytes()))
def test_ulog_gives_a_log_or_a_clear_error(content: bytes) -> None:
    with contextlib.suppress(*CLEAR):
        log_file(content, ".ulg")


def test_intact_logs_still_load() -> None:
    """The seeds of the mutations are good logs (so the properties test real parsing)."""
    log_file(_tlog_bytes(), ".tlog")
    log_file(ulog_bytes(), ".ulg")
