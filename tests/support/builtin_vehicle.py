"""The built-in SITL started and a vehicle connected to it, both stopped on exit, also when
the connection fails (a SITL left running outlived a failed test run by hours)."""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator
from pathlib import Path

from core.settings import Settings
from gcs.app.builtin_sitl import BuiltinSitl
from gcs.link import connect
from gcs.link.api import Vehicle


@contextlib.asynccontextmanager
async def builtin_vehicle(
    settings: Settings, run_dir: Path, seed: int = 1, heartbeat_timeout_s: float = 30.0
) -> AsyncIterator[Vehicle]:
    """A vehicle on ``settings.link`` (heartbeat wait ``heartbeat_timeout_s`` [s], for a
    loaded machine) to the built-in SITL flying ``settings`` with ``seed``, logs in
    ``run_dir``."""
    sitl = await BuiltinSitl.start(settings, seed, run_dir)
    try:
        link = settings.link.model_copy(update={"heartbeat_timeout_s": heartbeat_timeout_s})
        vehicle = await connect(link, sitl.gcs_url)
        try:
            yield vehicle
        finally:
            await vehicle.close()
    finally:
        await sitl.stop()
