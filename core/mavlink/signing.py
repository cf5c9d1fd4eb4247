"""MAVLink 2 message signing (a shared 32-byte secret key), for the vehicle and the GCS.

Signing on: every outgoing packet is signed, and an incoming packet is accepted only with a
valid signature of the same key; unsigned and wrongly signed packets become BAD_DATA whose
reason names the signature (:func:`is_signature_reject`). The signature is checked before the
timestamp is remembered, so a forged packet with a far-future timestamp cannot lock the real
sender out (pymavlink 2.4.50 records the timestamp of any signed packet, valid or not).
"""

from __future__ import annotations

import hashlib
import time
from typing import Any

KEY_LEN_BYTES = 32
EPOCH_2015_S = 1420070400  # signing timestamps count 10 us ticks since 2015-01-01 UTC
NEW_STREAM_SLACK_TICKS = 6000 * 1000  # a new stream may be one minute behind (pymavlink's rule)


class SigningKeyError(ValueError):
    """A signing key that is not 32 bytes (64 hex digits)."""


def parse_key(key_hex: str, option: str = "signing_key_hex") -> bytes:
    """The 32-byte key from its 64 hex digits; raise :class:`SigningKeyError` naming ``option``."""
    try:
        key = bytes.fromhex(key_hex)
    except ValueError:
        raise SigningKeyError(f"{option} must be hexadecimal digits") from None
    if len(key) != KEY_LEN_BYTES:
        raise SigningKeyError(
            f"{option} must be {2 * KEY_LEN_BYTES} hex digits ({KEY_LEN_BYTES} bytes), "
            f"got {len(key)} bytes"
        )
    return key


def now_ticks() -> int:
    """The current signing timestamp (10 us ticks since 2015-01-01 UTC)."""
    return int((max(time.time(), EPOCH_2015_S) - EPOCH_2015_S) * 100_000)


def enable_signing(mav: Any, key: bytes, link_id: int = 0, sign_outgoing: bool = True) -> None:
    """Sign what ``mav`` packs (if ``sign_outgoing``) and reject unsigned or wrongly signed
    packets it parses."""
    if len(key) != KEY_LEN_BYTES:
        raise SigningKeyError(f"signing key must be {KEY_LEN_BYTES} bytes, got {len(key)}")
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = sign_outgoing
    mav.signing.allow_unsigned_callback = None  # no exception: unsigned packets are rejected
    mav.signing.link_id = link_id
    mav.signing.timestamp = now_ticks()
    mav.check_signature = lambda msgbuf, sys_id, comp_id: check_signature(
        mav.signing, msgbuf, sys_id, comp_id
    )


def check_signature(signing: Any, msgbuf: bytes | bytearray, sys_id: int, comp_id: int) -> bool:
    """pymavlink's check (per-stream timestamps that only go forward, a new stream at most a
    minute behind), with the signature verified first."""
    h = hashlib.sha256()
    h.update(signing.secret_key)
    h.update(msgbuf[:-6])
    if h.digest()[:6] != bytes(msgbuf[-6:]):
        return False
    timestamp = int.from_bytes(msgbuf[-12:-6], "little")
    stream = (msgbuf[-13], sys_id, comp_id)
    last = signing.stream_timestamps.get(stream)
    if last is not None and timestamp <= last:
        return False  # a replay
    if last is None and timestamp + NEW_STREAM_SLACK_TICKS < signing.timestamp:
        return False
    signing.stream_timestamps[stream] = timestamp
    signing.timestamp = max(signing.timestamp, timestamp)
    return True


def is_signature_reject(bad_data: Any) -> bool:
    """True for the BAD_DATA pymavlink makes of an unsigned or wrongly signed packet."""
    return "signature" in str(getattr(bad_data, "reason", ""))
