"""The two backends behind the facade (``gcs.link.api``): a subpackage each, one file per
service, the same public names on both, and the offboard rules of ``gcs.link.offboard_rules``
shared rather than copied."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

import gcs.link
from gcs.link import api
from gcs.link.mavsdk.action import MavsdkAction
from gcs.link.mavsdk.offboard import MavsdkOffboard
from gcs.link.mavsdk.setup import MavsdkSetup
from gcs.link.mavsdk.telemetry import MavsdkTelemetry
from gcs.link.offboard_rules import OffboardService, check_setpoint_rate
from gcs.link.pymavlink.action import PymavlinkAction
from gcs.link.pymavlink.offboard import PymavlinkOffboard
from gcs.link.pymavlink.setup import PymavlinkSetup
from gcs.link.pymavlink.telemetry import PymavlinkTelemetry

LINK = Path(gcs.link.__file__).parent
SERVICES = {
    "telemetry": (api.Telemetry, PymavlinkTelemetry, MavsdkTelemetry),
    "action": (api.Action, PymavlinkAction, MavsdkAction),
    "offboard": (api.Offboard, PymavlinkOffboard, MavsdkOffboard),
    "setup": (api.Setup, PymavlinkSetup, MavsdkSetup),
}

BACKEND_ONLY = {
    "sent",  # pymavlink's offboard counts the setpoints it put on the wire (mavsdk's cannot)
    "close",  # mavsdk's telemetry unsubscribes its plugin callbacks (the vehicle calls it)
}


def _public(cls: type) -> set[str]:
    return {n for n, _ in inspect.getmembers(cls) if not n.startswith("_")}


@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
def test_one_file_per_service(backend: str) -> None:
    files = {p.stem for p in (LINK / backend).glob("*.py")}
    assert {"vehicle", "telemetry", "action", "offboard", "setup", "cameras"} <= files


@pytest.mark.parametrize("service", sorted(SERVICES))
def test_both_backends_offer_the_facade_and_the_same_names(service: str) -> None:
    protocol, pymav, mavsdk = SERVICES[service]
    wanted = {n for n in vars(protocol) if not n.startswith("_")}
    assert wanted <= _public(pymav) and wanted <= _public(mavsdk)
    # what one backend's service adds beyond the facade, the other has too
    extra = (_public(pymav) ^ _public(mavsdk)) - BACKEND_ONLY
    assert not extra, extra


def test_the_offboard_rules_are_shared() -> None:
    for cls in (PymavlinkOffboard, MavsdkOffboard):
        assert issubclass(cls, OffboardService)
        for name in ("is_active", "halt", "_require_active", "_stale", "_renew"):
            assert name not in vars(cls), f"{cls.__name__} redefines {name}"
    with pytest.raises(ValueError, match=r"must be >= 2 Hz, got 1.5"):
        check_setpoint_rate(1.5)


def test_nothing_reaches_past_the_facade() -> None:
    """gcs/app uses the vehicle through ``gcs.link.api`` only: no backend attribute."""
    app = Path(gcs.link.__file__).parents[1] / "app"
    for path in app.glob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "vehicle.connection" not in text and '"connection"' not in text, path
        assert "gcs.link.pymavlink" not in text and "gcs.link.mavsdk" not in text, path
