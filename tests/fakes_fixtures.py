"""Fixtures that start the fake autopilot and the lossy proxy on 127.0.0.1, and a raw MAVLink GCS.

Import them into a test module (``from tests.fakes_fixtures import fake_autopilot, link_proxy``)
or a conftest. Every fake or proxy a factory starts is stopped at teardown, even if the test fails.

``RawGcs`` is a deliberately dumb ground station made of a UDP socket and pymavlink's MAVLink 2
dialect: tests drive the protocol by hand with it, message by message.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from sitl_fakes.autopilot import FakeAutopilot
from sitl_fakes.proxy import LinkProxy

GCS_SYSID = 255
GCS_COMPID = 190
RECV_POLL_S = 0.05
DEFAULT_WAIT_S = 3.0
MAX_DATAGRAM_BYTES = 65535


@pytest.fixture
def fake_autopilot() -> Iterator[Callable[..., FakeAutopilot]]:
    """Factory: ``fake_autopilot(flavor="px4", loss_in=0.05, seed=1)`` -> a started FakeAutopilot.

    The first positional argument is the URL (default ``udpin:127.0.0.1:0``, an ephemeral port);
    keywords are :class:`sitl_fakes.autopilot.FakeSettings` fields (or ``settings=``, ``rng=``).
    Reach it at ``fake.connect_url`` (``udpout:127.0.0.1:PORT``) or ``fake.address``.
    """
    started: list[FakeAutopilot] = []

    def factory(url: str = "udpin:127.0.0.1:0", **kwargs: Any) -> FakeAutopilot:
        fake = FakeAutopilot(url, **kwargs)
        started.append(fake)
        return fake.start()

    yield factory
    for fake in started:
        fake.stop()


@pytest.fixture
def link_proxy() -> Iterator[Callable[..., LinkProxy]]:
    """Factory: ``link_proxy(target_url, loss=0.1, latency_s=0.03, seed=2)`` -> a started LinkProxy.

    ``target_url`` is where the vehicle listens (e.g. ``fake.connect_url``); keywords are
    LinkProxy's (per-direction ``up=``/``down=`` LaneSettings, or shorthands applied to both).
    The ground station dials ``proxy.connect_url``.
    """
    started: list[LinkProxy] = []

    def factory(target: str, listen: str = "udpin:127.0.0.1:0", **kwargs: Any) -> LinkProxy:
        proxy = LinkProxy(listen, target, **kwargs)
        started.append(proxy)
        return proxy.start()

    yield factory
    for proxy in started:
        proxy.stop()


class RawGcs:
    """A hand-driven ground station: one UDP socket, MAVLink 2 packing and parsing, nothing else."""

    def __init__(
        self,
        target: tuple[str, int],
        sysid: int = GCS_SYSID,
        compid: int = GCS_COMPID,
        signing_key: bytes | None = None,
    ) -> None:
        self.target = target
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(RECV_POLL_S)
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        if signing_key is not None:
            self.mav.signing.secret_key = signing_key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
            self.parser.signing.secret_key = signing_key
        self.sysid, self.compid = sysid, compid
        self.inbox: list[Any] = []

    def send(self, msg: Any) -> None:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sock.sendto(bytes(buf), self.target)

    def _pump(self) -> None:
        try:
            data, _ = self.sock.recvfrom(MAX_DATAGRAM_BYTES)
        except (TimeoutError, BlockingIOError):
            return
        for msg in self.parser.parse_buffer(data) or []:
            if msg.get_type() != "BAD_DATA":
                self.inbox.append(msg)

    def recv(
        self,
        mtype: str | tuple[str, ...],
        timeout_s: float = DEFAULT_WAIT_S,
        where: Callable[[Any], bool] | None = None,
    ) -> Any | None:
        """The first message of ``mtype`` (matching ``where``) within ``timeout_s``, else None.

        Earlier messages of other types are kept in the inbox; matched ones are consumed.
        """
        types = (mtype,) if isinstance(mtype, str) else mtype
        deadline = time.monotonic() + timeout_s
        while True:
            for i, msg in enumerate(self.inbox):
                if msg.get_type() in types and (where is None or where(msg)):
                    return self.inbox.pop(i)
            if time.monotonic() > deadline:
                return None
            self._pump()

    def drain(self) -> None:
        """Forget everything received so far (and whatever is still in the socket)."""
        self.sock.settimeout(0.0)
        try:
            while True:
                self.sock.recvfrom(MAX_DATAGRAM_BYTES)
        except (BlockingIOError, TimeoutError):
            pass
        self.sock.settimeout(RECV_POLL_S)
        self.inbox.clear()

    def heartbeat(self) -> None:
        self.send(
            self.mav.heartbeat_encode(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
            )
        )

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> RawGcs:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@pytest.fixture
def raw_gcs() -> Iterator[Callable[..., RawGcs]]:
    """Factory: ``raw_gcs(fake.address)`` -> a RawGcs that is closed at teardown."""
    made: list[RawGcs] = []

    def factory(target: tuple[str, int], **kwargs: Any) -> RawGcs:
        gcs = RawGcs(target, **kwargs)
        made.append(gcs)
        return gcs

    yield factory
    for gcs in made:
        gcs.close()
