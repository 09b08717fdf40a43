"""The lossy link: the Lane that decides each packet's fate, and the UDP proxy built on two."""

from __future__ import annotations

import socket
import statistics
import threading
import time
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from scoutgcs import cli
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_OK
from scoutgcs.mission.items import MissionItem
from sitl_fakes.autopilot import FakeAutopilot
from sitl_fakes.lanes import MAX_BACKLOG_S, Lane, LaneSettings
from sitl_fakes.proxy import LinkProxy
from tests.fakes_fixtures import RawGcs, fake_autopilot, link_proxy, raw_gcs

__all__ = ["fake_autopilot", "link_proxy", "raw_gcs"]  # fixtures used by name below

ProxyFactory = Callable[..., LinkProxy]
FakeFactory = Callable[..., FakeAutopilot]
GcsFactory = Callable[..., RawGcs]
SOCKET_TIMEOUT_S = 3.0


# --------------------------------------------------------------------------- Lane (no sockets)
def drain(lane: Lane[int], until_s: float = 1e9) -> list[tuple[bytes, int]]:
    return lane.pop_due(until_s)


lane_settings = st.builds(
    LaneSettings,
    loss=st.floats(0, 1),
    duplicate=st.floats(0, 1),
    reorder=st.floats(0, 1),
    latency_s=st.floats(0, 2),
    jitter_s=st.floats(0, 1),
    bandwidth_bytes_s=st.one_of(st.none(), st.floats(10, 1e6)),
)
packet_sizes = st.lists(st.integers(1, 300), min_size=0, max_size=60)


@given(settings=lane_settings, sizes=packet_sizes, seed=st.integers(0, 2**32 - 1))
def test_lane_accounts_for_every_packet(
    settings: LaneSettings, sizes: list[int], seed: int
) -> None:
    lane: Lane[int] = Lane(settings, np.random.default_rng(seed))
    for i, n in enumerate(sizes):
        lane.push(i * 0.001, bytes(n), i)
    out = drain(lane)
    s = lane.stats
    assert s.pushed == len(sizes)
    assert s.delivered == len(out)
    assert s.delivered + s.overflowed == s.pushed - s.dropped + s.duplicated
    assert all(len(data) == sizes[dest] for data, dest in out)  # payloads are never altered


@given(settings=lane_settings, sizes=packet_sizes, seed=st.integers(0, 2**32 - 1))
def test_lane_is_reproducible_from_its_seed(
    settings: LaneSettings, sizes: list[int], seed: int
) -> None:
    runs = []
    for _ in range(2):
        lane: Lane[int] = Lane(settings, np.random.default_rng(seed))
        for i, n in enumerate(sizes):
            lane.push(i * 0.01, bytes(n), i)
        runs.append([dest for _, dest in drain(lane)])
    assert runs[0] == runs[1]


@given(
    latency_s=st.floats(0, 1), sizes=packet_sizes, seed=st.integers(0, 2**32 - 1),
    bandwidth=st.one_of(st.none(), st.floats(1e3, 1e6)),
)  # fmt: skip
def test_lane_without_jitter_or_reorder_keeps_order_and_never_arrives_early(
    latency_s: float, sizes: list[int], seed: int, bandwidth: float | None
) -> None:
    lane: Lane[int] = Lane(
        LaneSettings(latency_s=latency_s, bandwidth_bytes_s=bandwidth), np.random.default_rng(seed)
    )
    for i, n in enumerate(sizes):
        lane.push(i * 0.01, bytes(n), i)
    assert lane.pop_due(latency_s - 1e-9) == []  # nothing beats the latency
    order = [dest for _, dest in drain(lane)]
    assert order == sorted(order)


def test_lane_bandwidth_spaces_packets_by_their_serialisation_time() -> None:
    lane: Lane[int] = Lane(LaneSettings(bandwidth_bytes_s=1000.0), np.random.default_rng(0))
    for i in range(5):
        lane.push(0.0, bytes(100), i)  # 100 B at 1000 B/s: one every 0.1 s
    assert [d for _, d in lane.pop_due(0.25)] == [0, 1]
    assert [d for _, d in lane.pop_due(0.5)] == [2, 3, 4]


def test_lane_drops_what_overflows_a_saturated_radio_buffer() -> None:
    rate_b_s = 100.0
    lane: Lane[int] = Lane(LaneSettings(bandwidth_bytes_s=rate_b_s), np.random.default_rng(0))
    n = int(MAX_BACKLOG_S * rate_b_s / 10) + 20
    for i in range(n):
        lane.push(0.0, bytes(10), i)
    assert lane.stats.overflowed > 0
    assert lane.stats.overflowed + len(drain(lane)) == n


def test_lane_loss_rate_matches_the_setting_statistically() -> None:
    lane: Lane[int] = Lane(LaneSettings(loss=0.2), np.random.default_rng(3))
    for i in range(5000):
        lane.push(0.0, b"x", i)
    assert lane.stats.dropped / lane.stats.pushed == pytest.approx(0.2, abs=0.02)


def test_lane_settings_reject_probabilities_outside_0_1() -> None:
    with pytest.raises(ValueError, match="loss"):
        LaneSettings(loss=1.5)


# --------------------------------------------------------------------------- proxy over sockets
class UdpPeer:
    """A bare UDP socket on 127.0.0.1; optionally echoes everything back from its own thread."""

    def __init__(self, echo: bool = False) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.received: list[bytes] = []
        self._stop = threading.Event()
        self._echo = echo
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.sock.getsockname()[1]}"

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except (TimeoutError, OSError):
                continue
            self.received.append(data)
            if self._echo:
                self.sock.sendto(data, addr)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()


@pytest.fixture
def udp_peer() -> Callable[..., UdpPeer]:
    made: list[UdpPeer] = []

    def factory(echo: bool = False) -> UdpPeer:
        made.append(UdpPeer(echo))
        return made[-1]

    yield factory  # type: ignore[misc]
    for peer in made:
        peer.close()


def wait_for(condition: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return condition()


@pytest.mark.timeout(30)
def test_proxy_drops_about_the_configured_fraction(
    link_proxy: ProxyFactory, udp_peer: Callable[..., UdpPeer]
) -> None:
    sink = udp_peer()
    proxy = link_proxy(sink.url, loss=0.2, seed=7)
    n, burst = 1500, 50
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        for i in range(n):
            gcs.sendto(i.to_bytes(4, "big"), proxy.address)
            if i % burst == burst - 1:  # let both hops catch up, so no socket buffer overflows
                assert wait_for(lambda k=i: proxy.up_stats.pushed == k + 1)
                assert wait_for(lambda: len(sink.received) == proxy.up_stats.delivered)
    stats = proxy.up_stats
    assert stats.pushed == n
    assert stats.dropped / n == pytest.approx(0.2, abs=0.04)
    assert len(sink.received) == stats.delivered
    assert len(set(sink.received)) == len(sink.received)  # no duplication unless asked


@pytest.mark.timeout(30)
def test_proxy_adds_its_latency_to_each_direction(
    link_proxy: ProxyFactory, udp_peer: Callable[..., UdpPeer]
) -> None:
    echo = udp_peer(echo=True)
    latency_s = 0.05
    proxy = link_proxy(echo.url, latency_s=latency_s)
    rtts_s = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.settimeout(SOCKET_TIMEOUT_S)
        for i in range(8):
            t0 = time.monotonic()
            gcs.sendto(bytes([i]), proxy.address)
            assert gcs.recvfrom(100)[0] == bytes([i])
            rtts_s.append(time.monotonic() - t0)
        assert proxy.gcs_address is not None  # learned from the first datagram
        assert proxy.gcs_address[1] == gcs.getsockname()[1]
    # Lower bound only (both directions are delayed); the relay's own speed is bench/'s job.
    assert statistics.median(rtts_s) >= 2 * latency_s


@pytest.mark.timeout(30)
def test_upload_through_a_lossy_proxy_stores_exactly_what_was_sent(
    link_proxy: ProxyFactory, fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4", timer_scale=0.4)
    proxy = link_proxy(fake.connect_url, loss=0.05, latency_s=0.005, jitter_s=0.005, seed=5)
    gcs = raw_gcs(proxy.address)
    items = [
        MissionItem(
            seq=i,
            frame=6,
            command=16,
            current=int(i == 0),
            param1=float(i),
            x=470_000_000 + i,
            y=80_000_000 - i,
            z=10.0 + i,
        )
        for i in range(40)
    ]
    gcs.send(gcs.mav.mission_count_encode(1, 1, len(items), 0))
    ack = None
    deadline = time.monotonic() + 20.0
    while ack is None and time.monotonic() < deadline:
        msg = gcs.recv(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s=1.0)
        if msg is None and not fake.busy:
            gcs.send(gcs.mav.mission_count_encode(1, 1, len(items), 0))  # COUNT was lost
        elif msg is not None and msg.get_type() == "MISSION_ACK":
            ack = msg
        elif msg is not None:
            it = items[msg.seq]
            gcs.send(gcs.mav.mission_item_int_encode(
                1, 1, it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
                it.param2, it.param3, it.param4, it.x, it.y, it.z, 0))  # fmt: skip
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert fake.stored() == items
    assert proxy.up_stats.dropped + proxy.down_stats.dropped > 0  # the link really was lossy


def _proxy_threads() -> int:
    return sum(t.name == "link-proxy" and t.is_alive() for t in threading.enumerate())


@pytest.mark.timeout(30)
def test_proxy_stop_joins_its_thread_and_frees_its_port(
    udp_peer: Callable[..., UdpPeer],
) -> None:
    sink = udp_peer()
    relays_before = _proxy_threads()
    proxy = LinkProxy("udpin:127.0.0.1:0", sink.url).start()
    port = proxy.address[1]
    assert _proxy_threads() == relays_before + 1
    proxy.stop()
    assert _proxy_threads() == relays_before  # joined, not just told to stop
    proxy.stop()  # idempotent
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as again:
        again.bind(("127.0.0.1", port))  # would fail if the proxy still held it


def test_proxy_refuses_a_listen_url_that_is_not_udpin() -> None:
    from scoutgcs.errors import ConnectionFailed

    with pytest.raises(ConnectionFailed, match="udpin"):
        LinkProxy("tcpin:127.0.0.1:0", "udpout:127.0.0.1:5")


# --------------------------------------------------------------------------- CLI
@pytest.mark.timeout(30)
def test_cli_link_proxy_relays_for_its_duration(
    udp_peer: Callable[..., UdpPeer], capsys: pytest.CaptureFixture[str]
) -> None:
    echo = udp_peer(echo=True)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    result: list[int] = []
    argv = ["link-proxy", "--listen", f"udpin:127.0.0.1:{port}", "--target", echo.url,
            "--latency", "0.01", "--seed", "1", "--duration", "1.5"]  # fmt: skip
    runner = threading.Thread(target=lambda: result.append(cli.main(argv)))
    runner.start()
    got = None
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.settimeout(0.2)
        for _ in range(10):
            gcs.sendto(b"ping", ("127.0.0.1", port))
            try:
                got = gcs.recvfrom(100)[0]
                break
            except TimeoutError:
                continue
    runner.join(10.0)
    assert got == b"ping"
    assert result == [EXIT_OK]
    assert f"127.0.0.1:{port}" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "code"),
    [
        (["--target", "udpout:127.0.0.1"], EXIT_BAD_INPUT),
        (["--target", "udpout:127.0.0.1:0"], EXIT_BAD_INPUT),
        (["--target", "udpout:127.0.0.1:9", "--loss", "2"], EXIT_BAD_INPUT),
        (["--target", "udpout:127.0.0.1:9", "--bandwidth", "-5"], EXIT_BAD_INPUT),
    ],
)
def test_cli_link_proxy_bad_options_exit_with_one_line(
    argv: list[str], code: int, capsys: pytest.CaptureFixture[str]
) -> None:
    full = ["link-proxy", "--listen", "udpin:127.0.0.1:0", *argv, "--duration", "0"]
    assert cli.main(full) == code
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
