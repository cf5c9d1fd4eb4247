"""MAVLink 2 signing with real ArduCopter SITL firmware (needs GEBRIDGE_ARDUCOPTER; the probe
runs in a loopback-only namespace, see ``arducopter_signing_probe.py``).

ArduPilot's rules (``libraries/GCS_MAVLink/GCS_Signing.cpp``): SETUP_SIGNING is refused when
armed, activates the key on every channel at once; unsigned packets are accepted only on
channel 0 (SERIAL0, tcp:5760 in SITL: USB on a flight controller) and for RADIO_STATUS, so
the unsigned client talks to SERIAL1 (tcp:5762)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pytest

from tests.support.isolated import ARDUCOPTER_MARKS, last_json, run_isolated

pytestmark = ARDUCOPTER_MARKS
ARM, SET_MODE, REQUEST_MESSAGE, ACCEPTED = 400, 176, 512, 0


@pytest.fixture(scope="module")
def probe() -> dict[str, Any]:
    script = Path(__file__).with_name("arducopter_signing_probe.py")
    done = run_isolated([sys.executable, str(script)], 900)
    assert done.returncode == 0, done.stderr[-3000:]
    return last_json(done)


def test_the_bridge_sets_up_signing_flies_signed_and_lands(probe: dict[str, Any]) -> None:
    f = probe["flight"]
    assert "error" not in f, f
    assert f["rc"] == 0 and f["summary"]["error"] is None, f
    assert f["summary"]["landed"] is True and f["summary"]["landed_by"] == "gcs"
    tlog = f["tlog"]
    total, signed, valid = tlog["autopilot"]
    assert total > 1000 and signed == valid == total, tlog  # every one after setup, our key
    total, signed, valid = tlog["bridge"]
    assert total > 100 and signed == valid == total, tlog  # commands and setpoints, signed


def test_the_key_is_not_recorded(probe: dict[str, Any]) -> None:
    f = probe["flight"]
    assert f["tlog"]["setup_signing"] == 0  # the message carrying it is not in the .tlog
    assert f["key_bytes_in_tlog"] is False
    assert f["key_hex_in_files"] == []  # .tlog, CSV, report, gcs.log


def test_an_unsigned_arm_or_mode_change_is_ignored_during_the_signed_flight(
    probe: dict[str, Any],
) -> None:
    c = probe["flight"]["unsigned_client"]
    assert "error" not in c and c["armed_before"] is False, c
    assert c["acks_after_signing"] == []  # the firmware dropped ARM, SET_MODE, REQUEST_MESSAGE
    assert c["hb_after"] and all(a is False and m == c["mode_before"] for a, m in c["hb_after"])
    seen = probe["flight"]["tlog"]["hb_after_attempt"]  # the bridge's .tlog says the same
    assert seen and all(a is False and m == c["mode_before"] for a, m in seen), seen


def test_unsigned_commands_are_answered_before_the_key_and_ignored_after(
    probe: dict[str, Any],
) -> None:
    w = probe["wrong_key"]
    assert "error" not in w, w
    c = w["unsigned_client"]
    assert [REQUEST_MESSAGE, ACCEPTED] in c["control_acks"], c  # the control: it answers
    assert w["vehicle_signs"] is True
    assert c["acks_after_signing"] == [], c  # ARM, SET_MODE, REQUEST_MESSAGE: no answer
    assert c["hb_after"] and all(a is False for a, _ in c["hb_after"]), c


def test_a_wrong_key_is_refused_before_arming_with_the_reason(probe: dict[str, Any]) -> None:
    w = probe["wrong_key"]
    for case in ("b_setup", "b_expected"):
        reason = w[case]["refused"]
        assert "does not sign with the key of link.signing_key_file" in reason, reason
        assert "signed with another key than ours" in reason, reason
    assert "did not take the key given with SETUP_SIGNING" in w["b_setup"]["refused"]
    assert w["a_expected"] == {"connected": True, "bad_signature": 0}  # the right key works
    fly = w["gcs_fly"]
    assert fly["rc"] != 0 and fly["armed"] is False and fly["landed"] is None, fly
    assert "MAVLink signing refused" in fly["error"], fly
