"""MAVLink 2 signing on the SITL's endpoint (real UDP, lock-step vehicle): with a key, only
commands signed with it are obeyed (unsigned, wrongly signed and replayed ones are dropped and
counted), everything it sends is signed, and a forged far-future timestamp cannot lock the
ground station out. Commands for another system are never obeyed, signed or not."""

from __future__ import annotations

from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mav

from core.mavlink.signing import enable_signing
from core.settings import ConfigError, load_settings
from tests.support.sitl_rig import LockstepRig, Peer

KEY_HEX = "5e" * 32
KEY = bytes.fromhex(KEY_HEX)
ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM


@pytest.fixture
def rig() -> Any:
    r = LockstepRig(overrides={"autopilot.signing_key_hex": KEY_HEX})
    enable_signing(r.gcs.mav, KEY)  # the rig's ground station signs ...
    enable_signing(r.gcs._parser, KEY, sign_outgoing=False)  # ... and checks what it gets
    yield r
    r.close()


def _arm_frame(peer: Peer, arm: bool = True, target: int = 1) -> bytes:
    return peer.frame(mav.MAVLink_command_long_message(target, 1, ARM, 0, float(arm), *[0.0] * 6))


def _acks(rig: LockstepRig, sim_s: float = 0.3) -> list[Any]:
    return [m for m in rig.run(sim_s) if m.get_type() == "COMMAND_ACK" and m.command == ARM]


def test_signed_commands_are_obeyed_and_everything_sent_is_signed(rig: LockstepRig) -> None:
    raw = []
    rig.gcs.send_raw(_arm_frame(rig.gcs), rig.addr)
    rig.app.run_for(0.2)
    while True:
        try:
            raw.append(rig.gcs.sock.recv(65536))
        except BlockingIOError:
            break
    assert rig.app.vehicle.armed
    assert raw and all(d[2] & mav.MAVLINK_IFLAG_SIGNED for d in raw)
    assert rig.gcs._parser.signing.goodsig_count == 0  # drained raw, not parsed: parse now
    for d in raw:
        rig.gcs._parser.parse_buffer(d)
    assert rig.gcs._parser.signing.goodsig_count == len(raw)
    assert rig.gcs._parser.signing.badsig_count == 0


@pytest.mark.parametrize("key", [None, b"\x07" * 32], ids=["unsigned", "wrong key"])
def test_unsigned_or_wrongly_signed_commands_are_rejected(rig: LockstepRig, key: Any) -> None:
    intruder = Peer(sysid=255, compid=190)  # even with the real GCS's ids
    if key is not None:
        enable_signing(intruder.mav, key)
    for _ in range(3):
        intruder.send_raw(_arm_frame(intruder), rig.addr)
    assert _acks(rig) == [] and not rig.app.vehicle.armed
    assert rig.app.endpoint.counters.bad_signature == 3
    intruder.close()


def test_a_replayed_signed_command_is_rejected(rig: LockstepRig) -> None:
    arm = _arm_frame(rig.gcs)
    rig.gcs.send_raw(arm, rig.addr)
    assert _acks(rig)[0].result == mav.MAV_RESULT_ACCEPTED and rig.app.vehicle.armed
    rig.gcs.send_raw(_arm_frame(rig.gcs, arm=False), rig.addr)
    assert _acks(rig) and not rig.app.vehicle.armed
    rig.gcs.send_raw(arm, rig.addr)  # the captured arm command, sent again
    assert _acks(rig) == [] and not rig.app.vehicle.armed
    assert rig.app.endpoint.counters.bad_signature == 1


def test_a_forged_future_timestamp_does_not_lock_the_gcs_out(rig: LockstepRig) -> None:
    forged = bytearray(_arm_frame(rig.gcs))
    forged[-12:-6] = (2**48 - 1).to_bytes(6, "little")  # timestamp; the signature is now wrong
    rig.gcs.send_raw(bytes(forged), rig.addr)  # from the GCS's own address (on-path attacker)
    assert _acks(rig) == [] and rig.app.endpoint.counters.bad_signature == 1
    rig.gcs.send_raw(_arm_frame(rig.gcs), rig.addr)
    assert _acks(rig)[0].result == mav.MAV_RESULT_ACCEPTED and rig.app.vehicle.armed


def test_commands_for_another_system_are_not_obeyed(rig: LockstepRig) -> None:
    rig.gcs.send_raw(_arm_frame(rig.gcs, target=2), rig.addr)
    assert _acks(rig) == [] and not rig.app.vehicle.armed
    assert rig.app.endpoint.counters.foreign_target == 1


def test_unsigned_sitl_ignores_commands_for_other_systems() -> None:
    r = LockstepRig()
    try:
        r.gcs.send_raw(_arm_frame(r.gcs, target=7), r.addr)
        r.run(0.3)
        assert not r.app.vehicle.armed and r.app.endpoint.counters.foreign_target == 1
    finally:
        r.close()


def test_signing_key_is_validated() -> None:
    with pytest.raises(ConfigError, match=r"autopilot.signing_key_hex.*64 hex digits"):
        load_settings(overrides={"autopilot.signing_key_hex": "ab" * 8})
