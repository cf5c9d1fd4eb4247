"""The forward camera's frames (a second MAVLink camera component) into the table-pass vision
gate: optical-flow CNN and focus of expansion, off the control loop's thread."""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from core.mavlink.encodings import FRONT_CAMERA_COMPONENT
from gcs.app.frame_pump import FramePump
from gcs.app.live_state import LiveState, attitude_quaternion
from gcs.control.table_pass_laws import VisionGate
from gcs.link.api import Vehicle


class FrontCameraFeed:
    """Feeds every complete forward frame to ``gate.on_frame`` with the newest attitude;
    ``forward_flight(t_s)`` says whether level forward flight is commanded at frame time t_s
    (vehicle clock). The gate runs in a worker thread (OpenCV flow releases the GIL), so the
    control loop is not delayed by it. An exception of the gate goes to ``on_error`` and the
    feed goes on with the next frame (the gate keeps its last state)."""

    def __init__(
        self,
        vehicle: Vehicle,
        gate: VisionGate,
        live: LiveState,
        forward_flight: Callable[[float], bool],
        on_error: Callable[[Exception], None],
    ) -> None:
        self.vehicle = vehicle
        self.gate = gate
        self.live = live
        self.forward_flight = forward_flight
        self.on_error = on_error
        self.pump = FramePump(frozenset({FRONT_CAMERA_COMPONENT}))
        self.frames = 0

    async def run(self, wait_s: float = 1.0) -> None:
        """Until cancelled; ``wait_s`` [wall s] is how long one wait for a frame may take."""
        feed = asyncio.create_task(self.pump.from_mavlink(self.vehicle))
        try:
            while True:
                rf = await self.pump.next(wait_s)
                if rf is None or self.live.attitude is None:
                    continue
                q = attitude_quaternion(self.live.attitude)
                flying = self.forward_flight(rf.frame.t_s)
                try:
                    await asyncio.to_thread(self.gate.on_frame, rf.frame.image, q, flying)
                except Exception as err:
                    self.on_error(err)
                    continue
                self.frames += 1
        finally:
            feed.cancel()
