"""One ``gcs replay``: read the flight's settings and summary beside its .tlog, replay it, and
write flight.csv, summary.json and report.md (the report of ``gcs fly``) into a directory."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from core.settings import load_settings
from gcs.app.fly import SETTINGS_FILE, flight_scores, jsonable, write_flight_report
from gcs.app.scenario_flights import front_gate, scenario_flight
from gcs.record.flight_log import FlightLogWriter
from gcs.record.frame_file import FRAME_FILE, FrameFileError, FrameFileReader
from gcs.replay.replay import FlightReplay, ReplayError, ReplayIds
from gcs.replay.truth import MOCAP_MESSAGES, TruthTrack, mocap_from_tlog, truth_from_csv

REPRODUCE_TOLERANCE = 1e-6
"""[m/s, rad/s]: the recorded setpoint is float32; the same inputs give the same float64
command, so its float32 rounding must equal the recorded one (1e-6 leaves room for nothing
but that rounding at the guard's limits, < 5e-7 of 4 m/s)."""


@dataclass(frozen=True, slots=True)
class ReplayRequest:
    """What to replay; None: what the recorded flight used (its summary.json and settings)."""

    tlog: Path
    out_dir: Path
    controller: str | None = None
    detector: str | None = None
    seed: int | None = None
    config: Path | None = None
    truth: str | None = None  # None/"sim", "ATT_POS_MOCAP", "VISION_POSITION_ESTIMATE", a CSV


def _recorded_summary(tlog: Path) -> dict[str, Any]:
    path = tlog.parent / "summary.json"
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except ValueError as err:
        raise ReplayError(f"{path}: not a gcs fly summary ({err})") from None


def _truth(req: ReplayRequest, vehicle_system: int) -> TruthTrack | None:
    if req.truth in (None, "sim"):
        return None
    if req.truth in MOCAP_MESSAGES:
        return mocap_from_tlog(req.tlog, req.truth, vehicle_system)
    return truth_from_csv(Path(req.truth))


def replay(req: ReplayRequest) -> dict[str, Any]:
    """Replay ``req.tlog``; returns the run's JSON entry (also written as summary.json)."""
    from pymavlink import mavutil

    from plugins.detectors import DETECTORS

    if not req.tlog.is_file():
        raise ReplayError(f"{req.tlog}: no such file")
    recorded = _recorded_summary(req.tlog)
    config = req.config
    if config is None and (req.tlog.parent / SETTINGS_FILE).is_file():
        config = req.tlog.parent / SETTINGS_FILE
    settings = load_settings(config)
    name, _, case = str(recorded.get("scenario", "bebop-hover")).partition("/")
    scenario = scenario_flight(name, case or "6.3")
    controller = req.controller or recorded.get("controller")
    if controller is None:
        raise ReplayError(f"no summary.json beside {req.tlog}: name the law with --controller")
    if controller not in scenario.controllers():
        raise ReplayError(
            f"unknown controller {controller!r} for {scenario.label}; "
            f"choose from: {', '.join(scenario.controllers())}"
        )
    seed = req.seed if req.seed is not None else int(recorded.get("seed", settings.seed))
    settings = scenario.vehicle_settings(settings, controller)
    outer = scenario.outer_loop(settings, controller, seed)
    if front_gate(outer) is not None:
        raise ReplayError(f"{controller!r} reads the forward camera, which replay does not feed")
    if req.detector is not None:
        outer.detector = DETECTORS.create(req.detector)
    ids = ReplayIds.from_settings(settings)
    truth = _truth(req, ids.vehicle[0])
    req.out_dir.mkdir(parents=True, exist_ok=True)
    files = {"csv": str(req.out_dir / "flight.csv"), "report": str(req.out_dir / "report.md")}
    plan = scenario.plan(settings)
    with FlightLogWriter(files["csv"]) as csv:
        run = FlightReplay(settings, plan, outer, ids, csv, truth, REPRODUCE_TOLERANCE)
        run.frame_file = FrameFileReader(req.tlog.parent / FRAME_FILE)
        try:
            conn = mavutil.mavlink_connection(str(req.tlog), dialect="ardupilotmega")
        except Exception as err:  # pymavlink raises bare Exceptions for unreadable files
            raise ReplayError(f"{req.tlog}: cannot open as a MAVLink log: {err}") from None
        try:
            while (msg := conn.recv_match()) is not None:
                if msg.get_type() != "BAD_DATA":
                    run.feed(msg)
        except FrameFileError as err:  # the .tlog points into a missing or cut side file
            raise ReplayError(str(err)) from None
        finally:
            conn.close()
    if run.notes == 0:
        raise ReplayError(
            f"{req.tlog}: no FRAME_IN notes (recorded by an older gcs fly, or not by gcs fly): "
            "which frames the flight processed is unknown"
        )
    same_law = controller == recorded.get("controller") and req.detector is None
    m = run.match
    result: dict[str, Any] = {
        "scenario": scenario.label,
        "controller": controller,
        "detector": req.detector,
        "seed": seed,
        "replay_of": str(req.tlog),
        "files": files,
        "replay": {
            "frames_processed": run.notes,
            "frames_from_side_file": run.side_file_frames,
            "unmatched_inputs": run.unmatched_inputs,
            "setpoints_compared": m.compared,
            "setpoints_differing": m.differing,
            "max_abs_setpoint_diff": m.max_abs_diff,
            "tolerance": m.tolerance,
            "reproduces_recording": same_law and m.compared > 0 and m.differing == 0,
            "open_loop": not same_law,
            # frames of a video source, recorded as JPEG: the replay is close, not exact
            "frames_recorded_as_jpeg": run.recorded_video_frames,
        },
    }
    result.update(flight_scores(scenario, run.log, plan, settings=settings))
    title = f"gcs replay of {req.tlog.name}: {scenario.label}"
    if not same_law:
        run.log.events.append(
            "open loop: the vehicle's motion (and so the height error) is the recorded "
            f"flight's ({recorded.get('controller', 'unknown law')}); commands and detection "
            "are the replayed law's"
        )
    write_flight_report(Path(files["report"]), title, result, run.log)
    result = {k: jsonable(v) for k, v in result.items()}
    (req.out_dir / "summary.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    return result
