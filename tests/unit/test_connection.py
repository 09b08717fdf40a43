"""Connection strings, ids and keys, and the socket edge: port in use, silence, target selection."""

from __future__ import annotations

import select
import socket
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from scoutgcs.errors import ConfigError, ConnectionFailed
from scoutgcs.link.client import upload
from scoutgcs.link.connection import Endpoint, connect, parse_signing_key, parse_url
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem
from tests.fakes_fixtures import fake_autopilot

__all__ = ["fake_autopilot"]  # fixture used by name below

KEY_A = bytes(range(32))
KEY_B = bytes(range(1, 33))


@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("udpin:0.0.0.0:14550", Endpoint("udpin", "0.0.0.0", 14550)),
        ("udp:127.0.0.1:14550", Endpoint("udpin", "127.0.0.1", 14550)),
        ("udpout:10.0.0.2:14555", Endpoint("udpout", "10.0.0.2", 14555)),
        ("tcp:localhost:5760", Endpoint("tcp", "localhost", 5760)),
        ("tcpin:0.0.0.0:5760", Endpoint("tcpin", "0.0.0.0", 5760)),
        ("udpin://:14540", Endpoint("udpin", "", 14540)),
        ("udp://:14540", Endpoint("udpin", "", 14540)),
        ("udpout://192.168.1.12:14550", Endpoint("udpout", "192.168.1.12", 14550)),
        ("tcp://127.0.0.1:5760", Endpoint("tcp", "127.0.0.1", 5760)),
        ("/dev/ttyUSB0:57600", Endpoint("serial", device="/dev/ttyUSB0", baud=57600)),
        ("/dev/ttyACM0,115200", Endpoint("serial", device="/dev/ttyACM0", baud=115200)),
        ("serial:///dev/ttyUSB1:921600", Endpoint("serial", device="/dev/ttyUSB1", baud=921600)),
        ("COM3,57600", Endpoint("serial", device="COM3", baud=57600)),
    ],
)
def test_parse_url_accepts_pymavlink_and_mavsdk_forms(url: str, expected: Endpoint) -> None:
    assert parse_url(url) == expected


def test_listening_endpoint_without_host_binds_all_interfaces() -> None:
    assert parse_url("udpin://:14540").mavutil_url == "udpin:0.0.0.0:14540"


@pytest.mark.parametrize(
    ("url", "says"),
    [
        ("", "empty"),
        ("bogus:1.2.3.4:5", "unknown scheme 'bogus'"),
        ("http://example.com:80", "unknown scheme 'http'"),
        ("udpin:127.0.0.1", "expected HOST:PORT"),
        ("udpin:127.0.0.1:0", "1..65535"),
        ("udpout:127.0.0.1:70000", "1..65535"),
        ("udpout:127.0.0.1:abc", "'abc'"),
        ("udpout::14550", "needs a host"),
        ("tcp://:5760", "needs a host"),
        ("serial:///x", "a serial link is serial://DEVICE:BAUD"),
        ("serial:/dev/ttyS0:57600", "a serial link is"),
    ],
)
def test_parse_url_rejects_bad_strings_in_one_line(url: str, says: str) -> None:
    with pytest.raises(ConnectionFailed) as info:
        parse_url(url)
    message = str(info.value)
    assert says in message and "\n" not in message


@pytest.mark.parametrize(
    ("text", "says"), [("zz" * 32, "not hexadecimal"), ("ab" * 31, "31 bytes, expected 32")]
)
def test_signing_key_must_be_32_bytes_of_hex(text: str, says: str) -> None:
    with pytest.raises(ConfigError, match=says):
        parse_signing_key(text)


def test_signing_key_parses_hex() -> None:
    assert parse_signing_key(KEY_A.hex().upper()) == KEY_A


@pytest.mark.parametrize(("field", "value"), [("sysid", 0), ("sysid", 256), ("compid", -1)])
def test_connect_rejects_ids_out_of_range(field: str, value: int) -> None:
    with pytest.raises(ConfigError, match=f"{field} {value}"):
        connect("udpout:127.0.0.1:9", timeout_s=0.1, **{field: value})


@pytest.fixture
def busy_udp_port() -> Iterator[int]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    yield sock.getsockname()[1]
    sock.close()


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.mark.timeout(10)
def test_listening_on_a_port_in_use_fails_clearly(busy_udp_port: int) -> None:
    with pytest.raises(ConnectionFailed, match=f"port {busy_udp_port} is already in use"):
        connect(f"udpin:127.0.0.1:{busy_udp_port}", timeout_s=0.5)


@pytest.mark.timeout(10)
def test_no_heartbeat_within_the_timeout_fails_clearly(busy_udp_port: int) -> None:
    with pytest.raises(ConnectionFailed, match=r"no vehicle heartbeat within 0.3 s"):
        connect(f"udpout:127.0.0.1:{busy_udp_port}", timeout_s=0.3)


@pytest.mark.timeout(10)
def test_serial_device_that_is_not_a_port_fails_in_one_line() -> None:
    # Without pyserial this names the missing package; with it, /dev/null is not a serial port.
    with pytest.raises(ConnectionFailed) as info:
        connect("/dev/null:57600", timeout_s=0.3)
    message = str(info.value)
    assert message.startswith("connection /dev/null:57600: ") and "\n" not in message


@pytest.mark.timeout(10)
def test_tcp_refused_fails_clearly() -> None:
    port = _free_udp_port()
    with pytest.raises(ConnectionFailed, match="refused"):
        connect(f"tcp:127.0.0.1:{port}", timeout_s=0.5)


@pytest.mark.timeout(10)
def test_mavsdk_style_url_reaches_the_vehicle(fake_autopilot: Callable[..., Any]) -> None:
    fake = fake_autopilot(flavor="px4", sysid=4)
    host, port = fake.address
    with connect(f"udpout://{host}:{port}", timeout_s=3.0) as conn:
        assert conn.vehicle is not None
        assert (conn.vehicle.sysid, conn.vehicle.autopilot) == (4, Autopilot.PX4)


@pytest.mark.timeout(20)
def test_target_selection_ignores_other_systems(fake_autopilot: Callable[..., Any]) -> None:
    port = _free_udp_port()
    other = fake_autopilot(f"udpout:127.0.0.1:{port}", flavor="px4", sysid=3)
    chosen = fake_autopilot(f"udpout:127.0.0.1:{port}", flavor="px4", sysid=7)
    items = tuple(
        MissionItem(seq, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_WAYPOINT,
                    current=int(seq == 0), x=473977420 + seq, y=85455940, z=20.0)
        for seq in range(8)
    )  # fmt: skip
    with connect(f"udpin:127.0.0.1:{port}", sysid=7, timeout_s=3.0) as conn:
        assert conn.vehicle is not None and conn.vehicle.sysid == 7
        upload(conn, Mission(items=items, autopilot=Autopilot.PX4))
        # The other vehicle heartbeats at 1 Hz: a fast upload can end between two of its beats.
        deadline_s = conn.now_s() + 3.0
        while conn.foreign_dropped == 0 and conn.now_s() < deadline_s:
            conn.recv(0.2)
        assert conn.foreign_dropped > 0
    assert len(chosen.stored()) == 8
    assert other.stored() == []


@pytest.mark.timeout(10)
def test_wrong_signing_key_is_named_in_the_failure(fake_autopilot: Callable[..., Any]) -> None:
    port = _free_udp_port()
    fake_autopilot(f"udpout:127.0.0.1:{port}", flavor="px4", signing_key=KEY_A)
    with pytest.raises(ConnectionFailed, match="bad or no signature"):
        connect(f"udpin:127.0.0.1:{port}", signing_key=KEY_B, timeout_s=1.5)


def _px4_items(n: int) -> tuple[MissionItem, ...]:
    return tuple(
        MissionItem(seq, MavFrame.GLOBAL_RELATIVE_ALT, MavCmd.NAV_WAYPOINT, current=int(seq == 0),
                    x=473977420 + 40 * seq, y=85455940, z=20.0)
        for seq in range(n)
    )  # fmt: skip


@pytest.mark.timeout(20)
def test_upload_without_key_to_a_signing_vehicle_says_signing_after_one_attempt(
    fake_autopilot: Callable[..., Any],
) -> None:
    from scoutgcs.config import LinkSettings
    from scoutgcs.errors import TransferFailed

    fake = fake_autopilot(flavor="px4", signing_key=KEY_A)
    quick = LinkSettings(initial_timeout_s=0.1, max_timeout_s=0.1, max_retries=3)
    with connect(fake.connect_url, timeout_s=2.0) as conn, pytest.raises(TransferFailed) as info:
        upload(conn, Mission(items=_px4_items(3), autopilot=Autopilot.PX4), settings=quick)
    message = str(info.value)
    assert "never answered" in message and "no --signing-key" in message
    assert "attempt" not in message  # silence is not retried four times over
    assert fake.counters.unsigned_rejected > 0


@pytest.mark.timeout(10)
def test_signing_vehicle_keeps_its_clock_on_wall_time(fake_autopilot: Callable[..., Any]) -> None:
    # A GCS refuses signed timestamps over a minute behind its own: a fake that had counted
    # one tick per packet since start went deaf to every new ground station after a minute.
    fake = fake_autopilot(flavor="px4", signing_key=KEY_A)
    fake._mav.signing.timestamp -= 120 * 100_000  # as if started two quiet minutes ago
    with connect(fake.connect_url, signing_key=KEY_A, timeout_s=2.0) as conn:
        upload(conn, Mission(items=_px4_items(3), autopilot=Autopilot.PX4))
    assert len(fake.stored()) == 3


@pytest.mark.timeout(30)
def test_serial_link_finds_the_vehicle_on_a_pseudo_terminal() -> None:
    """A real serial path (pyserial on a pty pair): the vehicle's heartbeats arrive, ours go out."""
    import os
    import pty
    import threading

    from pymavlink.dialects.v20 import common

    master_fd, slave_fd = pty.openpty()
    device = os.ttyname(slave_fd)
    vehicle = common.MAVLink(None, srcSystem=7, srcComponent=1)
    beat = vehicle.heartbeat_encode(2, 3, 0, 0, 4).pack(vehicle)
    heard = bytearray()
    stop = threading.Event()

    def autopilot() -> None:
        while not stop.is_set():
            os.write(master_fd, beat)
            readable, _, _ = select.select([master_fd], [], [], 0.1)
            if readable:
                heard.extend(os.read(master_fd, 4096))

    thread = threading.Thread(target=autopilot, daemon=True)
    thread.start()
    try:
        with connect(f"{device}:57600", timeout_s=5.0) as conn:
            assert conn.vehicle is not None and conn.vehicle.sysid == 7
            assert conn.vehicle.autopilot.name == "ARDUPILOT"
    finally:
        stop.set()
        thread.join(2)
        os.close(master_fd)
        os.close(slave_fd)
    parser = common.MAVLink(None)
    parser.robust_parsing = True  # the pty's line discipline may mangle a few bytes
    sent = parser.parse_buffer(bytes(heard)) or []
    # Our own heartbeats went out over the serial line too, as a ground station's.
    assert any(m.get_type() == "HEARTBEAT" and m.type == common.MAV_TYPE_GCS for m in sent), [
        m.get_type() for m in sent
    ]
