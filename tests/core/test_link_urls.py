"""Connection URLs in mavsdk's convention."""

import pytest

from core.mavlink.urls import LinkUrl, LinkUrlError, parse_url


@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("udpin://0.0.0.0:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udp://:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udpout://127.0.0.1:14550", LinkUrl("udpout", "127.0.0.1", 14550)),
        ("tcpout://localhost:5760", LinkUrl("tcpout", "localhost", 5760)),
        ("tcp://10.0.0.2:5760", LinkUrl("tcpout", "10.0.0.2", 5760)),
        ("tcpin://0.0.0.0:5760", LinkUrl("tcpin", "0.0.0.0", 5760)),
        ("udpin://[::1]:14540", LinkUrl("udpin", "::1", 14540)),
        ("serial:///dev/ttyUSB0:921600", LinkUrl("serial", device="/dev/ttyUSB0", baud=921600)),
        ("serial:///dev/ttyACM0", LinkUrl("serial", device="/dev/ttyACM0", baud=57600)),
        ("udpin://127.0.0.1:0", LinkUrl("udpin", "127.0.0.1", 0)),
    ],
)
def test_parse(url: str, expected: LinkUrl) -> None:
    assert parse_url(url) == expected


def test_round_trip_text() -> None:
    assert str(parse_url("udp://:14540")) == "udpin://0.0.0.0:14540"
    assert str(parse_url("serial:///dev/ttyS1:115200")) == "serial:///dev/ttyS1:115200"


@pytest.mark.parametrize(
    ("url", "why"),
    [
        ("127.0.0.1:14540", "missing '://'"),
        ("udpx://127.0.0.1:14540", "unknown scheme 'udpx'"),
        ("udpout://127.0.0.1", "missing ':PORT'"),
        ("udpout://:14540", "needs the vehicle's host"),
        ("udpin://0.0.0.0:70000", "not a number in 1..65535"),
        ("udpout://127.0.0.1:0", "not a number in 1..65535"),
        ("tcpout://host:abc", "not a number"),
        ("serial://:57600", "missing serial device"),
    ],
)
def test_errors_name_url_and_reason(url: str, why: str) -> None:
    with pytest.raises(LinkUrlError) as err:
        parse_url(url)
    assert repr(url) in str(err.value)
    assert why in str(err.value)
