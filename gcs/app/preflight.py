"""Preflight of ``gcs fly``: everything checked before the vehicle may be armed.

1. Streams: every message the flight needs is asked for at the rate it needs
   (MAV_CMD_SET_MESSAGE_INTERVAL; on ArduPilot REQUEST_DATA_STREAM for what it refuses), then
   the rates obtained are measured over ``stream_window_s`` of vehicle time (from the
   messages' timestamps, ``gcs/app/stream_rates.py``). A stream below
   ``min_stream_rate_fraction`` of its request was lowered (a router such as MAVProxy's
   ``--streamrate 4``, another GCS, a slow link): refused when the control loop uses it
   (ATTITUDE, the altitude and vertical-speed sources; ``stream_rate_action: warn`` only
   warns), warned otherwise.
2. Altitude: y_r comes from the first source the autopilot publishes at >= ``min_rate_hz``:
   ALTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT.relative_alt, DISTANCE_SENSOR (said so);
   y_i from LOCAL_POSITION_NED / GLOBAL_POSITION_INT, or with ``vertical_speed: vision`` the
   outer loop takes it from the SLAM altitude (:class:`gcs.control.outer_loop.OuterLoopStep`).
3. EKF origin (ArduPilot without a GPS): SET_GPS_GLOBAL_ORIGIN at the configured home, since
   ArduPilot publishes no LOCAL_POSITION_NED and cannot arm ("Need Position Estimate") without
   one. Health is waited for before the rates are measured and the altitude source chosen: the
   firmware starts LOCAL_POSITION_NED only once its EKF has an origin.
4. Health, waited for up to ``health_timeout_s`` (before 1. measures the rates): SYS_STATUS
   sensors enabled but unhealthy (ArduPilot's pre-arm bit among them), EKF_STATUS_REPORT
   (ArduPilot) or ESTIMATOR_STATUS (PX4) flags, battery remaining.
5. Frames arriving at >= ``min_frame_rate_fraction`` of the camera rate.
6. SLAM initialisable: a trial initialisation (a scratch SLAM) on the newest frame has enough
   ground-plane features or, where the downward camera is too close to the floor for ORB
   features (1-3 cm on the ground: none), the image has texture (contrast >=
   ``min_contrast``); the flight's own initialisation then happens at the init altitude. And
   the altimeter that gives SLAM its scale reads a plausible height on the ground
   (|y_r| <= ``max_ground_altitude_m``; a disagreeing range sensor is noted).

Any failure raises :class:`PreflightRefused` with the reason; the vehicle is not armed.
Times are vehicle times (simulation seconds on a SITL).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.camera.calibration import CalibrationError
from core.mavlink.urls import parse_url
from core.settings import PreflightSettings, Settings
from gcs.app.frame_pump import FramePump
from gcs.app.stream_rates import RateMeter, StreamWatch, granted, request_rate, shortfalls
from gcs.link.api import ALTITUDE_MESSAGES, AltitudeSource, CommandError, Vehicle
from gcs.link.budget import serial_budget
from gcs.link.bus import MessageBus
from gcs.link.messages import ALTITUDE_CONVERTERS, distance_sensor
from gcs.link.modes import Autopilot
from gcs.slam.slam import MetricMonoSlam

EKF_REQUIRED = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_HORIZ
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_HORIZ_REL
    | mavlink.EKF_POS_VERT_ABS
)
"""EKF_STATUS_REPORT flags ArduPilot must show before a GUIDED velocity flight."""
EKF_BAD = mavlink.EKF_UNINITIALIZED | mavlink.EKF_GPS_GLITCHING
ESTIMATOR_REQUIRED = (
    mavlink.ESTIMATOR_ATTITUDE
    | mavlink.ESTIMATOR_VELOCITY_HORIZ
    | mavlink.ESTIMATOR_VELOCITY_VERT
    | mavlink.ESTIMATOR_POS_VERT_ABS
)
"""ESTIMATOR_STATUS flags PX4 must show (published by PX4's EKF2 on request)."""
ESTIMATOR_BAD = mavlink.ESTIMATOR_ACCEL_ERROR | mavlink.ESTIMATOR_GPS_GLITCH


def stream_needs(autopilot: Autopilot, settings: Settings) -> dict[str, float]:
    """Message -> rate [Hz] the flight asks for. ArduPilot has no ALTITUDE message (4.7's
    ``mavlink_id_to_ap_message_id`` has none: asking only earns a DENIED), PX4 no
    EKF_STATUS_REPORT; both get the estimator report of their own."""
    control_hz = settings.safety.setpoint_rate_hz
    needs = {
        "ATTITUDE": max(50.0, 2.0 * control_hz),  # SLAM's attitude hint, the guard's tilt
        "LOCAL_POSITION_NED": max(30.0, control_hz),  # y_i for the outer loop
        "GLOBAL_POSITION_INT": 10.0,
        "DISTANCE_SENSOR": 10.0,
        "SYS_STATUS": 2.0,
        "EXTENDED_SYS_STATE": 2.0,
        "HOME_POSITION": 0.5,
    }
    if autopilot is Autopilot.ARDUPILOT:
        needs |= {"EKF_STATUS_REPORT": 2.0, "GPS_RAW_INT": 2.0}
    else:
        needs |= {"ALTITUDE": 10.0, "ESTIMATOR_STATUS": 2.0}
    return needs


LOWERED_BY = (
    "Something on the link lowered them (a router: MAVProxy's --streamrate defaults to 4 Hz and "
    "is re-sent every 15 s, use --streamrate=-1; another GCS; a link too slow for them)"
)


class PreflightRefused(RuntimeError):
    """The vehicle must not be armed; the message says why."""


@dataclass
class PreflightReport:
    """What the preflight asked for, obtained and chose."""

    requested_hz: dict[str, float] = field(default_factory=dict)
    request_result: dict[str, str] = field(default_factory=dict)  # ACCEPTED, DENIED, ...
    obtained_hz: dict[str, float] = field(default_factory=dict)
    low_streams: dict[str, float] = field(default_factory=dict)  # below the fraction asked
    altitude_source: AltitudeSource | None = None
    vz_source: str | None = None
    origin_set: bool = False
    frame_rate_hz: float | None = None
    slam_features: int | None = None
    image_contrast: float | None = None
    gcs_failsafe: dict[str, int | None] | None = None
    link_budget: str | None = None  # serial links: what the streams need of the line
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "requested_hz": self.requested_hz,
            "request_result": self.request_result,
            "obtained_hz": {k: round(v, 2) for k, v in self.obtained_hz.items()},
            "low_streams": self.low_streams,
            "altitude_source": self.altitude_source,
            "vz_source": self.vz_source,
            "origin_set": self.origin_set,
            "frame_rate_hz": self.frame_rate_hz,
            "slam_features": self.slam_features,
            "image_contrast": self.image_contrast,
            "gcs_failsafe": self.gcs_failsafe,
            "link_budget": self.link_budget,
            "notes": self.notes,
        }


def sensor_names(bits: int) -> list[str]:
    """MAV_SYS_STATUS_SENSOR names of the set ``bits``."""
    names = []
    for value, entry in mavlink.enums["MAV_SYS_STATUS_SENSOR"].items():
        if value and bits & value and value & (value - 1) == 0:
            names.append(entry.name.removeprefix("MAV_SYS_STATUS_").removeprefix("SENSOR_"))
    return names


def image_contrast(image: np.ndarray) -> float:
    """Standard deviation [grey levels] of the image after a 5x5 Gaussian (sensor noise off):
    ~2 for a uniform floor with noise, > 20 for the textured floor even 1 cm away."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return float(cv2.GaussianBlur(grey, (5, 5), 0).std())


def health_problems(bus: MessageBus, autopilot: Autopilot, min_battery_percent: float) -> list[str]:
    """What is unhealthy in the newest SYS_STATUS, EKF_STATUS_REPORT / ESTIMATOR_STATUS."""
    problems = []
    status = bus.latest("SYS_STATUS")
    if status is None:
        problems.append("no SYS_STATUS")
    else:
        present = status.onboard_control_sensors_present
        enabled = status.onboard_control_sensors_enabled
        bad = present & enabled & ~status.onboard_control_sensors_health
        if bad:
            problems.append("unhealthy: " + ", ".join(sensor_names(bad)))
        if 0 <= status.battery_remaining < min_battery_percent:
            problems.append(f"battery at {status.battery_remaining} % (< {min_battery_percent:g})")
    if autopilot is Autopilot.ARDUPILOT:
        ekf = bus.latest("EKF_STATUS_REPORT")
        if ekf is None:
            problems.append("no EKF_STATUS_REPORT")
        elif (ekf.flags & EKF_REQUIRED) != EKF_REQUIRED or ekf.flags & EKF_BAD:
            problems.append(f"EKF not ready (EKF_STATUS_REPORT.flags = {ekf.flags:#06x})")
    else:
        est = bus.latest("ESTIMATOR_STATUS")  # optional: not every PX4 link publishes it
        if est is not None and (
            (est.flags & ESTIMATOR_REQUIRED) != ESTIMATOR_REQUIRED or est.flags & ESTIMATOR_BAD
        ):
            problems.append(f"estimator not ready (ESTIMATOR_STATUS.flags = {est.flags:#06x})")
    return problems


class Preflight:
    """Runs the checks of the module docstring on ``vehicle`` (before :class:`LiveState`)."""

    def __init__(
        self,
        vehicle: Vehicle,
        settings: Settings,
        pump: FramePump,
        wall: Callable[[float], float],
        now: Callable[[], float],
        event: Callable[..., None],
        init_altitude_m: float,
        attitude_q: Callable[[], np.ndarray | None],
    ) -> None:
        """``wall``: vehicle seconds -> wall seconds; ``now``: vehicle time [s]."""
        self.vehicle = vehicle
        self._now = now
        self.settings = settings
        self.p: PreflightSettings = settings.preflight
        self.pump = pump
        self._wall = wall  # vehicle seconds -> wall seconds
        self._event = event
        self.init_altitude_m = init_altitude_m
        self._attitude_q = attitude_q
        self.report = PreflightReport()
        self.watch: StreamWatch | None = None  # started with the requests; runs on in flight
        self.watch_task: asyncio.Task[None] | None = None
        self._requested_at_s = 0.0

    # ---- streams --------------------------------------------------------------------------
    async def request_streams(self) -> None:
        for name, rate_hz in stream_needs(self.vehicle.autopilot, self.settings).items():
            self.report.requested_hz[name] = rate_hz
            self.report.request_result[name] = await request_rate(self.vehicle, name, rate_hz)

    def check_link_budget(self) -> None:
        """On a serial link: the requested streams and the setpoints against what the line
        carries (``gcs/link/budget.py``), said in the log; refused when they do not fit."""
        url = parse_url(self.vehicle.url)
        if url.scheme != "serial":
            return
        budget = serial_budget(
            url.baud,
            self.report.requested_hz,
            self.settings.safety.setpoint_rate_hz,
            signed=self.settings.link.signing_key_hex is not None,
        )
        self.report.link_budget = budget.text()
        if not budget.fits:
            raise PreflightRefused(budget.text())
        self._event(budget.text(), "WARN" if budget.tight else "INFO")

    def granted_hz(self) -> dict[str, float]:
        """The requested rates the vehicle took (not those it refused: optional messages)."""
        result = self.report.request_result
        return {n: hz for n, hz in self.report.requested_hz.items() if granted(result[n])}

    def start_watch(self) -> None:
        """Watch the requested rates from now on (a router lowers them later, e.g. MAVProxy
        every 15 s): a lowered stream is asked for again and recorded."""
        self._requested_at_s = self._now()
        self.watch = StreamWatch(
            self.vehicle,
            self.granted_hz(),
            self.p.min_stream_rate_fraction,
            self.p.stream_window_s,
            self._wall,
            self._now,
            self._event,
        )
        self.watch_task = asyncio.create_task(self.watch.run())

    async def hold_rates(self) -> None:
        """Until ``stream_hold_s`` after the request: refuse (or warn) when the watch found a
        stream the control loop uses lowered meanwhile."""
        remaining_s = self.p.stream_hold_s - (self._now() - self._requested_at_s)
        if remaining_s > 0.0:
            await asyncio.sleep(self._wall(remaining_s))
        assert self.watch is not None
        lowered = [c for c in self.watch.changes if c.name in self._control_streams()]
        if not lowered:
            return
        self.report.low_streams |= {c.name: round(c.got_hz, 2) for c in lowered}
        why = (
            f"streams lowered after the request (within {self.p.stream_hold_s:g} s): "
            + "; ".join(
                f"{c.name} {c.got_hz:.1f} of {c.asked_hz:g} Hz at t={c.t_s:.1f} s" for c in lowered
            )
            + f". {LOWERED_BY}. The control loop uses them: its altitude, vertical speed and "
            "the SLAM attitude hint would be that stale until asked for again"
        )
        if self.p.stream_rate_action == "refuse":
            raise PreflightRefused(why + " (preflight.stream_rate_action: warn to fly anyway)")
        self.report.notes.append(why)
        self._event(why, "WARN")

    def _control_streams(self) -> set[str]:
        """The streams the control loop uses: ATTITUDE, the altitude and vz sources."""
        used = {"ATTITUDE"}
        if self.report.altitude_source is not None:
            used.add(ALTITUDE_MESSAGES[self.report.altitude_source])
        if self.p.vertical_speed == "autopilot" and self.report.vz_source is not None:
            used.add(self.report.vz_source)
        return used

    async def measure_rates(self, window_s: float) -> dict[str, float]:
        """Messages per vehicle second of every requested message over ``window_s``."""
        meter = RateMeter(self.vehicle, self.report.requested_hz)
        meter.start()
        try:
            await asyncio.sleep(self._wall(window_s))
        finally:
            meter.stop()
        rates = meter.rates(window_s)
        self.report.obtained_hz = rates
        return rates

    def check_rate_fractions(self) -> None:
        """Refuse (or warn) when a stream the control loop uses arrives below
        ``min_stream_rate_fraction`` of its request; warn for the others."""
        p = self.p
        low = shortfalls(
            self.granted_hz(),
            self.report.obtained_hz,
            p.min_stream_rate_fraction,
            p.stream_window_s,
        )
        self.report.low_streams = {s.name: round(s.got_hz, 2) for s in low}
        if not low:
            return
        critical = [s for s in low if s.name in self._control_streams()]
        why = (
            f"streams below {p.min_stream_rate_fraction:.0%} of the rate asked for: "
            + "; ".join(s.text() for s in low)
            + f". {LOWERED_BY}"
        )
        if critical:
            why += (
                f". The control loop uses {', '.join(s.name for s in critical)}: its altitude, "
                "vertical speed and the SLAM attitude hint would be that stale"
            )
            if p.stream_rate_action == "refuse":
                raise PreflightRefused(why + " (preflight.stream_rate_action: warn to fly anyway)")
        self.report.notes.append(why)
        self._event(why, "WARN")

    def choose_sources(self, rates: dict[str, float]) -> None:
        ok = {name for name, hz in rates.items() if hz >= self.p.min_rate_hz}
        for source, name in ALTITUDE_MESSAGES.items():
            if name in ok:
                self.report.altitude_source = source  # type: ignore[assignment]
                break
        for name in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT"):
            if name in ok:
                self.report.vz_source = name
                break
        if "ATTITUDE" not in ok:
            raise PreflightRefused(self._stream_reason("ATTITUDE"))
        if self.report.altitude_source is None:
            raise PreflightRefused(
                "no altitude: none of " + ", ".join(ALTITUDE_MESSAGES.values()) + " arrives at "
                f">= {self.p.min_rate_hz:g} Hz ({self._rates_text()})"
            )
        if self.report.vz_source is None:
            raise PreflightRefused(self._stream_reason("LOCAL_POSITION_NED"))

    def _rates_text(self) -> str:
        return ", ".join(f"{k} {v:.1f} Hz" for k, v in self.report.obtained_hz.items())

    def _stream_reason(self, name: str) -> str:
        got = self.report.obtained_hz.get(name, 0.0)
        asked = self.report.request_result.get(name, "not asked")
        return f"{name} arrives at {got:.1f} Hz (request: {asked}; need >= {self.p.min_rate_hz:g})"

    # ---- ArduPilot's GCS failsafe ---------------------------------------------------------
    async def check_gcs_failsafe(self, own_system: int) -> None:
        """ArduPilot's FS_GCS counts only HEARTBEATs from MAV_GCS_SYSID (SYSID_MYGCS before
        4.7) and never fires before that system was seen (ArduCopter/events.cpp
        ``failsafe_gcs_check``): say whether it watches this GCS."""
        if self.vehicle.autopilot is not Autopilot.ARDUPILOT:
            return
        setup = self.vehicle.setup
        try:
            enabled = int(await setup.get_param("FS_GCS_ENABLE"))
        except CommandError:
            return
        gcs_sysid = None
        for name in ("MAV_GCS_SYSID", "SYSID_MYGCS"):
            with contextlib.suppress(CommandError):
                gcs_sysid = int(await setup.get_param(name))
                break
        self.report.gcs_failsafe = {"FS_GCS_ENABLE": enabled, "MAV_GCS_SYSID": gcs_sysid}
        if enabled and gcs_sysid != own_system:
            self._event(
                f"ArduPilot's GCS failsafe (FS_GCS_ENABLE={enabled}) watches system "
                f"{gcs_sysid}, not this GCS ({own_system}): it will not fire if this link is "
                f"lost (only GUID_TIMEOUT and the GCS's own guard will). Set MAV_GCS_SYSID="
                f"{own_system} on the vehicle, or link.own_system={gcs_sysid} if no other GCS "
                "uses that id",
                "WARN",
            )

    # ---- origin and health ----------------------------------------------------------------
    def _needs_origin(self) -> bool:
        """ArduPilot with neither an EKF origin nor a GPS that reports itself."""
        if self.vehicle.autopilot is not Autopilot.ARDUPILOT:
            return False
        bus = self.vehicle.raw
        gps = bus.latest("GPS_RAW_INT")
        has_gps = gps is not None and gps.fix_type > mavlink.GPS_FIX_TYPE_NO_GPS
        return not has_gps and bus.latest("GPS_GLOBAL_ORIGIN") is None

    async def set_origin_if_needed(self) -> None:
        """SET_GPS_GLOBAL_ORIGIN when there is no origin and no GPS: at once when GPS_RAW_INT
        cannot be streamed (no GPS driver), else after ``origin_wait_s`` (ArduPilot SITL's GPS
        reports NO_GPS for ~9 s after boot while it probes the receiver)."""
        if not self._needs_origin():
            return
        with contextlib.suppress(CommandError):  # no origin to report: set it below
            await self.vehicle.setup.request_message("GPS_GLOBAL_ORIGIN")
        gps_streams = self.report.request_result.get("GPS_RAW_INT", "").startswith("ACCEPTED")
        wait_s = self.p.origin_wait_s if gps_streams else 0.5
        waited_s = 0.0
        while waited_s < wait_s and self._needs_origin():
            await asyncio.sleep(self._wall(0.5))
            waited_s += 0.5
        if not self._needs_origin():
            return
        ap = self.settings.autopilot
        self.vehicle.setup.set_gps_global_origin(
            ap.home_lat_deg, ap.home_lon_deg, ap.home_alt_amsl_m
        )
        self.report.origin_set = True
        self._event(
            f"no GPS and no EKF origin after {waited_s:g} s: SET_GPS_GLOBAL_ORIGIN "
            f"{ap.home_lat_deg:.6f}, {ap.home_lon_deg:.6f}, {ap.home_alt_amsl_m:.1f} m"
        )

    async def wait_healthy(self, texts: Callable[[], list[str]]) -> None:
        deadline_s = self.p.health_timeout_s
        waited_s = 0.0
        step_s = 0.5
        while True:
            problems = health_problems(
                self.vehicle.raw, self.vehicle.autopilot, self.p.min_battery_percent
            )
            if not problems:
                return
            if waited_s >= deadline_s:
                said = "; ".join(texts()[-3:]) or "no STATUSTEXT"
                raise PreflightRefused(
                    f"estimator/sensors unhealthy after {deadline_s:g} s: "
                    + "; ".join(problems)
                    + f" (vehicle said: {said})"
                )
            await asyncio.sleep(self._wall(step_s))
            waited_s += step_s

    # ---- camera and SLAM ------------------------------------------------------------------
    async def check_frames(self) -> None:
        cam = self.settings.camera
        window_s = self.p.frame_window_s
        before, t0 = self.pump.received, self._vehicle_time_s()
        await asyncio.sleep(self._wall(window_s))
        t1 = self._vehicle_time_s()
        # frames per second of the vehicle's clock: a simulation slowed by a busy machine
        # (or paced, sitl.pacing) sends fewer per wall second but not per vehicle second
        elapsed_s = t1 - t0 if t0 is not None and t1 is not None and t1 > t0 else window_s
        rate = (self.pump.received - before) / elapsed_s
        self.report.frame_rate_hz = rate
        need = self.p.min_frame_rate_fraction * cam.rate_hz
        if rate < need:
            raise PreflightRefused(
                f"frames missing: {rate:.1f} frames/s over {window_s:g} s from the camera "
                f"(expected {cam.rate_hz:g}, need >= {need:.1f}; "
                f"frame counters: {self.pump.reassembler.counters.as_dict()})"
            )

    def _vehicle_time_s(self) -> float | None:
        """The newest ATTITUDE's time_boot_ms [s] (None before one arrived)."""
        msg = self.vehicle.raw.latest("ATTITUDE")
        return None if msg is None else msg.time_boot_ms / 1e3

    def _ground_altitude_m(self) -> float | None:
        source = self.report.altitude_source
        msg = self.vehicle.raw.latest(ALTITUDE_MESSAGES[source]) if source else None
        sample = ALTITUDE_CONVERTERS[source](msg) if msg is not None and source else None
        return None if sample is None else sample.altitude_m

    async def check_slam(self, slam: MetricMonoSlam) -> None:
        rf = await self.pump.next(self._wall(2.0))
        if rf is None:
            raise PreflightRefused("SLAM cannot initialise: no frame arrived")
        q = self._attitude_q()
        if q is None:
            raise PreflightRefused("SLAM cannot initialise: no ATTITUDE for the camera pose")
        image = rf.frame.image
        try:
            ok = slam.initialise(image, rf.frame.t_s, self.init_altitude_m, q)
        except CalibrationError as err:  # frames of another size than the camera file's
            raise PreflightRefused(f"SLAM cannot use these frames: {err}") from None
        self.report.slam_features = int(slam.inlier_mask.sum()) if ok else 0
        contrast = image_contrast(image)
        self.report.image_contrast = contrast
        if not ok:
            if contrast < self.p.min_contrast:
                raise PreflightRefused(
                    f"SLAM cannot initialise: the camera image has no texture (contrast "
                    f"{contrast:.1f} < {self.p.min_contrast:g} grey levels, no ground-plane "
                    f"features; a textureless floor, dark, or a covered lens)"
                )
            self.report.notes.append(
                f"on the ground the downward camera is too close for ORB features; texture "
                f"contrast {contrast:.1f} grey levels: SLAM initialises at "
                f"{self.init_altitude_m:g} m after take-off"
            )
        z = self._ground_altitude_m()
        limit = self.p.max_ground_altitude_m
        if z is None or not math.isfinite(z) or abs(z) > limit:
            raise PreflightRefused(
                f"SLAM scale implausible: the altimeter ({self.report.altitude_source}) reads "
                f"{z} m on the ground (|y_r| must be <= {limit:g} m, it sets SLAM's scale)"
            )
        rng_msg = self.vehicle.raw.latest("DISTANCE_SENSOR")
        rng = distance_sensor(rng_msg) if rng_msg is not None else None
        if rng is not None and abs(rng.distance_m - z) > limit:
            self.report.notes.append(
                f"range sensor {rng.distance_m:.2f} m vs altimeter {z:.2f} m on the ground"
            )

    async def run(self, slam: MetricMonoSlam, texts: Callable[[], list[str]]) -> PreflightReport:
        await self.request_streams()
        self.check_link_budget()
        self.start_watch()
        await self.set_origin_if_needed()
        await self.check_gcs_failsafe(self.settings.link.own_system)
        await self.wait_healthy(texts)
        self.choose_sources(await self.measure_rates(self.p.stream_window_s))
        self.check_rate_fractions()
        self._event(
            f"streams: {self._rates_text()}; altitude from {self.report.altitude_source} "
            f"({ALTITUDE_MESSAGES[self.report.altitude_source]}), vertical speed from "  # type: ignore[index]
            + (
                "the SLAM altitude's rate (preflight.vertical_speed: vision)"
                if self.p.vertical_speed == "vision"
                else f"{self.report.vz_source}"
            )
        )
        await self.check_frames()
        await self.check_slam(slam)
        await self.hold_rates()
        self._event(
            f"preflight ok: frames {self.report.frame_rate_hz:.1f} /s, "
            f"{self.report.slam_features} SLAM features, image contrast "
            f"{self.report.image_contrast:.1f}" + "".join(f"; {n}" for n in self.report.notes)
        )
        return self.report
