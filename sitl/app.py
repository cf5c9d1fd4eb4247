"""The SITL process loop: MAVLink in, autopilot modes, physics, telemetry and camera out.

One thread, one control period (``1 / inner_loop.rate_hz`` of simulation time) per tick:

1. serve waiting input (at least :data:`MIN_MESSAGES_PER_TICK` messages or
   :data:`MIN_INPUT_BUDGET_S`, so commands get through even when the CPU is short),
2. personality update (modes, timeouts, failsafes) -> velocity target,
3. physics steps for the period,
4. camera frames when due (``camera.rate_hz``, and ``front_camera`` from component 101 when
   enabled; simulation time), telemetry streams when due,
5. real time: wait for the period's wall deadline while serving input; a command storm is
   served only in the time physics does not need, so physics keeps its rate; with
   ``clock.gcs_latency_s``, also wait for the ground station's answer to the newest camera
   frame (:mod:`sitl.pacing`).
"""

from __future__ import annotations

import logging
import math
import select
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import FRONT_CAMERA_COMPONENT, SLAM_CAMERA_COMPONENT
from core.mavlink.signing import parse_key
from sitl.camera.stream import CameraFeed
from sitl.clock import Clock, LockstepClock, make_clock
from sitl.mavlink.ardupilot import ArduCopter
from sitl.mavlink.camera_component import CameraComponent, video_stream
from sitl.mavlink.commands import CommandHandler
from sitl.mavlink.endpoint import Endpoint
from sitl.mavlink.params import ParamTable
from sitl.mavlink.personality import Personality
from sitl.mavlink.px4 import Px4
from sitl.mavlink.router import Router
from sitl.mavlink.sim_params import simulator_params
from sitl.mavlink.streams import STREAMABLE, default_rates
from sitl.mavlink.telemetry import Telemetry
from sitl.mavlink.transports import Transport, open_transport
from sitl.pacing import GcsPacer
from sitl.vehicle import SimVehicle, make_vehicle

log = logging.getLogger("sitl")

PERSONALITIES: dict[str, type[Personality]] = {"px4": Px4, "ardupilot": ArduCopter}
MIN_MESSAGES_PER_TICK = 64
MIN_INPUT_BUDGET_S = 0.002
LOCKSTEP_MAX_MESSAGES = 10_000
STATS_EVERY_S = 10.0


@dataclass(slots=True)
class LoopStats:
    """Wall-clock figures of the loop since start (or the last :meth:`reset`)."""

    wall_start_s: float = field(default_factory=time.monotonic)
    cpu_start_s: float = field(default_factory=time.process_time)
    physics_steps: int = 0
    ticks: int = 0
    messages: int = 0
    handler_errors: int = 0

    def reset(self) -> None:
        self.wall_start_s, self.cpu_start_s = time.monotonic(), time.process_time()
        self.physics_steps = self.ticks = self.messages = 0

    def physics_rate_hz(self) -> float:
        """Physics steps per wall second."""
        wall = time.monotonic() - self.wall_start_s
        return self.physics_steps / wall if wall > 0.0 else 0.0

    def cpu_fraction(self) -> float:
        """Process CPU time per wall second (1.0 = one core)."""
        wall = time.monotonic() - self.wall_start_s
        return (time.process_time() - self.cpu_start_s) / wall if wall > 0.0 else 0.0


class SitlApp:
    """A simulated vehicle behind its MAVLink links. ``settings`` is copied, not modified."""

    def __init__(
        self,
        settings: Any,
        seed: int | None = None,
        transports: list[Transport] | None = None,
        clock: Clock | None = None,
    ) -> None:
        self.settings = s = settings.model_copy(deep=True)
        self.seed = s.seed if seed is None else int(seed)
        ap = s.autopilot
        self.clock = clock if clock is not None else make_clock(s)
        self.vehicle = _sim_vehicle(s, self.seed)
        self._t_offset_s = 0.0
        self.steps_per_tick = max(1, round(1.0 / (s.inner_loop.rate_hz * s.clock.physics_dt_s)))
        if transports is None:
            transports = [open_transport(url) for url in ap.urls]
        unpublished = {STREAMABLE[n] for n in PERSONALITIES[ap.personality].unpublished}
        self.endpoint = Endpoint(
            transports,
            ap.system_id,
            ap.component_id,
            {
                msg_id: rate
                for msg_id, rate in default_rates(ap.stream_rates_hz).items()
                if msg_id not in unpublished
            },
            parse_key(ap.signing_key_hex) if ap.signing_key_hex else None,
        )
        self.personality = PERSONALITIES[ap.personality](s, self.vehicle, self.notify)
        home = ap.home
        self.stats = LoopStats()
        self.telemetry = Telemetry(
            self.personality,
            home,
            self.endpoint.counters,
            ap.system_id,
            s.vehicle.gravity_m_s2,
            self.stats.cpu_fraction,
        )
        params = self.personality.parameters() + simulator_params(
            s, lambda: self.vehicle.armed, self._rebuild_vehicle
        )
        self.params = ParamTable(params, self.personality.param_encoding)
        self.commands = CommandHandler(self.endpoint, self.personality, self.telemetry, self.now_s)
        front_seed = np.random.SeedSequence([self.seed, FRONT_CAMERA_COMPONENT])
        self.camera = CameraFeed(s.camera, s.world, self.seed) if s.camera.enabled else None
        self.camera_component = (
            None
            if self.camera is None or self.camera.rtp is None
            else CameraComponent(self.endpoint, SLAM_CAMERA_COMPONENT, video_stream(s.camera))
        )
        latency = s.clock.gcs_latency_s
        self.pacer = (
            GcsPacer(latency) if latency is not None and s.clock.mode == "realtime" else None
        )
        self.router = Router(
            self.endpoint,
            self.personality,
            self.commands,
            self.params,
            self.now_s,
            self.camera_component,
            self.pacer.on_message if self.pacer is not None else None,
        )
        self.front_camera = (
            CameraFeed(s.front_camera, s.world, front_seed) if s.front_camera.enabled else None
        )
        self._stop = threading.Event()
        self._next_stats_s = time.monotonic() + STATS_EVERY_S

    # -- time and events ----------------------------------------------------------------------

    def now_s(self) -> float:
        """Simulation time since boot [s] (continues across vehicle rebuilds)."""
        return self._t_offset_s + self.vehicle.t_s

    def notify(self, severity: int, text: str) -> None:
        """An event: STATUSTEXT on every link and a log line."""
        log.info("t=%.2f %s", self.now_s(), text)
        self.endpoint.statustext(severity, text)

    def _rebuild_vehicle(self) -> None:
        """A new vehicle (same seed) after a plugin parameter changed; time continues."""
        self._t_offset_s = self.now_s()
        self.vehicle = _sim_vehicle(self.settings, self.seed)
        self.personality.replace_vehicle(self.vehicle)
        self.telemetry.t_offset_s = self._t_offset_s
        s = self.settings
        self.notify(
            mav.MAV_SEVERITY_INFO,
            f"Vehicle rebuilt: GE {s.ground_effect.name}, fault {s.altimeter.fault.name}",
        )

    # -- the loop -------------------------------------------------------------------------------

    def serve_input(self, max_messages: int, until_wall_s: float) -> int:
        """Handle waiting messages until ``max_messages`` or the wall time ``until_wall_s``."""
        handled = 0
        while handled < max_messages:
            batch = self.endpoint.receive(max_messages - handled)
            if not batch:
                break
            for inbound in batch:
                try:
                    self.router.handle(inbound)
                except Exception:  # a handler bug must not stop the vehicle
                    self.stats.handler_errors += 1
                    log.exception("error handling %s", inbound.msg.get_type())
            handled += len(batch)
            if time.monotonic() >= until_wall_s:
                break
        self.stats.messages += handled
        return handled

    def tick(self) -> None:
        """One control period: modes, physics, camera, telemetry."""
        self.personality.update(self.now_s())
        self.vehicle.step(self.steps_per_tick)
        self.stats.physics_steps += self.steps_per_tick
        self.stats.ticks += 1
        now = self.now_s()
        for feed, component in (
            (self.camera, None),
            (self.front_camera, FRONT_CAMERA_COMPONENT),
        ):
            frame = feed.poll(now, self.vehicle.truth) if feed is not None else None
            if frame is not None:
                if feed is self.camera and self.pacer is not None:
                    self.pacer.frame_sent(frame.seq, frame.t_s)
                for msg in frame.messages:
                    self.endpoint.broadcast(msg, component)
        if self.camera_component is not None:
            self.camera_component.update(now)
        self._send_streams(now)
        self.endpoint.flush()

    def _send_streams(self, now_s: float) -> None:
        built: dict[int, Any] = {}
        for link in self.endpoint.links:
            for msg_id in link.schedule.due(now_s):
                if not self.telemetry.can_build(msg_id):
                    continue
                if msg_id not in built:
                    built[msg_id] = self.telemetry.build(msg_id, now_s)
                if built[msg_id] is not None:
                    link.send(built[msg_id])

    def run_for(self, sim_s: float) -> None:
        """Lock-step: advance ``sim_s`` of simulation time as fast as possible, serving all
        input waiting at the start of each period (deterministic for a given input order)."""
        end = self.now_s() + sim_s - 1e-9
        while self.now_s() < end:
            self.serve_input(LOCKSTEP_MAX_MESSAGES, math.inf)
            self.tick()

    def stop(self) -> None:
        """Ask :meth:`run` to return (thread-safe)."""
        self._stop.set()

    def run(self, duration_s: float | None = None) -> None:
        """Run until :meth:`stop` (or ``duration_s`` of simulation time) at the clock's pace."""
        if isinstance(self.clock, LockstepClock):
            end = math.inf if duration_s is None else duration_s
            while not self._stop.is_set() and self.now_s() < end:
                self.run_for(min(1.0, end - self.now_s()))
                self._log_stats()
            return
        end = math.inf if duration_s is None else self.now_s() + duration_s
        self.clock.start(self.now_s())
        self.stats.reset()
        while not self._stop.is_set() and self.now_s() < end:
            self.serve_input(MIN_MESSAGES_PER_TICK, time.monotonic() + MIN_INPUT_BUDGET_S)
            if self.pacer is not None and self.pacer.must_wait(self.now_s()):
                self._wait_for_gcs(self.pacer)
            self.tick()
            if not self.clock.behind(self.now_s()):
                self._wait_serving(self.clock.deadline(self.now_s()))
            self._log_stats()

    def _wait_for_gcs(self, pacer: GcsPacer) -> None:
        """Serve input until the ground station acknowledges the newest frame (or the pacer's
        timeout), then restart the real-time clock from here: no burst to catch up."""
        pacer.waits += 1
        deadline = time.monotonic() + pacer.timeout_wall_s
        while pacer.must_wait(self.now_s()):
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                pacer.gave_up()
                wait_s = pacer.timeout_wall_s
                log.info("t=%.2f no FRAME_ACK in %.1f s: pacing off", self.now_s(), wait_s)
                break
            fds = self.endpoint.fds()
            if fds:
                select.select(fds, [], [], remaining)
            else:
                time.sleep(min(remaining, 0.001))
            self.serve_input(LOCKSTEP_MAX_MESSAGES, math.inf)
        self.clock.start(self.now_s())

    def _wait_serving(self, deadline_wall_s: float) -> None:
        while True:
            remaining = deadline_wall_s - time.monotonic()
            if remaining <= 0.0:
                return
            fds = self.endpoint.fds()
            if not fds:
                time.sleep(remaining)
                return
            readable, _, _ = select.select(fds, [], [], remaining)
            if readable:
                self.serve_input(LOCKSTEP_MAX_MESSAGES, deadline_wall_s)

    def _log_stats(self) -> None:
        now = time.monotonic()
        if now < self._next_stats_s:
            return
        self._next_stats_s = now + STATS_EVERY_S
        log.info(
            "t=%.1f physics %.0f Hz, cpu %.0f%%, clock re-anchored %d times, %s, mode %s, %s",
            self.now_s(),
            self.stats.physics_rate_hz(),
            100.0 * self.stats.cpu_fraction(),
            getattr(self.clock, "reanchors", 0),
            self.pacing_summary(),
            self.personality.mode_name,
            self.endpoint.counters.summary(),
        )

    def pacing_summary(self) -> str:
        """How often the simulation waited for the ground station (``sitl.pacing``)."""
        p = self.pacer
        if p is None:
            return "waited for the GCS 0 times (0 timeouts, 0 frames it never got)"
        return (
            f"waited for the GCS {p.waits} times ({p.timeouts} timeouts, "
            f"{p.frames_not_received} frames it never got); FRAME_END {p.ended}"
        )

    def close(self) -> None:
        self.endpoint.close()
        for feed in (self.camera, self.front_camera):
            if feed is not None:
                feed.close()


def _sim_vehicle(settings: Any, seed: int) -> SimVehicle:
    """The 6-DOF vehicle the MAVLink SITL flies (the reduced z-axis model has no attitude,
    arming or truth to report: a clear error instead of a crash at the first tick)."""
    vehicle = make_vehicle(settings, seed)
    if not isinstance(vehicle, SimVehicle):
        raise ValueError("the MAVLink SITL needs vehicle.dynamics: rigid_body")
    return vehicle
