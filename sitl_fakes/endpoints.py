"""Connection URLs and the sockets behind them, for the fakes only.

The fakes accept the pymavlink/MAVProxy spellings (``udpin:HOST:PORT``, ``udpout:HOST:PORT``,
``tcpin:HOST:PORT``) and the MAVSDK ones (``udpin://HOST:PORT``). Port 0 asks the OS for a free
port; :attr:`Transport.address` tells the caller which one it got.
"""

from __future__ import annotations

import select
import socket
from dataclasses import dataclass
from typing import Literal

from scoutgcs.errors import ConnectionFailed

Kind = Literal["udpin", "udpout", "tcpin"]
PeerKey = tuple[str, int]
"""Where a datagram came from (UDP) or which accepted connection it arrived on (TCP)."""

_ALIASES: dict[str, Kind] = {
    "udpin": "udpin",
    "udp": "udpin",
    "udpout": "udpout",
    "tcpin": "tcpin",
}
MAX_DATAGRAM_BYTES = 65535
TCP_BACKLOG = 4
RECV_BUFFER_BYTES = 1 << 20


@dataclass(frozen=True)
class Endpoint:
    """A parsed connection URL."""

    kind: Kind
    host: str
    port: int

    @property
    def url(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_endpoint(url: str, allowed: tuple[Kind, ...] = ("udpin", "udpout", "tcpin")) -> Endpoint:
    """Parse ``KIND:HOST:PORT`` (or ``KIND://HOST:PORT``); raise ConnectionFailed naming the URL."""
    scheme, sep, rest = url.partition(":")
    kind = _ALIASES.get(scheme.lower())
    expected = " or ".join(f"{k}:HOST:PORT" for k in allowed)
    if not sep or kind is None or kind not in allowed:
        raise ConnectionFailed(f"connection URL {url!r}: expected {expected}")
    rest = rest.removeprefix("//")
    host, sep, port_text = rest.rpartition(":")
    if not sep or not host:
        raise ConnectionFailed(f"connection URL {url!r}: expected {expected}")
    try:
        port = int(port_text)
    except ValueError:
        raise ConnectionFailed(
            f"connection URL {url!r}: port {port_text!r} is not a number (expected 0..65535)"
        ) from None
    if not 0 <= port <= 65535:
        raise ConnectionFailed(f"connection URL {url!r}: port {port} is outside 0..65535")
    if kind == "udpout" and port == 0:
        raise ConnectionFailed(f"connection URL {url!r}: udpout needs the peer's port, not 0")
    return Endpoint(kind, host, port)


def bind_udp(host: str, port: int, what: str) -> socket.socket:
    """A UDP socket bound to host:port; a bind failure becomes one clear ConnectionFailed line."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECV_BUFFER_BYTES)
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ConnectionFailed(
            f"{what}: cannot listen on udp {host}:{port}: {exc.strerror}"
        ) from exc
    sock.setblocking(False)
    return sock


class Transport:
    """A non-blocking socket set for one endpoint: poll for (peer, bytes), send bytes to a peer."""

    def __init__(self, endpoint: Endpoint, what: str = "fake autopilot") -> None:
        self.endpoint = endpoint
        self._tcp_clients: dict[PeerKey, socket.socket] = {}
        self._fixed_peer: PeerKey | None = None
        if endpoint.kind == "tcpin":
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                self._sock.bind((endpoint.host, endpoint.port))
                self._sock.listen(TCP_BACKLOG)
            except OSError as exc:
                self._sock.close()
                raise ConnectionFailed(
                    f"{what}: cannot listen on tcp {endpoint.host}:{endpoint.port}: {exc.strerror}"
                ) from exc
            self._sock.setblocking(False)
        elif endpoint.kind == "udpin":
            self._sock = bind_udp(endpoint.host, endpoint.port, what)
        else:
            self._sock = bind_udp("0.0.0.0", 0, what)
            try:
                resolved = socket.gethostbyname(endpoint.host)
            except OSError as exc:
                self._sock.close()
                raise ConnectionFailed(
                    f"{what}: cannot resolve host {endpoint.host!r} in {endpoint.url}"
                ) from exc
            self._fixed_peer = (resolved, endpoint.port)

    @property
    def address(self) -> tuple[str, int]:
        """The local (host, port) this transport is bound to."""
        host, port = self._sock.getsockname()[:2]
        return (str(host), int(port))

    @property
    def fixed_peer(self) -> PeerKey | None:
        """The peer a ``udpout`` endpoint always sends to (None for listeners)."""
        return self._fixed_peer

    def poll(self, timeout_s: float) -> list[tuple[PeerKey, bytes]]:
        """Wait up to ``timeout_s`` and return what arrived, tagged by peer."""
        socks = [self._sock, *self._tcp_clients.values()]
        try:
            readable, _, _ = select.select(socks, [], [], max(timeout_s, 0.0))
        except (OSError, ValueError):
            return []
        out: list[tuple[PeerKey, bytes]] = []
        for sock in readable:
            if sock is self._sock and self.endpoint.kind == "tcpin":
                try:
                    conn, addr = self._sock.accept()
                except OSError:
                    continue
                conn.setblocking(False)
                self._tcp_clients[(str(addr[0]), int(addr[1]))] = conn
            elif sock is self._sock:
                while True:
                    try:
                        data, addr = self._sock.recvfrom(MAX_DATAGRAM_BYTES)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:  # ICMP port unreachable from a vanished peer
                        break
                    out.append(((str(addr[0]), int(addr[1])), data))
            else:
                key = next(k for k, v in self._tcp_clients.items() if v is sock)
                try:
                    data = sock.recv(MAX_DATAGRAM_BYTES)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    data = b""
                if data:
                    out.append((key, data))
                else:
                    self._tcp_clients.pop(key).close()
        return out

    def peers(self) -> list[PeerKey]:
        """Peers that can be sent to without having written first (udpout target, TCP clients)."""
        fixed = [self._fixed_peer] if self._fixed_peer else []
        return fixed + list(self._tcp_clients)

    def send(self, peer: PeerKey, data: bytes) -> None:
        """Send bytes to one peer; a vanished peer is not an error for a fake."""
        try:
            if self.endpoint.kind == "tcpin":
                conn = self._tcp_clients.get(peer)
                if conn is not None:
                    conn.sendall(data)
            else:
                self._sock.sendto(data, peer)
        except OSError:
            pass

    def close(self) -> None:
        for conn in self._tcp_clients.values():
            conn.close()
        self._tcp_clients.clear()
        self._sock.close()
