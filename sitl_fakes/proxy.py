"""A lossy UDP relay between a ground station and a vehicle, for testing links that misbehave.

It relays datagrams without parsing them, so it works with any MAVLink peer (our fake, MAVSDK,
QGroundControl, MAVProxy). The ground station dials the proxy's listen address; the proxy learns the
station's address from the datagrams it receives there and sends the vehicle's replies back to it.
Each direction has its own :class:`~sitl_fakes.lanes.Lane` (loss, latency, jitter, bandwidth), all
seeded from one generator.
"""

from __future__ import annotations

import contextlib
import select
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sitl_fakes.endpoints import MAX_DATAGRAM_BYTES, bind_udp, parse_endpoint
from sitl_fakes.lanes import Lane, LaneSettings, LaneStats

POLL_S = 0.01


class LinkProxy:
    """Relay ``listen`` (``udpin:HOST:PORT``; port 0 = ephemeral) to ``target`` (``udpout:...``).

    ``up`` shapes ground -> vehicle, ``down`` vehicle -> ground. The shorthands (``loss``,
    ``latency_s``, ``jitter_s``, ``bandwidth_bytes_s``, ``duplicate``, ``reorder``) apply to both
    directions when ``up``/``down`` are not given. ``seed`` (or ``rng``) makes a run repeatable.
    ``drop(direction, datagram)`` (direction ``"up"`` or ``"down"``) scripts a loss: it sees every
    datagram before its lane does and drops the ones it returns True for.
    """

    def __init__(
        self,
        listen: str,
        target: str,
        *,
        up: LaneSettings | None = None,
        down: LaneSettings | None = None,
        seed: int = 0,
        rng: np.random.Generator | None = None,
        drop: Callable[[str, bytes], bool] | None = None,
        **both: Any,
    ) -> None:
        self.listen_endpoint = parse_endpoint(listen, allowed=("udpin",))
        self.target_endpoint = parse_endpoint(target, allowed=("udpout",))
        shared = LaneSettings(**both)
        parent = rng if rng is not None else np.random.default_rng(seed)
        rng_up, rng_down = parent.spawn(2)
        self._up: Lane[tuple[str, int]] = Lane(up or shared, rng_up)
        self._down: Lane[tuple[str, int]] = Lane(down or shared, rng_down)
        self._drop = drop
        self._listen: socket.socket | None = None
        self._upstream: socket.socket | None = None
        self._target_addr: tuple[str, int] | None = None
        self.gcs_address: tuple[str, int] | None = None
        """The ground station's address, learned from its datagrams (None until it sends)."""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    def start(self) -> LinkProxy:
        """Bind the sockets (ConnectionFailed on a bad address or busy port) and start relaying."""
        if self._thread is not None:
            return self
        ep = self.listen_endpoint
        self._listen = bind_udp(ep.host, ep.port, "link proxy")
        try:
            self._upstream = bind_udp(
                "127.0.0.1" if ep.host == "127.0.0.1" else "0.0.0.0", 0, "link proxy"
            )
            tgt = self.target_endpoint
            self._target_addr = (socket.gethostbyname(tgt.host), tgt.port)
        except BaseException:
            self._listen.close()
            if self._upstream is not None:
                self._upstream.close()
            raise
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="link-proxy", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop relaying, join the thread and close both sockets; safe to call twice."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        for sock in (self._listen, self._upstream):
            if sock is not None:
                sock.close()
        self._listen = self._upstream = None

    def __enter__(self) -> LinkProxy:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def address(self) -> tuple[str, int]:
        """The (host, port) the ground station should send to."""
        if self._listen is None:
            raise RuntimeError("the link proxy is not started")
        host, port = self._listen.getsockname()[:2]
        return (str(host), int(port))

    @property
    def connect_url(self) -> str:
        host, port = self.address
        return f"udpout:{host}:{port}"

    @property
    def up_stats(self) -> LaneStats:
        """Ground -> vehicle counters (pushed, delivered, dropped, ...)."""
        with self._lock:
            return LaneStats(**vars(self._up.stats))

    @property
    def down_stats(self) -> LaneStats:
        """Vehicle -> ground counters."""
        with self._lock:
            return LaneStats(**vars(self._down.stats))

    def _run(self) -> None:
        listen, upstream, target = self._listen, self._upstream, self._target_addr
        assert listen is not None and upstream is not None and target is not None
        while not self._stop.is_set():
            now_s = time.monotonic()
            waits = [POLL_S]
            for lane in (self._up, self._down):
                due = lane.next_due_s()
                if due is not None:
                    waits.append(due - now_s)
            try:
                readable, _, _ = select.select([listen, upstream], [], [], max(0.0, min(waits)))
            except (OSError, ValueError):
                return
            now_s = time.monotonic()
            with self._lock:
                for sock in readable:
                    for data, addr in _read_all(sock):
                        if sock is listen:
                            self.gcs_address = addr
                            if not self._dropped("up", data):
                                self._up.push(now_s, data, target)
                        elif self.gcs_address is not None and not self._dropped("down", data):
                            self._down.push(now_s, data, self.gcs_address)
                up_due = self._up.pop_due(now_s)
                down_due = self._down.pop_due(now_s)
            for data, dest in up_due:
                _send(upstream, data, dest)
            for data, dest in down_due:
                _send(listen, data, dest)

    def _dropped(self, direction: str, data: bytes) -> bool:
        return self._drop is not None and self._drop(direction, data)


def _read_all(sock: socket.socket) -> list[tuple[bytes, tuple[str, int]]]:
    out: list[tuple[bytes, tuple[str, int]]] = []
    while True:
        try:
            data, addr = sock.recvfrom(MAX_DATAGRAM_BYTES)
        except (BlockingIOError, InterruptedError):
            return out
        except OSError:  # ICMP "port unreachable" from a peer that went away
            return out
        out.append((data, (str(addr[0]), int(addr[1]))))


def _send(sock: socket.socket, data: bytes, dest: tuple[str, int]) -> None:
    with contextlib.suppress(OSError):
        sock.sendto(data, dest)
