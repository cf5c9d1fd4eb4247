"""The recording budget (``record.images: side_file``): a real flight on the built-in SITL
whose camera frames go to ``flight.mjpeg`` beside the .tlog (which points to each) instead of
the image stream's packets inside it. The .tlog then carries no image chunks, the side file
the processed frames' JPEGs as received, and ``gcs replay`` reproduces every setpoint from
them; a replay whose side file is missing stops with a clear error."""

from __future__ import annotations

import asyncio
import json
from collections import Counter
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.app.fly import FlyRequest, fly_once
from gcs.record.frame_file import FRAME_FILE
from gcs.record.tlog_notes import FRAME_JPEG_NOTE
from gcs.replay.replay import ReplayError
from gcs.replay.run import ReplayRequest, replay
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.slow


def _kinds(tlog: Path) -> Counter[str]:
    log = mavutil.mavlink_connection(str(tlog))
    out: Counter[str] = Counter()
    while (m := log.recv_match()) is not None:
        kind = m.get_type()
        out[kind] += 1
        if kind == "DEBUG_FLOAT_ARRAY":
            out[m.name.rstrip("\0") if isinstance(m.name, str) else m.name] += 1
    return out


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> dict:
    settings = flight_settings({"scenario.duration_s": 6.0, "record.images": "side_file"})
    run_dir = tmp_path_factory.mktemp("side") / "run"
    asyncio.run(fly_once(settings, FlyRequest("pd", 5, echo=False), run_dir))
    return json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))


def test_the_frames_go_to_the_side_file_not_the_tlog(flight: dict) -> None:
    assert flight.get("error") is None and flight["landed"] is True, flight.get("events")
    files = flight["files"]
    assert Path(files["frames"]).name == FRAME_FILE
    kinds = _kinds(Path(files["tlog"]))
    assert kinds["ENCAPSULATED_DATA"] == 0 and kinds["DATA_TRANSMISSION_HANDSHAKE"] == 0
    assert kinds["CAMERA_TRIGGER"] > 0  # the exposure times stay
    assert kinds[FRAME_JPEG_NOTE] == kinds["FRAME_IN"] > 50  # one pointer per processed frame
    data = Path(files["frames"]).read_bytes()
    assert data.startswith(b"\xff\xd8") and data.count(b"\xff\xd9") >= kinds["FRAME_IN"]


def test_the_replay_from_the_side_file_is_exact(flight: dict, tmp_path: Path) -> None:
    r = replay(ReplayRequest(Path(flight["files"]["tlog"]), tmp_path / "replay"))
    rep = r["replay"]
    assert rep["frames_from_side_file"] == rep["frames_processed"] > 50, rep
    assert rep["unmatched_inputs"] == 0 and rep["setpoints_differing"] == 0, rep
    assert rep["reproduces_recording"] is True


def test_a_missing_side_file_stops_the_replay_with_the_reason(flight: dict, tmp_path: Path) -> None:
    run = Path(flight["files"]["tlog"]).parent
    copy = tmp_path / "run"
    copy.mkdir()
    for name in ("flight.tlog", "summary.json", "gcs-config.yaml"):
        if (run / name).is_file():
            (copy / name).write_bytes((run / name).read_bytes())
    with pytest.raises(ReplayError, match=r"flight\.mjpeg: the \.tlog points to frames in it"):
        replay(ReplayRequest(copy / "flight.tlog", tmp_path / "replay"))
