"""One id, one vehicle: packet-counter evidence and fleet sameness (scoutgcs.link.identity)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.config import LINK_TWIN_REWINDS
from scoutgcs.link.identity import TwinWatch, VehicleIdentity, same_vehicle

KEY = (1, 1)


@given(
    seed=st.integers(0, 2**32 - 1),
    loss=st.floats(0.0, 0.6),
    duplicate=st.floats(0.0, 0.3),
    start=st.integers(0, 255),
)
@settings(max_examples=60)
def test_one_sender_through_loss_and_duplicates_is_never_twins(
    seed: int, loss: float, duplicate: float, start: int
) -> None:
    rng = np.random.default_rng(seed)
    watch = TwinWatch()
    for n in range(2000):
        if rng.random() < loss:
            continue
        copies = 2 if rng.random() < duplicate else 1
        for _ in range(copies):
            assert not watch.see(KEY, (start + n) % 256)


@given(seed=st.integers(0, 2**32 - 1), offset=st.integers(8, 120))
@settings(max_examples=60)
def test_two_senders_behind_one_id_are_found_within_a_few_switches(seed: int, offset: int) -> None:
    rng = np.random.default_rng(seed)
    watch = TwinWatch()
    counters = [0, offset]
    found_at = None
    for n in range(400):
        who = int(rng.random() < 0.3)  # the twin talks less
        counters[who] = (counters[who] + 1) % 256
        if watch.see(KEY, counters[who]):
            found_at = n
            break
    assert found_at is not None
    assert "jumped backwards" in watch.evidence(KEY) and str(LINK_TWIN_REWINDS) in watch.evidence(
        KEY
    )


def test_copies_arriving_late_by_a_second_route_are_not_a_second_sender() -> None:
    watch = TwinWatch()
    for n in range(600):  # the same packets again, 20 packets behind (a slower router path)
        assert not watch.see(KEY, n % 256, ("packet", n))
        if n >= 20:
            assert not watch.see(KEY, (n - 20) % 256, ("packet", n - 20))


def test_other_ids_do_not_count_against_each_other() -> None:
    watch = TwinWatch()
    for n in range(300):
        assert not watch.see((1, 1), n % 256)
        assert not watch.see((2, 1), (n * 3 + 100) % 256)  # skipping ahead is loss, never twins


def test_same_vehicle_by_uid_across_links_or_by_ids_at_one_address() -> None:
    a = VehicleIdentity(1, 1, 0, "udpout:127.0.0.1:14550")
    assert same_vehicle(a, VehicleIdentity(1, 1, 0, "udpout:127.0.0.1:14550")) is not None
    assert same_vehicle(a, VehicleIdentity(1, 1, 0, "udpout:127.0.0.1:14560")) is None
    assert same_vehicle(a, VehicleIdentity(2, 1, 0, "udpout:127.0.0.1:14550")) is None
    x = VehicleIdentity(1, 1, 0xBEEF, "udpout:127.0.0.1:14550")
    y = VehicleIdentity(3, 1, 0xBEEF, "tcp:10.0.0.2:5760")
    assert "uid 0xbeef" in str(same_vehicle(x, y))
