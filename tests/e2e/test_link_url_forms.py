"""The link URL forms real set-ups use (MAVProxy's ``DEVICE,BAUD``, pymavlink's ``udpbcast:``),
what ``gcs fly`` does with one it cannot use (one line, exit 2, no run folder) and the files a
run's summary.json names (only those that exist)."""

from __future__ import annotations

import asyncio
import json
import os
import socket
from pathlib import Path

import pytest
from typer.testing import CliRunner

from core.mavlink.urls import LinkUrl, LinkUrlError, parse_url
from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once
from gcs.link.transport import open_transport
from lab.cli import app


@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("/dev/ttyACM0,115200", LinkUrl("serial", device="/dev/ttyACM0", baud=115200)),
        ("/dev/ttyUSB0", LinkUrl("serial", device="/dev/ttyUSB0", baud=57600)),
        ("serial:/dev/ttyS1:921600", LinkUrl("serial", device="/dev/ttyS1", baud=921600)),
        ("udpbcast:192.168.1.255:14550", LinkUrl("udpbcast", "192.168.1.255", 14550)),
        ("udpbcast://10.0.0.255:14550", LinkUrl("udpbcast", "10.0.0.255", 14550)),
    ],
)
def test_mavproxy_and_pymavlink_forms(url: str, expected: LinkUrl) -> None:
    assert parse_url(url) == expected


@pytest.mark.parametrize(
    ("url", "why"),
    [
        ("/dev/ttyACM0,fast", "baud 'fast' is not a number"),
        ("/dev/ttyACM0,123", "baud 123 not supported"),
        ("udpbcast::14550", "needs a destination host"),
    ],
)
def test_bad_forms_say_why_and_list_the_accepted_ones(url: str, why: str) -> None:
    with pytest.raises(LinkUrlError) as err:
        parse_url(url)
    assert why in str(err.value)
    assert "/dev/ttyX,BAUD" in str(err.value) and "udpbcast://HOST:PORT" in str(err.value)


@pytest.mark.parametrize(
    ("url", "said"),
    [
        ("127.0.0.1:14540", "missing '://'"),
        ("/dev/gebridge-no-such-tty,115200", "no device /dev/gebridge-no-such-tty"),
        ("udpx://127.0.0.1:14540", "unknown scheme"),
    ],
)
def test_gcs_fly_refuses_a_bad_url_in_one_line_without_a_run_folder(
    tmp_path: Path, url: str, said: str
) -> None:
    config = tmp_path / "c.yaml"
    runs = tmp_path / "runs"
    config.write_text(f"record:\n  directory: {runs}\n", encoding="utf-8")
    res = CliRunner().invoke(
        app, ["fly", "--url", url, "--arm", "--config", str(config), "--rerun", "off"]
    )
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and said in lines[0], res.output
    assert not runs.exists()


def test_udpbcast_sends_to_the_address_then_to_whoever_answers() -> None:
    """As pymavlink's mavudp(broadcast=True): the first datagram goes to the (broadcast)
    address; once a peer has answered, the link sends to that peer only."""

    async def run() -> tuple[bytes, bytes]:
        first = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        first.bind(("127.0.0.1", 0))
        answer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        answer.bind(("127.0.0.1", 0))
        for s in (first, answer):
            s.settimeout(5.0)
        got: list[object] = []
        t = await open_transport(
            parse_url(f"udpbcast:127.0.0.1:{first.getsockname()[1]}"),
            lambda _, source, _waited: got.append(source),
        )
        loop = asyncio.get_running_loop()
        assert t.send(b"hello")
        hello, back_to = await loop.run_in_executor(None, first.recvfrom, 100)
        answer.sendto(b"vehicle", back_to)
        while not got:
            await asyncio.sleep(0.01)
        t.set_peer(got[0])  # what MavlinkConnection does with a datagram's source
        assert t.send(b"after")
        after, _ = await loop.run_in_executor(None, answer.recvfrom, 100)
        t.close()
        await t.wait_closed()
        first.close()
        answer.close()
        return hello, after

    assert asyncio.run(run()) == (b"hello", b"after")


def test_summary_names_only_files_that_exist(tmp_path: Path) -> None:
    """No vehicle answers (rerun off): the run fails at connect, its summary.json still
    written, naming the .tlog, CSV and gcs.log but no flight.rrd and no report.md; it never
    armed, so it neither landed nor was lost (``landed`` null)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    settings = load_settings(overrides={"rerun.mode": "off", "link.heartbeat_timeout_s": 0.5})
    req = FlyRequest("pd_kf", 0, f"udpin://127.0.0.1:{port}", arm=False)
    result = asyncio.run(fly_once(settings, req, tmp_path / "run"))
    assert result["error"], result
    written = json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8"))
    assert written["files"] and all(os.path.exists(p) for p in written["files"].values())
    assert "rrd" not in written["files"] and "report" not in written["files"]
    assert {"tlog", "csv", "log"} <= set(written["files"])
    assert written["armed"] is False and written["landed"] is None, written
