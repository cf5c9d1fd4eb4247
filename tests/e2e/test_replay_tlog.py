"""A real ``gcs fly`` .tlog read by standard tools and replayed by ``gcs replay``.

One short bebop-hover flight on the built-in SITL over loopback UDP (PD, seed 3). Then:
pymavlink's own ``mavloss`` and ``mavlogdump`` tools on its .tlog, a MAVExplorer-style graph of
the GCS's NAMED_VALUE_FLOAT signals (pymavlink's expression evaluator, as mavgraph/MAVExplorer
use it), and ``gcs replay``: the same law reproduces every recorded setpoint, twice the same,
another law reruns open loop with the same report, motion-capture truth relabels the scores.
"""

from __future__ import annotations

import asyncio
import re
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from pymavlink import mavutil
from typer.testing import CliRunner

from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once
from gcs.record.tlog_notes import NOTES_COMPONENT
from gcs.replay.run import ReplayRequest, replay
from lab.cli import app
from tests.support.flight_settings import flight_settings

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

SEED = 3
CONTROLLER = "pd"
SAME_COLUMNS = ("t", "z_ref", "vz_cmd", "alt", "vz", "z_vision", "x", "y", "fault_flag", "j")
"""Flight-log columns a replay must reproduce exactly (truth is only sampled for scoring)."""


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> dict:
    settings = flight_settings({"scenario.duration_s": 12.0})
    run_dir = tmp_path_factory.mktemp("fly") / "run"
    result = asyncio.run(fly_once(settings, FlyRequest(CONTROLLER, SEED), run_dir))
    assert result.get("error") is None, result.get("error")
    return result


def _tool(name: str, *args: str) -> str:
    """Run one of pymavlink's installed tools (``mavloss.py``...) and return its stdout."""
    script = Path(sys.executable).with_name(name)
    out = subprocess.run(
        [sys.executable, str(script), *args], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


def test_mavloss_sees_no_false_loss(flight: dict) -> None:
    text = _tool("mavloss.py", flight["files"]["tlog"])
    rows = {
        (int(m[1]), int(m[2])): (int(m[3]), int(m[4]))
        for m in re.finditer(r"^\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+[\d.]+%$", text, re.M)
    }
    link = load_settings().link
    own, vehicle = link.own_system, link.target_system
    own_link = (own, link.own_component)
    assert rows[own_link][0] > 100 and rows[own_link][1] == 0, text  # sent by the link
    assert rows[(own, NOTES_COMPONENT)][0] > 100 and rows[(own, NOTES_COMPONENT)][1] == 0, text
    vehicle_lost = sum(lost for (sysid, _), (_, lost) in rows.items() if sysid == vehicle)
    # what mavloss finds in the vehicle's packets is exactly what the link saw missing on
    # arrival (real loss: on a loaded 2-core machine the kernel drops some datagrams)
    assert vehicle_lost == flight["link_lost_packets"], text
    total = sum(n for n, _ in rows.values())
    assert vehicle_lost / (total + vehicle_lost) < 0.05, text


def test_mavlogdump_reads_the_gcs_records(flight: dict) -> None:
    text = _tool(
        "mavlogdump.py", "--types", "NAMED_VALUE_FLOAT,DEBUG_FLOAT_ARRAY", flight["files"]["tlog"]
    )
    steps = len(pd.read_csv(flight["files"]["csv"]))
    assert text.count("name : Z_REF") == steps
    assert text.count("name : FRAME_IN") >= steps


def _graph(tlog: str, expression: str) -> tuple[np.ndarray, np.ndarray]:
    """What pymavlink's mavgraph plots for ``expression``: after every message, the expression
    evaluated on the newest message of each type (its ``all_messages``)."""
    log = mavutil.mavlink_connection(tlog)
    newest: dict[str, object] = {}
    t, v = [], []
    while (msg := log.recv_match()) is not None:
        newest[msg.get_type()] = msg
        value = mavutil.evaluate_expression(expression, newest)
        if value is not None and msg.get_type() == "NAMED_VALUE_FLOAT":
            t.append(msg._timestamp)
            v.append(value)
    return np.asarray(t), np.asarray(v)


def test_mavexplorer_style_graph_of_gcs_signals(flight: dict, tmp_path: Path) -> None:
    csv = pd.read_csv(flight["files"]["csv"])
    fig, ax = plt.subplots()
    for name, column in (("Z_VISION", "z_vision"), ("Z_REF", "z_ref")):
        expression = f'NAMED_VALUE_FLOAT.value{{NAMED_VALUE_FLOAT.name=="{name}"}}'
        t, v = _graph(flight["files"]["tlog"], expression)
        np.testing.assert_allclose(v, csv[column].to_numpy(), atol=1e-6)  # float32 on the wire
        ax.plot(t - t[0], v, label=name)
    ax.legend()
    fig.savefig(tmp_path / "graph.png")
    assert (tmp_path / "graph.png").stat().st_size > 1000


@pytest.fixture(scope="module")
def replays(flight: dict, tmp_path_factory: pytest.TempPathFactory) -> dict:
    tlog = Path(flight["files"]["tlog"])
    out = tmp_path_factory.mktemp("replay")
    return {
        "first": replay(ReplayRequest(tlog, out / "first")),
        "second": replay(ReplayRequest(tlog, out / "second")),
        "ftc1_kf": replay(ReplayRequest(tlog, out / "ftc1_kf", controller="ftc1_kf")),
    }


def test_replay_reproduces_the_recorded_setpoints(flight: dict, replays: dict) -> None:
    rep = replays["first"]["replay"]
    assert rep["unmatched_inputs"] == 0
    assert rep["setpoints_compared"] >= 100 and rep["setpoints_compared"] >= flight["steps"]
    assert rep["setpoints_differing"] == 0 and rep["max_abs_setpoint_diff"] <= 1e-6, rep
    assert rep["reproduces_recording"] is True
    # the scale came from the built-in's DISTANCE_SENSOR, found again by the replay
    assert flight["slam_scale"]["source"] == "distance_sensor"
    assert replays["first"]["slam_scale"] == flight["slam_scale"]
    recorded = pd.read_csv(flight["files"]["csv"])
    replayed = pd.read_csv(replays["first"]["files"]["csv"])
    pd.testing.assert_frame_equal(recorded[list(SAME_COLUMNS)], replayed[list(SAME_COLUMNS)])
    # truth is sampled for scoring only (the newest SIM_STATE before the frame was taken)
    if flight["rmse"] is None:  # a flight the guard landed before the hold was scored
        assert replays["first"]["rmse"] is None
    else:
        assert replays["first"]["rmse"] == pytest.approx(flight["rmse"], rel=0.05)


def test_replay_is_deterministic(replays: dict) -> None:
    first, second = (Path(replays[k]["files"]["csv"]).read_bytes() for k in ("first", "second"))
    assert first == second
    assert replays["first"]["rmse"] == replays["second"]["rmse"]


def test_replay_with_another_controller_is_open_loop_with_the_same_report(
    flight: dict, replays: dict
) -> None:
    r = replays["ftc1_kf"]
    assert r["controller"] == "ftc1_kf" and r["replay"]["open_loop"] is True
    recorded = pd.read_csv(flight["files"]["csv"])
    replayed = pd.read_csv(r["files"]["csv"])
    assert len(replayed) == len(recorded)
    np.testing.assert_array_equal(replayed["z_vision"], recorded["z_vision"])  # same frames
    # another law: FTC 1 with the Kalman detector (its J) instead of PD with the residual's
    assert not np.allclose(replayed["j"], recorded["j"], equal_nan=True)
    report = Path(r["files"]["report"]).read_text(encoding="utf-8")
    assert "ftc1_kf" in report and "open loop" in report and "rmse_against" in report
    for key in ("rmse", "precision", "recall", "slam_ate"):
        assert key in r


def test_replay_scores_against_motion_capture_csv(flight: dict, tmp_path: Path) -> None:
    """A capture CSV 0.5 m higher than the simulator's truth: the RMSE says so and names it."""
    recorded = pd.read_csv(flight["files"]["csv"])
    mocap = pd.DataFrame(
        {"t": recorded["t"], "x": recorded["x"], "y": recorded["y"], "z": recorded["truth_z"]}
    )
    mocap["z"] += 0.5
    path = tmp_path / "vicon.csv"
    mocap.to_csv(path, index=False)
    r = replay(ReplayRequest(Path(flight["files"]["tlog"]), tmp_path / "out", truth=str(path)))
    assert r["rmse_against"] == "motion capture CSV vicon.csv"
    replayed = pd.read_csv(r["files"]["csv"])
    np.testing.assert_allclose(replayed["truth_z"], mocap["z"], atol=1e-9)
    if flight["rmse"] is not None:  # scored when the hold was flown long enough
        assert flight["rmse"] < 0.1 and 0.4 < r["rmse"] < 0.6, (flight["rmse"], r["rmse"])


def test_replay_cli_reports_and_rejects(flight: dict, tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["replay", flight["files"]["tlog"], "--out", str(tmp_path / "a")])
    assert res.exit_code == 0, res.output
    assert "setpoints reproduced" in res.output and "measured against: simulator" in res.output
    res = CliRunner().invoke(app, ["replay", flight["files"]["tlog"], "--controller", "nope"])
    assert res.exit_code == 2 and "unknown controller 'nope'" in res.output
