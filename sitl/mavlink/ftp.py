"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) as a firmware with no files answers it, so that clients
(MAVProxy, QGroundControl) that try MAVFTP first, e.g. for ``@PARAM/param.pck``, fall back to
the parameter protocol at once instead of waiting for their FTP timeout.

The header is the one ArduPilot (``libraries/GCS_MAVLink/GCS_FTP.cpp``) and PX4
(``src/modules/mavlink/mavlink_ftp.h``) share: seq (u16), session, opcode, size, req_opcode,
burst_complete, padding, offset (u32), then data. Session commands (None, TerminateSession,
ResetSessions) are ACKed as both do; every other known command gets a NAK FileNotFound (what
both send for a missing path: ENOENT becomes FileNotFound), an unknown one NAK UnknownCommand
(PX4's answer; ArduPilot's is Fail).
"""

from __future__ import annotations

import struct
from typing import Any

from pymavlink.dialects.v20 import common as mav

HEADER = struct.Struct("<HBBBBBBI")
PAYLOAD_BYTES = 251
ACK, NAK = 128, 129
SESSION_COMMANDS = frozenset({0, 1, 2})  # None, TerminateSession, ResetSessions
LAST_COMMAND = 16  # ListDirectoryWithTime
ERR_UNKNOWN_COMMAND, ERR_FILE_NOT_FOUND = 7, 10


def ftp_reply(request: Any) -> Any | None:
    """The FILE_TRANSFER_PROTOCOL answer to ``request`` (None for a malformed one)."""
    payload = bytes(request.payload)
    if len(payload) < HEADER.size:
        return None
    seq, session, opcode, _, _, _, _, offset = HEADER.unpack_from(payload)
    if opcode in SESSION_COMMANDS:
        code, data = ACK, b""
    else:
        why = ERR_FILE_NOT_FOUND if opcode <= LAST_COMMAND else ERR_UNKNOWN_COMMAND
        code, data = NAK, bytes([why])
    header = HEADER.pack((seq + 1) % 65536, session, code, len(data), opcode, 0, 0, offset)
    body = (header + data).ljust(PAYLOAD_BYTES, b"\0")
    hdr = request.get_header()
    return mav.MAVLink_file_transfer_protocol_message(0, hdr.srcSystem, hdr.srcComponent, body)
