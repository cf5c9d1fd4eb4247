"""Signing on both sides, end to end: the real SITL process with a key and the GCS link over
loopback UDP. Same key: commands are obeyed. GCS without the key: it hears the (signed)
vehicle but its unsigned commands are dropped by the SITL. Wrong key: the GCS rejects every
packet of the vehicle and says so. SETUP_SIGNING without firmware: the ground station gives an
unsigned ArduPilot-personality vehicle its key (``link.signing_setup``) and then flies signed;
an unsigned client is ignored from then on; the vehicle refuses a new key while armed, with
ArduPilot's STATUSTEXT (libraries/GCS_MAVLink/GCS_Signing.cpp, handle_setup_signing)."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.mavlink.signing import now_ticks
from core.settings import Settings, load_settings
from gcs.app.builtin_sitl import BuiltinSitl, free_udp_port
from gcs.link import connect
from gcs.link.api import CommandTimeout
from gcs.link.connection import NoHeartbeatError

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

KEY_HEX = "c3" * 32
SETUP_KEY_HEX = "5a" * 32  # the key the ground station gives with SETUP_SIGNING
START_S = 30.0  # the SITL process imports for a few seconds before it speaks


def sitl_settings(**overrides: object) -> Settings:
    """A 2x SITL without a camera (no rerun), with ``overrides``."""
    base = {"clock.speed_factor": 2.0, "camera.enabled": False, "rerun.mode": "off"}
    return load_settings(overrides={**base, **overrides})


def test_signed_sitl_obeys_only_the_signed_gcs(tmp_path: Path) -> None:
    settings = sitl_settings(**{"autopilot.signing_key_hex": KEY_HEX})
    port = free_udp_port()
    url = f"udpin://127.0.0.1:{port}"

    def link(key_hex: str | None, timeout_s: float):  # type: ignore[no-untyped-def]
        return settings.link.model_copy(
            update={"signing_key_hex": key_hex, "heartbeat_timeout_s": timeout_s}
        )

    async def main() -> None:
        sitl = await BuiltinSitl.start(settings, 1, tmp_path, port)
        try:
            v = await connect(link(KEY_HEX, START_S), url)
            try:
                await v.action.arm()  # signed both ways: accepted
                await v.action.disarm()
                assert v.stats.bad_signature == 0
            finally:
                await v.close()
                await asyncio.sleep(0)  # the socket closes on the loop's next iteration
            v = await connect(link(None, 5.0), url)  # hears the vehicle: it does not check
            try:
                with pytest.raises(CommandTimeout):
                    await v.action.arm()  # ... but the vehicle drops its unsigned commands
            finally:
                await v.close()
                await asyncio.sleep(0)  # the socket closes on the loop's next iteration
            with pytest.raises(NoHeartbeatError, match="bad signature"):
                await connect(link("0f" * 32, 2.0), url)
        finally:
            await sitl.stop()

    asyncio.run(main())
    summary = [x for x in (tmp_path / "sitl.log").read_text().splitlines() if "stopped" in x]
    rejected = int(summary[-1].split("bad_signature=")[1].split()[0])
    assert rejected >= 4  # the unsigned GCS's arm command and its retries (and heartbeats)


def test_the_key_given_at_connect_is_taken_and_refused_while_armed(tmp_path: Path) -> None:
    settings = sitl_settings(**{"autopilot.personality": "ardupilot"})  # the vehicle has no key
    port = free_udp_port()
    url = f"udpin://127.0.0.1:{port}"
    key_file = tmp_path / "signing.key"
    key_file.write_text(SETUP_KEY_HEX + "\n", encoding="utf-8")

    def link(timeout_s: float, **signing: object):  # type: ignore[no-untyped-def]
        return settings.link.model_copy(update={"heartbeat_timeout_s": timeout_s, **signing})

    async def main() -> list[str]:
        sitl = await BuiltinSitl.start(settings, 1, tmp_path, port)
        try:
            v = await connect(
                link(START_S, signing_key_file=str(key_file), signing_setup=True), url
            )
            try:
                texts = v.raw.subscribe("STATUSTEXT", 32)
                await v.action.arm()  # signed both ways now: accepted
                # the vehicle's unsigned packets still in flight when the link began signing
                rejected_at_arm = v.stats.bad_signature
                other = bytes.fromhex("0f" * 32)
                v.raw_sender(
                    mavlink.MAVLink_setup_signing_message(1, 1, other, now_ticks())
                )  # armed: refused, and the link stays on our key
                seen: list[str] = []
                while not any("Won't setup signing" in t for t in seen):
                    seen.append((await asyncio.wait_for(texts.get(), 10.0)).text)
                await v.action.disarm()  # still obeyed: the key did not change
                assert v.stats.bad_signature == rejected_at_arm  # all signed since
            finally:
                await v.close()
                await asyncio.sleep(0)  # the socket closes on the loop's next iteration
            u = await connect(link(5.0), url)  # unsigned: hears the vehicle, is not obeyed
            try:
                with pytest.raises(CommandTimeout):
                    await u.action.arm()
            finally:
                await u.close()
                await asyncio.sleep(0)
            return seen
        finally:
            await sitl.stop()

    seen = asyncio.run(main())
    assert "ERROR: Won't setup signing when armed" in seen, seen
    summary = [x for x in (tmp_path / "sitl.log").read_text().splitlines() if "stopped" in x]
    assert int(summary[-1].split("bad_signature=")[1].split()[0]) >= 1  # the unsigned ARM
