"""MAVLink 2 signing with the vehicle, set up at connect (pymavlink backend).

With a key (``link.signing_key_file``): the link is opened unsigned and the target's first
HEARTBEAT waited for; with ``link.signing_setup`` the vehicle is then given the key
(SETUP_SIGNING with the current signing timestamp, sent only disarmed and never recorded);
then the link signs everything it sends and accepts only packets signed with the key, and the
target's next HEARTBEAT must arrive so signed, else :class:`SigningRefused` says what its
packets were (signed with another key, or unsigned) and why.

ArduPilot (``libraries/GCS_MAVLink/GCS_Signing.cpp``): ``handle_setup_signing`` refuses when
armed ("Won't setup signing when armed"), stores key and timestamp and activates the key on
every channel at once; its ``accept_unsigned_callback`` accepts unsigned packets on channel 0
(SERIAL0: USB on a flight controller, tcp:5760 in SITL) and RADIO_STATUS everywhere, so an
unsigned client on any other channel is ignored (its packets never reach the command
handler, no COMMAND_ACK).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.mavlink.signing import now_ticks
from gcs.link.connection import LinkError, MavlinkConnection, NoHeartbeatError


class SigningRefused(LinkError):
    """The vehicle does not sign with the link's key (or cannot be given it now)."""


def _armed(conn: MavlinkConnection) -> bool:
    hb = conn.bus.latest("HEARTBEAT")
    return hb is not None and bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


async def establish_signing(
    conn: MavlinkConnection, key: bytes, setup: bool, timeout_s: float, source: str
) -> None:
    """Sign the link with ``key`` (named ``source`` in messages, never shown); with ``setup``
    give it to the vehicle first. Raise :class:`SigningRefused` unless the vehicle's next
    HEARTBEAT is signed with it within ``timeout_s``."""
    if setup:
        if _armed(conn):
            raise SigningRefused(
                f"{conn.url}: the vehicle is armed; a signing key is given only disarmed "
                '(ArduPilot: "Won\'t setup signing when armed"): land, disarm, connect again'
            )
        msg = mavlink.MAVLink_setup_signing_message(
            conn.target_system, conn.target_component, key, now_ticks()
        )
        conn.send(msg, record=False)  # it carries the key: never into the .tlog
    conn.start_signing(key)
    try:
        await conn.wait_heartbeat(timeout_s)
    except NoHeartbeatError as err:
        given = (
            "it did not take the key given with SETUP_SIGNING (a vehicle that already signs "
            "takes a new key only signed with its current one, or on its USB port)"
            if setup
            else "set the vehicle's key with link.signing_setup: true over a trusted link"
        )
        raise SigningRefused(
            f"MAVLink signing refused: the vehicle does not sign with the key of {source}; "
            f"{given}. After signing started: {err}"
        ) from None
