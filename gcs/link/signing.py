"""Optional MAVLink 2 message signing (a shared 32-byte secret key) on the GCS link.

When enabled, every outgoing packet is signed and every incoming packet must carry a valid
signature from the same key (with a timestamp that never goes back per stream); unsigned and
wrongly signed packets are rejected by the parser and counted by the link as ``bad_signature``.
The implementation is :mod:`core.mavlink.signing`, shared by both ends.
"""

from __future__ import annotations

from core.mavlink.signing import KEY_LEN_BYTES, SigningKeyError, enable_signing
from core.mavlink.signing import parse_key as _parse_key

__all__ = ["KEY_LEN_BYTES", "SigningKeyError", "enable_signing", "parse_key"]


def parse_key(key_hex: str) -> bytes:
    """The 32-byte key from its 64 hex digits; raise :class:`SigningKeyError` otherwise."""
    return _parse_key(key_hex, "link.signing_key_hex")
