"""``gcs fly``: fly a scenario of :mod:`gcs.app.scenario_flights` (bebop-hover by default, or
table-pass) on the built-in SITL or a vehicle, and report.

Each run writes into ``<record.directory>/<timestamp>-<controller>-s<seed>/``: the MAVLink
``flight.tlog`` (everything sent and received), ``flight.csv`` (the flight-log contract),
``flight.rrd`` (rerun), ``summary.json`` and ``report.md`` with PNG plots.
"""

from __future__ import annotations

import asyncio
import json
import math
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar, cast

import numpy as np
import yaml

from core.camera.model import CameraModel
from core.mavlink.urls import parse_url
from core.settings import Settings
from gcs.app.builtin_sitl import BuiltinSitl, free_udp_port
from gcs.app.camera_link import CameraLink
from gcs.app.flight_console import FlightConsole
from gcs.app.flight_data import FlightLog, FlightResult, Plan
from gcs.app.flight_metrics import trajectory_error
from gcs.app.mission import Mission, MissionError
from gcs.app.scenario_flights import ScenarioFlight, front_gate, scenario_flight
from gcs.app.stream_rates import changes_as_dicts
from gcs.app.vehicle_clock import VehicleClock
from gcs.frames.open_video import open_video
from gcs.frames.video_source import VideoSourceError
from gcs.link import connect
from gcs.link.api import Vehicle
from gcs.link.budget import IMAGE_STREAM_BYTES_PER_S, serial_bytes_per_s
from gcs.link.connection import LinkError, PacketTap
from gcs.link.tlog import TlogWriter
from gcs.link.transport import TransportError
from gcs.record.command_quality import command_quality, inner_loop_bandwidth_hz
from gcs.record.flight_log import FlightLogWriter
from gcs.record.frame_file import FRAME_FILE, FrameFileWriter, without_image_chunks
from gcs.record.report import FlightSeries, write_report
from gcs.record.tlog_notes import TlogNotes
from gcs.slam.slam import MetricMonoSlam
from gcs.viz.rerun_view import FlightView
from gcs.viz.scene import Scene

SETTINGS_FILE = "gcs-config.yaml"  # the settings of the flight, beside its records
SITL_STARTUP_S = 90.0
"""Heartbeat wait for the built-in SITL [s]: a cold start takes 3-10 s on a quiet machine,
over 30 s at load average 14 on two cores (issue 23)."""
SUMMARY_KEYS = (
    *("rmse", "rmse_against", "rmse_vs_slam", "max_error", "climb_m", "precision", "recall"),
    *("slam_ate", "landed", "cmd_tv_m_s2", "cmd_clamp_s", "cmd_hf_rms_m_s"),
)
Metrics = Mapping[str, float | int | bool | str]
REPORT_COLUMNS = ("z_ref", "alt", "z_vision", "truth_z", "delta_true", "fault_flag", "vz_cmd")


@dataclass(frozen=True, slots=True)
class FlyRequest:
    controller: str
    seed: int
    url: str | None = None  # None: start the built-in SITL
    video: str | None = None  # see resolve_video
    sitl_urls: tuple[str, ...] = ()  # start the built-in SITL on these links anyway (proxy)
    scenario: str = "bebop-hover"
    case: str = "6.3"  # the table-pass case (thesis 5.3 or 6.3)
    arm: bool = True  # False: preflight only (a vehicle at --url is armed on --arm only)
    camera_url: str | None = None  # the camera component on its own MAVLink link
    echo: bool = True  # print the live status line and STATUSTEXTs


T = TypeVar("T")
R = TypeVar("R", bound=Mapping[str, object])
MAVLINK_IMAGES = "mavlink"
DISCOVER = "discover"


def with_sitl_video(
    settings: Settings, video: str | None, mavlink_images: bool = False
) -> Settings:
    """The built-in SITL's settings for ``--video``: ``udp://[HOST]:PORT`` makes its camera
    send RTP to that port on loopback, ``discover`` to a free port it announces; either way
    instead of the MAVLink image stream (as a companion camera would), unless
    ``mavlink_images`` says to send both."""
    if video is None or not (video.startswith("udp://") or video == DISCOVER):
        return settings
    port = video.rpartition(":")[2] if video != DISCOVER else str(free_udp_port())
    update = {"rtp_url": f"udp://127.0.0.1:{port}", "mavlink_images": mavlink_images}
    camera = settings.camera.model_copy(update=update)
    return settings.model_copy(update={"camera": camera})


async def resolve_video(vehicle: Vehicle, req: FlyRequest, builtin: bool) -> str | None:
    """The video spec to take frames from, None for the MAVLink image stream.

    ``--video mavlink``: the image stream; ``--video discover``: the stream the vehicle's
    camera announces (camera protocol v2), an error if none does; no ``--video`` on an
    external vehicle: the announced stream if there is one, else the image stream; any
    other value is opened as given (see :func:`gcs.frames.open_video.open_video`).
    """
    if req.video == MAVLINK_IMAGES or (req.video is None and builtin):
        return None
    if req.video not in (None, DISCOVER):
        return req.video
    info = await vehicle.cameras.video_stream()
    spec = None if info is None else info.video_spec
    if spec is None and req.video == DISCOVER:
        found = "no camera component announced itself" if info is None else f"uri {info.uri!r}"
        raise VideoSourceError(f"--video discover: no video stream to open ({found})")
    return spec


def jsonable(value: T) -> T | None:
    """``value``, None for a non-finite float (JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_safe(result: R) -> R:
    """``result`` with every non-finite float value None."""
    return cast(R, {k: jsonable(v) for k, v in result.items()})


async def fly_once(
    settings: Settings,
    req: FlyRequest,
    run_dir: Path,
    on_log: Callable[[FlightLog], None] | None = None,
) -> FlightResult:
    """Fly one mission and write its records; returns the run's JSON entry. ``on_log``
    gets the mission's log of a completed flight (benchmarks: per-frame timings)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    scenario = scenario_flight(req.scenario, req.case)
    settings = scenario.vehicle_settings(settings, req.controller)
    if req.url is None or req.sitl_urls:  # the built-in SITL: no router asks for rates
        settings = settings.model_copy(
            update={"preflight": settings.preflight.model_copy(update={"stream_hold_s": 0.0})}
        )
    flown = settings.model_dump(mode="json", exclude={"link": {"signing_key_hex"}})  # no secret
    (run_dir / SETTINGS_FILE).write_text(  # what `gcs replay` reruns the flight with
        yaml.safe_dump(flown, sort_keys=False), encoding="utf-8"
    )
    sitl: BuiltinSitl | None = None  # started in the try below: always stopped
    url = req.url
    builtin = url is None or bool(req.sitl_urls)
    # the built-in SITL's pace is known; a firmware's is observed (its speedup or lock-step
    # falls behind the request on a busy machine)
    known_rate = settings.clock.speed_factor if builtin else None
    rate = known_rate or 1.0
    if builtin:
        settings = with_sitl_video(settings, req.video)
    elif settings.clock.gcs_latency_s is not None:  # FRAME_ACK is for the built-in SITL only
        clock_settings = settings.clock.model_copy(update={"gcs_latency_s": None})
        settings = settings.model_copy(update={"clock": clock_settings})
    files = {
        name: str(run_dir / f"flight.{ext}")
        for name, ext in (("tlog", "tlog"), ("csv", "csv"), ("rrd", "rrd"))
    }
    files["report"] = str(run_dir / "report.md")
    files["log"] = str(run_dir / "gcs.log")
    console = FlightConsole(Path(files["log"]), echo=req.echo)
    tlog = TlogWriter(files["tlog"])
    tap: PacketTap = tlog.write
    frame_file: FrameFileWriter | None = None
    if settings.record.images == "side_file":  # frames beside the .tlog, not inside it
        files["frames"] = str(run_dir / FRAME_FILE)
        frame_file = FrameFileWriter(Path(files["frames"]))
        tap = without_image_chunks(tlog.write)
    csv = FlightLogWriter(files["csv"])
    clock = VehicleClock(known_rate)
    plan = scenario.plan(settings)
    outer = scenario.outer_loop(settings, req.controller, req.seed)
    slam = flight_slam(settings)
    camera = slam.frame_camera  # the frames' (the SLAM may track at a pyramid level)
    scene = Scene.from_settings(settings, camera)
    view = FlightView(settings.rerun, Path(files["rrd"]), run_dir.name, scene)
    error: str | None = None
    events: list[str] = []  # before the mission's own events

    def event(text: str, level: str = "INFO") -> None:
        events.append(text)
        console.event(text, level)

    vehicle = None
    camera_link: CameraLink | None = None
    source = None
    mission: Mission | None = None
    try:
        if builtin:
            sitl = await BuiltinSitl.start(settings, req.seed, run_dir, urls=req.sitl_urls)
            url = url or sitl.gcs_url
        if camera.lens is None and req.url is not None:
            event(
                f"camera not calibrated: SLAM assumes an ideal {camera.hfov_deg:g} deg pinhole, "
                "so a real lens skews its metric scale (gcs calibrate; slam.camera_file)",
                "WARN",
            )
        link = settings.link
        if sitl is not None:  # the simulator process needs a few seconds to start (imports)
            startup_s = max(link.heartbeat_timeout_s, SITL_STARTUP_S)
            link = link.model_copy(update={"heartbeat_timeout_s": startup_s})
        vehicle = await connect(
            link,
            url,
            tap=tap,
            setpoint_rate_hz=settings.safety.setpoint_rate_hz * rate,
        )
        console.event(f"connected to {url} ({vehicle.autopilot.name})")
        vehicle.truth.origin = settings.autopilot.home  # not HOME_POSITION: moves at arming
        if req.camera_url is not None:
            camera_link = await CameraLink.open(req.camera_url, settings.link, vehicle.raw, tap)
            console.event(f"camera link on {req.camera_url}")
        video = await resolve_video(vehicle, req, sitl is not None)
        link_url = parse_url(str(url))
        if video is None and link_url.scheme == "serial":
            raise VideoSourceError(
                f"the MAVLink image stream is refused on the serial link {url}: it needs "
                f"~{IMAGE_STREAM_BYTES_PER_S / 1e3:.0f} kB/s, a UART at {link_url.baud} baud "
                f"carries {serial_bytes_per_s(link_url.baud) / 1e3:.1f} kB/s; give --video (a "
                "local camera: device index or path; RTP from the camera: udp://:PORT)"
            )
        if video is not None:
            event(f"frames from {video}")
        source = None if video is None else open_video(video, clock.now, rate, grayscale=True)
        frames = None if source is None else source.frames()
        notes = TlogNotes(tlog, settings.link.own_system, frame_file=frame_file)
        mission = Mission(
            vehicle,
            settings,
            plan,
            outer,
            slam,
            clock,
            csv,
            view,
            frames,
            notes,
            front_gate(outer),
            console=console,
            arm=req.arm,
        )
        await mission.run()
    except (MissionError, LinkError, TransportError, VideoSourceError) as err:
        error = str(err)
        console.event(error, "ERROR")
    except Exception as err:  # a fault of the GCS itself: the vehicle has landed, keep the data
        error = f"{type(err).__name__}: {err}"
        console.event(f"unexpected error: {error}\n{traceback.format_exc().rstrip()}", "ERROR")
    finally:
        if camera_link is not None:
            await camera_link.close()
        if vehicle is not None:
            await vehicle.close()
        console.close()
        csv.close()
        tlog.close()
        if frame_file is not None:
            frame_file.close()
        view.close()
        if sitl is not None:
            await sitl.stop()
    result: FlightResult = {
        "scenario": scenario.label,
        "controller": req.controller,
        "seed": req.seed,
        "files": files,
        # sequence gaps of the vehicle's packets as received (mavloss on the .tlog says the same)
        "link_lost_packets": vehicle.stats.seq_lost if vehicle is not None else None,
        "slam_refine_singular": slam.refine_singular,  # keyframe refines cut short, not raised
    }
    if source is not None and hasattr(source, "counters"):
        result["video_counters"] = source.counters  # an RTP source's
    log = mission.log if mission is not None else None
    if error is not None and log is not None and log.armed:
        log.events.append(f"t={clock.now():.2f} s: flight ended by an error: {error}")
    if log is None or (error is not None and not log.armed):
        result.update(
            {
                "rmse": math.nan,
                "precision": math.nan,
                "recall": math.nan,
                "slam_ate": math.nan,
                "armed": False,
                "landed": None,  # it never flew: neither landed nor lost
                "error": error,
                "events": events + (mission.log.events if mission is not None else []),
                "preflight": mission.log.preflight if mission is not None else None,
            }
        )
    elif not log.armed:
        result.update(
            {
                "landed": None,
                "preflight": log.preflight,
                "events": events + log.events,
                "armed": False,
            }
        )
    else:  # it flew, to the end or until an error (then landed by the mission)
        assert mission is not None  # log came from it
        if on_log is not None and error is None:
            on_log(log)
        front_frames = mission.front.frames if mission.front is not None else None
        result.update(flight_scores(scenario, log, plan, front_frames, events, settings))
        result["preflight"] = log.preflight
        if error is not None:
            result["error"] = error
        write_flight_report(Path(files["report"]), f"gcs fly: {result['scenario']}", result, log)
    result["files"] = {name: path for name, path in files.items() if Path(path).exists()}
    result = json_safe(result)  # it names only the files the run wrote (no .rrd under --rerun off)
    (run_dir / "summary.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    return result


def flight_slam(settings: Settings) -> MetricMonoSlam:
    """The SLAM of a flight, with the camera of ``settings`` (its lens: ``slam.camera_file``)."""
    camera = CameraModel.from_settings(settings.camera, settings.slam.camera_file)
    return MetricMonoSlam(camera, settings.slam)


def flight_scores(
    scenario: ScenarioFlight,
    log: FlightLog,
    plan: Plan,
    front_frames: int | None = None,
    events: Sequence[str] = (),
    settings: Settings | None = None,
) -> FlightResult:
    """The scenario's scores, the command's quality (with ``settings``: the guard's clamp and
    the inner loop's gains), SLAM trajectory error, latency and counts of one flight;
    ``events`` (frame source, calibration) come before the mission's own."""
    traj = trajectory_error(*log.positions())
    return {
        **scenario.scores(log, plan),
        # cmd_* figures, one set per scored window (their keys depend on the scenario)
        **cast(
            FlightResult,
            {} if settings is None else command_scores(scenario, log, plan, settings),
        ),
        "slam_ate": traj.ate_m,
        "slam_ate_against": log.truth_source if math.isfinite(traj.ate_m) else None,
        "slam_ate_fraction": traj.ate_fraction,
        "slam_rpe": traj.rpe_m,
        "slam_z_rmse": traj.z_rmse_m,
        "slam_scale": log.slam_scale,
        "landed": log.landed,
        "landed_by": log.landed_by,
        "median_latency_ms": log.timing.percentile("latency_ms", 50.0),
        "p95_latency_ms": log.timing.percentile("latency_ms", 95.0),
        "median_capture_latency_ms": log.timing.percentile("capture_latency_ms", 50.0),
        "p95_capture_latency_ms": log.timing.percentile("capture_latency_ms", 95.0),
        "slam_track_median_ms": log.slam_track.percentile("slam_track_ms", 50.0),
        "slam_lost_frames": log.slam_lost_frames,
        "step_errors": log.step_errors,  # vision-step exceptions (held as vision lost) -> times
        "stream_changes": changes_as_dicts(log.stream_changes),
        "front_camera_frames": front_frames,
        "steps": len(log.rows),
        "events": [*events, *log.events],
    }


def command_scores(
    scenario: ScenarioFlight, log: FlightLog, plan: Plan, settings: Settings
) -> dict[str, float]:
    """:mod:`gcs.record.command_quality` of the sent v_z in each of the scenario's windows (the
    law's ``vz_cmd`` through the guard's clamp, as the guard sends it while flying)."""
    clamp = settings.safety.max_vz_m_s
    t, vz = log.rows.column("t"), np.clip(log.rows.column("vz_cmd"), -clamp, clamp)
    bandwidth = inner_loop_bandwidth_hz(settings.inner_loop.kp_vz, settings.inner_loop.ki_vz)
    out: dict[str, float] = {"cmd_bandwidth_hz": bandwidth}
    for prefix, mask in scenario.command_windows(log, plan).items():
        q = command_quality(t[mask], vz[mask], clamp, bandwidth)
        out |= q.as_dict(prefix)
    return out


def write_flight_report(
    path: Path, title: str, result: Mapping[str, object], log: FlightLog
) -> None:
    """report.md + PNG of one flight: ``result`` holds controller, seed and the scores."""
    label = f"{result['controller']}-s{result['seed']}"
    series = FlightSeries(
        label,
        log.rows.column("t"),
        {c: log.rows.column(c) for c in REPORT_COLUMNS},
        cast(Metrics, {k: result[k] for k in SUMMARY_KEYS if k in result}),
    )
    write_report(
        path, f"{title}, {result['controller']}, seed {result['seed']}", [series], log.events
    )


def run_dir_for(settings: Settings, req: FlyRequest) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path(settings.record.directory) / f"{stamp}-{req.controller}-s{req.seed}"


def fly_all(settings: Settings, requests: list[FlyRequest]) -> list[FlightResult]:
    """Fly the requests one after the other (each in its own run directory)."""
    return [asyncio.run(fly_once(settings, r, run_dir_for(settings, r))) for r in requests]
