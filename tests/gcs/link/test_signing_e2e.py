"""Signing on both sides, end to end: the real SITL process with a key and the GCS link over
loopback UDP. Same key: commands are obeyed. GCS without the key: it hears the (signed)
vehicle but its unsigned commands are dropped by the SITL. Wrong key: the GCS rejects every
packet of the vehicle and says so."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from core.settings import load_settings
from gcs.app.builtin_sitl import BuiltinSitl, free_udp_port
from gcs.link import connect
from gcs.link.api import CommandTimeout
from gcs.link.connection import NoHeartbeatError

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

KEY_HEX = "c3" * 32
START_S = 30.0  # the SITL process imports for a few seconds before it speaks


def test_signed_sitl_obeys_only_the_signed_gcs(tmp_path: Path) -> None:
    settings = load_settings(
        overrides={
            "clock.speed_factor": 2.0,
            "camera.enabled": False,
            "autopilot.signing_key_hex": KEY_HEX,
            "rerun.mode": "off",
        }
    )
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
