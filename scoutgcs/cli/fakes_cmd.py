"""``scoutgcs fake-autopilot`` and ``scoutgcs link-proxy``: test doubles on the command line.

Both run until Ctrl-C (or ``--duration`` seconds) and print the address they serve on stderr, so a
ground station (ours, QGroundControl, MAVProxy) can be pointed at them by hand or from a script.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from scoutgcs.errors import ConfigError

if TYPE_CHECKING:
    from sitl_fakes.endpoints import Kind

SIGNING_KEY_BYTES = 32
MAVLINK_ID_MAX = 255
BYTES_PER_BAUD = 0.1  # 8N1 serial: ten bits on the wire per byte


def _probability(text: str, option: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{option} {text!r}: expected a probability in [0, 1]") from None
    if not 0.0 <= value <= 1.0:
        raise ConfigError(f"{option} {value}: expected a probability in [0, 1]")
    return value


def _non_negative(value: float | None, option: str) -> None:
    if value is not None and not (math.isfinite(value) and value >= 0.0):
        raise ConfigError(f"{option} {value}: expected a number of seconds >= 0")


def _signing_key(text: str | None) -> bytes | None:
    if text is None:
        return None
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise ConfigError(f"--signing-key: expected {SIGNING_KEY_BYTES * 2} hex digits") from None
    if len(key) != SIGNING_KEY_BYTES:
        raise ConfigError(
            f"--signing-key: expected {SIGNING_KEY_BYTES * 2} hex digits, got {len(text)}"
        )
    return key


def _url(text: str, option: str, allowed: tuple[Kind, ...]) -> None:
    """A malformed URL is bad input (exit 3), not a link failure; a port in use stays exit 5."""
    from scoutgcs.errors import ConnectionFailed
    from sitl_fakes.endpoints import parse_endpoint

    try:
        parse_endpoint(text, allowed)
    except ConnectionFailed as exc:
        raise ConfigError(f"{option}: {exc}") from None


@contextmanager
def _logging_to_stderr(logger_name: str, prefix: str, enabled: bool) -> Iterator[None]:
    """Show what a fake does on stderr, one line per event, while it runs (it logs at INFO and is
    quiet without a handler, as in tests that start it in-process)."""
    import logging

    if not enabled:
        yield
        return
    logger = logging.getLogger(logger_name)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"{prefix}: %(asctime)s %(message)s", "%H:%M:%S"))
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)


def _serve(thing: Any, banner: str, duration_s: float | None) -> int:
    """Run ``thing`` (already started) until the duration ends or Ctrl-C, then stop it."""
    try:
        print(banner, file=sys.stderr, flush=True)
        threading.Event().wait(duration_s)
    finally:
        thing.stop()
    return 0


def _run_fake(args: argparse.Namespace) -> int:
    from sitl_fakes.autopilot import FakeAutopilot

    _url(args.listen, "--listen", ("udpin", "udpout", "tcpin"))
    for flag, value, low in (("--sysid", args.sysid, 1), ("--compid", args.compid, 0)):
        if not low <= value <= MAVLINK_ID_MAX:
            raise ConfigError(f"{flag} {value}: expected {low}..{MAVLINK_ID_MAX}")
    loss = _probability(args.loss, "--loss")
    _non_negative(args.latency, "--latency")
    _non_negative(args.duration, "--duration")
    key = _signing_key(args.signing_key)
    settings: dict[str, Any] = {
        "flavor": args.flavor,
        "sysid": args.sysid,
        "compid": args.compid,
        "loss_in": loss,
        "loss_out": loss,
        "latency_s": args.latency,
        "signing_key": key,
        "seed": args.seed,
        "speedup": args.speedup,
    }
    if args.vehicles > 1:
        from sitl_fakes.fleet import FakeFleet

        fleet = FakeFleet.on_consecutive_ports(args.listen, args.vehicles, **settings)
        return _serve(fleet.start(), fleet.banner(), args.duration)
    try:
        fake = FakeAutopilot(args.listen, **settings)
    except ValueError as exc:  # a setting out of range (sysid, compid, speedup)
        raise ConfigError(f"fake-autopilot: {exc}") from None
    with _logging_to_stderr("sitl_fakes.autopilot", "fake-autopilot", not args.quiet):
        fake.start()
        host, port = fake.address
        where = (
            f"sending to {fake.endpoint.host}:{fake.endpoint.port} (connect with "
            f"udpin:{fake.endpoint.host}:{fake.endpoint.port})"
            if fake.endpoint.kind == "udpout"
            else f"serving on {fake.endpoint.kind}:{host}:{port}"
        )
        banner = f"fake-autopilot: {args.flavor} sysid {args.sysid} compid {args.compid} {where}"
        return _serve(fake, banner, args.duration)


def _run_proxy(args: argparse.Namespace) -> int:
    from sitl_fakes.proxy import LinkProxy

    _url(args.listen, "--listen", ("udpin",))
    _url(args.target, "--target", ("udpout",))
    loss = _probability(args.loss, "--loss")
    _non_negative(args.latency, "--latency")
    _non_negative(args.jitter, "--jitter")
    _non_negative(args.duration, "--duration")
    if args.bandwidth is not None and not args.bandwidth > 0:
        raise ConfigError(f"--bandwidth {args.bandwidth}: expected bytes per second > 0")
    proxy = LinkProxy(
        args.listen,
        args.target,
        loss=loss,
        latency_s=args.latency,
        jitter_s=args.jitter,
        bandwidth_bytes_s=args.bandwidth,
        seed=args.seed,
    )
    proxy.start()
    host, port = proxy.address
    banner = f"link-proxy: relaying udpin:{host}:{port} <-> {proxy.target_endpoint.url}"
    return _serve(proxy, banner, args.duration)


def register(subparsers: Any) -> None:
    """Add the ``fake-autopilot`` and ``link-proxy`` subcommands."""
    fake = subparsers.add_parser(
        "fake-autopilot",
        help="run a fake MAVLink autopilot (ArduPilot or PX4 mission protocol) for testing",
        description="A fake vehicle speaking real MAVLink 2; runs until Ctrl-C or --duration.",
    )
    fake.add_argument(
        "--listen",
        required=True,
        metavar="URL",
        help="udpin:HOST:PORT (wait for a GCS), udpout:HOST:PORT (send to a GCS, e.g. "
        "QGroundControl on 14550) or tcpin:HOST:PORT",
    )
    fake.add_argument(
        "--flavor",
        choices=("ardupilot", "px4"),
        default="ardupilot",
        help="whose mission-protocol quirks to play (default ardupilot)",
    )
    fake.add_argument(
        "--loss",
        default="0",
        metavar="P",
        help="drop probability each direction, in [0, 1] (default 0: no loss)",
    )
    fake.add_argument(
        "--latency",
        type=float,
        default=0.0,
        metavar="S",
        help="one-way delay in seconds (default 0)",
    )
    fake.add_argument("--sysid", type=int, default=1, metavar="N", help="system id (default 1)")
    fake.add_argument("--compid", type=int, default=1, metavar="N", help="component id (default 1)")
    fake.add_argument(
        "--signing-key", metavar="HEX", help="64 hex digits: require MAVLink 2 signing"
    )
    fake.add_argument(
        "--seed", type=int, default=0, metavar="N", help="seed of the faults (default 0)"
    )
    fake.add_argument(
        "--speedup",
        type=float,
        default=1.0,
        metavar="X",
        help="fly the simulated mission X times faster than real time (default 1)",
    )
    fake.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="stop after S seconds (default: run until Ctrl-C)",
    )
    fake.add_argument(
        "--quiet",
        action="store_true",
        help="do not log what happens (default: connections, transfers, the flight and the "
        "faults injected, on stderr)",
    )
    fake.add_argument(
        "--vehicles",
        type=int,
        default=1,
        metavar="N",
        help="serve N vehicles: sysid, sysid+1, ... on PORT, PORT+1, ... (default 1)",
    )
    fake.set_defaults(func=_run_fake)

    proxy = subparsers.add_parser(
        "link-proxy",
        help="relay UDP between a ground station and a vehicle with loss and latency",
        description="A lossy UDP relay; runs until Ctrl-C or --duration.",
    )
    proxy.add_argument(
        "--listen", required=True, metavar="URL", help="udpin:HOST:PORT the ground station dials"
    )
    proxy.add_argument(
        "--target", required=True, metavar="URL", help="udpout:HOST:PORT of the vehicle"
    )
    proxy.add_argument(
        "--loss",
        default="0",
        metavar="P",
        help="drop probability each direction, in [0, 1] (default 0: no loss)",
    )
    proxy.add_argument(
        "--latency",
        type=float,
        default=0.0,
        metavar="S",
        help="one-way delay in seconds (default 0)",
    )
    proxy.add_argument(
        "--jitter",
        type=float,
        default=0.0,
        metavar="S",
        help="extra random delay in seconds, up to S (default 0)",
    )
    proxy.add_argument(
        "--bandwidth",
        type=float,
        default=None,
        metavar="B_S",
        help=f"bytes per second each way (57600 baud ~ {57600 * BYTES_PER_BAUD:.0f})",
    )
    proxy.add_argument(
        "--seed", type=int, default=0, metavar="N", help="seed of the faults (default 0)"
    )
    proxy.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="stop after S seconds (default: run until Ctrl-C)",
    )
    proxy.set_defaults(func=_run_proxy)
