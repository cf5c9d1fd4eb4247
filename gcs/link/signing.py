"""Optional MAVLink 2 message signing (a shared 32-byte secret key) on the GCS link.

When enabled, every outgoing packet is signed and every incoming packet must carry a valid
signature from the same key (with a timestamp that never goes back per stream); unsigned and
wrongly signed packets are rejected by the parser and counted by the link as ``bad_signature``.
The implementation is :mod:`core.mavlink.signing`, shared by both ends. The key comes from
``link.signing_key_file`` (or ``link.signing_key_hex``); its bytes are never logged, and
messages that carry it (SETUP_SIGNING) are never written to the .tlog.
"""

from __future__ import annotations

from pathlib import Path

from core.mavlink.signing import KEY_LEN_BYTES, SigningKeyError, enable_signing
from core.mavlink.signing import parse_key as _parse_key
from core.settings import LinkSettings

__all__ = ["KEY_LEN_BYTES", "SigningKeyError", "enable_signing", "link_signing_key", "parse_key"]


def parse_key(key_hex: str) -> bytes:
    """The 32-byte key from its 64 hex digits; raise :class:`SigningKeyError` otherwise."""
    return _parse_key(key_hex, "link.signing_key_hex")


def link_signing_key(settings: LinkSettings) -> bytes | None:
    """The link's signing key (None: unsigned), read from ``signing_key_file`` (64 hex digits,
    whitespace ignored) or ``signing_key_hex``; SigningKeyError naming the file, never its
    content."""
    if settings.signing_key_hex is not None:
        return parse_key(settings.signing_key_hex)
    if settings.signing_key_file is None:
        return None
    path = Path(settings.signing_key_file).expanduser()
    option = f"link.signing_key_file {str(path)!r}"
    try:
        text = path.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as err:
        raise SigningKeyError(f"{option}: cannot read it ({type(err).__name__})") from None
    return _parse_key("".join(text.split()), option)
