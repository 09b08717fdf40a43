"""Several fake vehicles at once: one FakeAutopilot per vehicle, each its own port and sysid.

Vehicle k (from 0) serves on PORT + k (an ephemeral port each when PORT is 0) with system id
SYSID + k and its own fault seed, so a fleet upload meets independent links.
"""

from __future__ import annotations

from typing import Any

from scoutgcs.errors import ConfigError
from sitl_fakes.autopilot import FakeAutopilot
from sitl_fakes.endpoints import parse_endpoint

MAX_SYSID = 255


class FakeFleet:
    """Start and stop the fakes together; ``fakes[k]`` is vehicle k."""

    def __init__(self, fakes: list[FakeAutopilot]) -> None:
        self.fakes = fakes

    @classmethod
    def on_consecutive_ports(
        cls, url: str, vehicles: int, *, sysid: int = 1, seed: int = 0, **settings: Any
    ) -> FakeFleet:
        if vehicles < 1:
            raise ConfigError(f"--vehicles {vehicles}: expected at least 1")
        if sysid + vehicles - 1 > MAX_SYSID:
            raise ConfigError(
                f"--vehicles {vehicles} from sysid {sysid}: system ids stop at {MAX_SYSID}"
            )
        base = parse_endpoint(url)
        fakes = []
        for k in range(vehicles):
            port = base.port + k if base.port else 0
            try:
                fakes.append(
                    FakeAutopilot(
                        f"{base.kind}:{base.host}:{port}",
                        sysid=sysid + k,
                        seed=seed + k,
                        **settings,
                    )
                )
            except ValueError as exc:
                raise ConfigError(f"fake-autopilot vehicle {k + 1}: {exc}") from None
        return cls(fakes)

    def start(self) -> FakeFleet:
        started: list[FakeAutopilot] = []
        try:
            for fake in self.fakes:
                fake.start()
                started.append(fake)
        except BaseException:
            for fake in started:
                fake.stop()
            raise
        return self

    def stop(self) -> None:
        for fake in self.fakes:
            fake.stop()

    def urls(self) -> list[str]:
        """The URL a ground station connects to for each vehicle."""
        out = []
        for fake in self.fakes:
            host, port = fake.address
            kind = "udpout" if fake.endpoint.kind == "udpin" else "udpin"
            kind = "tcp" if fake.endpoint.kind == "tcpin" else kind
            out.append(f"{kind}:{host}:{port}")
        return out

    def banner(self) -> str:
        lines = [
            f"fake-autopilot vehicle {k + 1}: sysid {fake.settings.sysid} serving on "
            f"{fake.endpoint.kind}:{fake.address[0]}:{fake.address[1]} (connect with {url})"
            for k, (fake, url) in enumerate(zip(self.fakes, self.urls(), strict=True))
        ]
        return "\n".join(lines)

    def __enter__(self) -> FakeFleet:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
