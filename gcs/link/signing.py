"""Optional MAVLink 2 message signing (a shared 32-byte secret key).

When enabled, every outgoing packet is signed and every incoming packet must carry a valid
signature from the same key (with a timestamp that never goes back per stream); unsigned and
wrongly signed packets are rejected by the parser and counted by the link as ``bad_signature``.
"""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

KEY_LEN_BYTES = 32
_EPOCH_2015_S = 1420070400  # signing timestamps count 10 us ticks since 2015-01-01 UTC


class SigningKeyError(ValueError):
    """A signing key that is not 32 bytes (64 hex digits)."""


def parse_key(key_hex: str) -> bytes:
    """The 32-byte key from its 64 hex digits; raise :class:`SigningKeyError` otherwise."""
    try:
        key = bytes.fromhex(key_hex)
    except ValueError:
        raise SigningKeyError("link.signing_key_hex must be hexadecimal digits") from None
    if len(key) != KEY_LEN_BYTES:
        raise SigningKeyError(
            f"link.signing_key_hex must be {2 * KEY_LEN_BYTES} hex digits "
            f"({KEY_LEN_BYTES} bytes), got {len(key)} bytes"
        )
    return key


def enable_signing(mav: mavlink.MAVLink, key: bytes, link_id: int = 0) -> None:
    """Sign outgoing packets with ``key`` and reject unsigned or wrongly signed incoming ones."""
    if len(key) != KEY_LEN_BYTES:
        raise SigningKeyError(f"signing key must be {KEY_LEN_BYTES} bytes, got {len(key)}")
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.allow_unsigned_callback = None  # no exception: unsigned packets are rejected
    mav.signing.link_id = link_id
    mav.signing.timestamp = int((max(time.time(), _EPOCH_2015_S) - _EPOCH_2015_S) * 100_000)
