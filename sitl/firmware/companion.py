"""The simulator's own MAVLink link beside the firmware's: camera frames and ground truth.

System ``autopilot.system_id`` (1), component 100 (MAV_COMP_ID_CAMERA) with a MAV_TYPE_CAMERA
heartbeat at 1 Hz; the downward camera's frames in the image protocol of the built-in vehicle
(CAMERA_TRIGGER + DATA_TRANSMISSION_HANDSHAKE + ENCAPSULATED_DATA, :mod:`sitl.camera.stream`),
rendered from the physics pose at ``camera.rate_hz`` of simulation time; SIM_STATE and
NAMED_VALUE_FLOAT ``ALT_DELTA`` (the true altimeter fault) encoded exactly as the built-in
SITL does (:class:`sitl.mavlink.telemetry.Telemetry`), at ``autopilot.stream_rates_hz``.
The firmware's own link (tcp 5760) carries neither: ArduCopter has no image protocol and no
access to the simulator's truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import SLAM_CAMERA_COMPONENT
from core.mavlink.frames import GeoPoint
from sitl.camera.stream import CameraFeed
from sitl.mavlink.endpoint import Endpoint
from sitl.mavlink.telemetry import Telemetry
from sitl.mavlink.transports import Transport, open_transport

DEFAULT_CAMERA_URL = "udpout://127.0.0.1:14561"
TRUTH_STREAMS = ("SIM_STATE", "NAMED_VALUE_FLOAT")
MAX_INPUT_PER_TICK = 64


@dataclass(slots=True)
class _VehicleView:
    """What :class:`Telemetry`'s truth builders read: ``.vehicle`` (the physics' vehicle)."""

    vehicle: Any = None


class CompanionLink:
    """Camera component on its own link: images and truth of the JSON physics' vehicle."""

    def __init__(
        self,
        settings: Any,
        seed: int,
        home: GeoPoint,
        url: str = DEFAULT_CAMERA_URL,
        transport: Transport | None = None,
    ) -> None:
        ap = settings.autopilot
        rates = {mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0}
        for name in TRUTH_STREAMS:
            rate = float(ap.stream_rates_hz.get(name, 0.0))
            rates[getattr(mav, f"MAVLINK_MSG_ID_{name}")] = rate
        self.endpoint = Endpoint(
            [transport if transport is not None else open_transport(url)],
            ap.system_id,
            SLAM_CAMERA_COMPONENT,
            rates,
        )
        self._view = _VehicleView()
        self.telemetry = Telemetry(
            self._view,  # type: ignore[arg-type]  # only .vehicle is read by the truth builders
            home,
            self.endpoint.counters,
            ap.system_id,
            settings.vehicle.gravity_m_s2,
            lambda: 0.0,
        )
        self._builders = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            mav.MAVLINK_MSG_ID_SIM_STATE: self.telemetry.sim_state,
            mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: self.telemetry.altimeter_fault_truth,
        }
        self.camera = (
            CameraFeed(settings.camera, settings.world, seed) if (settings.camera.enabled) else None
        )
        self.frames_sent = 0

    @staticmethod
    def _heartbeat(now_s: float) -> Any:
        return mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_CAMERA, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3
        )

    def tick(self, now_s: float, vehicle: Any) -> None:
        """Drain input, send the due camera frame and streams for simulation time ``now_s``."""
        self._view.vehicle = vehicle
        self.endpoint.receive(MAX_INPUT_PER_TICK)  # heartbeats of the GCS: learn the peer
        if self.camera is not None:
            frame = self.camera.poll(now_s, vehicle.truth)
            if frame is not None:
                for msg in frame.messages:
                    self.endpoint.broadcast(msg)
                self.frames_sent += 1
        for link in self.endpoint.links:
            for msg_id in link.schedule.due(now_s):
                msg = self._builders[msg_id](now_s)
                if msg is not None:
                    link.send(msg)
        self.endpoint.flush()

    def describe(self) -> str:
        return "; ".join(self.endpoint.describe())

    def close(self) -> None:
        self.endpoint.close()
