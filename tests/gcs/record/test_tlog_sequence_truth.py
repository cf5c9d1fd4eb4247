"""The .tlog's sequence numbers (GCS notes, sent packets, every vehicle component), and the
scoring truth: labels without truth, motion capture from a .tlog or a CSV."""

from __future__ import annotations

import asyncio
import math
import socket
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.app.flight_metrics import NO_TRUTH, altitude_scores
from gcs.link.connection import MavlinkConnection
from gcs.link.tlog import TlogWriter
from gcs.record.columns import Columns
from gcs.record.tlog_notes import FRAME_NOTE, NOTES_COMPONENT, TlogNotes
from gcs.replay.truth import TruthError, mocap_from_tlog, truth_from_csv
from tests.support.ports import free_port

IDS = {"target_system": 1, "target_component": 1, "own_system": 255, "own_component": 190}


def _read(path: Path) -> list:
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    out = []
    while (m := log.recv_match()) is not None:
        if m.get_type() != "BAD_DATA":
            out.append(m)
    return out


def test_notes_come_from_their_own_component_numbered_consecutively(tmp_path: Path) -> None:
    path = tmp_path / "n.tlog"
    with TlogWriter(path) as tlog:
        notes = TlogNotes(tlog, system=255)
        for k in range(300):  # past a seq wrap
            notes.frame_taken(0.1 * k, 0.1 * k - 0.02, 0.1 * k - 0.01, None, 0.1 * k + 0.03)
            notes.write(0.1 * k, {"z_ref": 0.5, "z_vision": 0.49, "alt": 1.0})
    msgs = _read(path)
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in msgs} == {(255, NOTES_COMPONENT)}
    assert [m.get_seq() for m in msgs] == [k % 256 for k in range(len(msgs))]
    frame = msgs[3]
    assert frame.get_type() == "DEBUG_FLOAT_ARRAY" and frame.name == FRAME_NOTE
    assert frame.time_usec == 100_000
    np.testing.assert_allclose(frame.data[:5], [-0.02, -0.01, np.nan, 0.03, np.nan], atol=1e-7)


def test_link_numbers_only_sent_packets_and_counts_gaps_of_every_vehicle_component() -> None:
    port = free_port()
    tapped: list[bytes] = []

    async def main() -> MavlinkConnection:
        conn = await MavlinkConnection.open(f"udpin://127.0.0.1:{port}", heartbeat=False, **IDS)
        conn.add_tap(lambda packet, _t: tapped.append(packet))
        assert not conn.send(conn.mav.heartbeat_encode(6, 8, 0, 0, 4))  # no peer yet
        assert conn.mav.seq == 0 and conn.stats.send_dropped == 1
        vehicle = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        camera = mav.MAVLink(None, srcSystem=1, srcComponent=100)
        other = mav.MAVLink(None, srcSystem=7, srcComponent=1)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for seq in (0, 1, 2, 5, 6):  # 3 and 4 lost
                vehicle.seq = seq
                s.sendto(
                    vehicle.heartbeat_encode(2, 12, 0, 0, 4).pack(vehicle), ("127.0.0.1", port)
                )
            for seq in (10, 12):  # a component the link ignores: recorded, 11 lost
                camera.seq = seq
                s.sendto(camera.heartbeat_encode(30, 8, 0, 0, 4).pack(camera), ("127.0.0.1", port))
            s.sendto(other.heartbeat_encode(2, 12, 0, 0, 4).pack(other), ("127.0.0.1", port))
            for _ in range(100):
                await asyncio.sleep(0.01)
                if conn.stats.packets_received == 8:
                    break
        assert conn.send(conn.mav.heartbeat_encode(6, 8, 0, 0, 4))
        await conn.close()
        return conn

    conn = asyncio.run(main())
    assert conn.stats.seq_lost == 3
    assert conn.mav.seq == 1
    senders = [(p[5], p[6]) for p in tapped]  # MAVLink 2 header: sysid, compid
    assert senders.count((1, 1)) == 5 and senders.count((1, 100)) == 2
    assert (7, 1) not in senders  # another system is not recorded
    assert senders.count((255, 190)) == 1 and tapped[-1][4] == 0  # sent with seq 0


def _rows(truth: bool) -> Columns:
    rows = Columns(("t", "z_ref", "z_vision", "truth_z", "fault_flag", "delta_true"))
    for k in range(100):
        rows.append(
            {
                "t": 0.1 * k,
                "z_ref": 0.5,
                "z_vision": 0.52,
                "truth_z": 0.45 if truth else None,
                "fault_flag": 0.0,
            }
        )
    return rows


def test_scores_name_what_they_are_measured_against() -> None:
    with_truth = altitude_scores(_rows(True), 2.0, 0.05, "motion capture CSV m.csv")
    assert with_truth["rmse"] == pytest.approx(0.05)
    assert with_truth["rmse_against"] == "motion capture CSV m.csv"
    assert "rmse_vs_slam" not in with_truth
    without = altitude_scores(_rows(False), 2.0, 0.05, "simulator (SIM_STATE)")
    assert math.isnan(without["rmse"]) and math.isnan(without["max_error"])
    assert without["rmse_vs_slam"] == pytest.approx(0.02)
    assert without["rmse_against"] == NO_TRUTH


def test_motion_capture_in_the_tlog_is_truth_on_the_vehicle_clock(tmp_path: Path) -> None:
    path = tmp_path / "mocap.tlog"
    wall0 = 1_700_000_000.0
    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    mocap = mav.MAVLink(None, srcSystem=1, srcComponent=197)
    with TlogWriter(path) as tlog:
        for k in range(50):
            t_boot = 100.0 + 0.02 * k
            att = veh.attitude_encode(round(t_boot * 1e3), 0, 0, 0, 0, 0, 0)
            tlog.write(bytes(att.pack(veh)), wall0 + 0.02 * k)
            veh.seq += 1
            q = [1.0, 0.0, 0.0, 0.0]
            pos = mocap.att_pos_mocap_encode(0, q, 0.1 * k, 0.2, -0.5 - 0.01 * k)
            tlog.write(bytes(pos.pack(mocap)), wall0 + 0.02 * k + 0.005)
            mocap.seq += 1
    track = mocap_from_tlog(path, "ATT_POS_MOCAP", vehicle_system=1)
    assert track.label == "motion capture (ATT_POS_MOCAP in the .tlog)"
    np.testing.assert_allclose(track.t_s[:3], [100.005, 100.025, 100.045], atol=1e-5)
    truth = track.at(100.025)
    assert truth is not None
    np.testing.assert_allclose(truth.pos_m, [0.1, -0.2, 0.51], atol=1e-5)  # NED -> z up
    assert track.at(99.0) is None
    with pytest.raises(TruthError, match="no VISION_POSITION_ESTIMATE"):
        mocap_from_tlog(path, "VISION_POSITION_ESTIMATE", vehicle_system=1)


def test_truth_csv_is_checked(tmp_path: Path) -> None:
    good = tmp_path / "good.csv"
    good.write_text("t,x,y,z\n0,0,0,0.5\n1,0,0,0.7\n", encoding="utf-8")
    truth = truth_from_csv(good).at(0.5)
    assert truth is not None and truth.pos_m[2] == pytest.approx(0.6)
    bad = tmp_path / "bad.csv"
    bad.write_text("time,x,y,z\n0,0,0,0.5\n", encoding="utf-8")
    with pytest.raises(TruthError, match="missing t"):
        truth_from_csv(bad)
    with pytest.raises(TruthError, match="fewer than 2"):
        (tmp_path / "one.csv").write_text("t,x,y,z\n0,0,0,0.5\n", encoding="utf-8")
        truth_from_csv(tmp_path / "one.csv")


def test_video_frames_are_recorded_for_replay(tmp_path: Path) -> None:
    """A video source's frames are not in the .tlog by themselves: the notes record them as
    the image protocol (JPEG), and the replay takes them as frames."""
    from core.settings import load_settings
    from gcs.app.scenario_flights import scenario_flight
    from gcs.record.flight_log import FlightLogWriter
    from gcs.replay.replay import FlightReplay, ReplayIds

    image = np.random.default_rng(3).integers(0, 255, (120, 160), dtype=np.uint8)
    path = tmp_path / "video.tlog"
    with TlogWriter(path) as tlog:
        notes = TlogNotes(tlog, system=246)
        notes.frame_image(12.5, 7, image)
        notes.frame_taken(12.5, None, None, None)
    settings = load_settings(overrides={"link.own_system": 246})
    scenario = scenario_flight("bebop-hover")
    with FlightLogWriter(tmp_path / "r.csv") as csv:
        replay = FlightReplay(
            settings,
            scenario.plan(settings),
            scenario.outer_loop(settings, "pd", 0),
            ReplayIds.from_settings(settings),
            csv,
        )
        for msg in _read(path):
            replay.feed(msg)
    assert replay.recorded_video_frames == 1 and replay.notes == 1
    frame = replay.frames[-1]
    assert frame.t_s == pytest.approx(12.5) and frame.seq == 7
    assert np.abs(frame.image.astype(int) - image.astype(int)).mean() < 6.0  # JPEG q95
