"""MAVSDK starts missions on the fake vehicle: arm, start_mission, follow to the last item.

A crew's script does what MAVSDK's examples do: upload with MissionRaw, ``action.arm()``, then
``mission_raw.start_mission()`` (DO_SET_MODE to AUTO on ArduPilot, AUTO.MISSION on PX4), and waits
for the mission progress to reach its last item. Each trial runs in its own process (MAVSDK's
C++ threads) against a fresh fake, loss-free and with 10 % loss each way through the fake's radio.
The table goes into bench/RESULTS.md between the fake-start markers.

    python -m bench.fake_start [--trials 10] [--no-write]
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

TRIALS = 10
LOSSES = (0.0, 0.1)
FLIGHT_TIMEOUT_S = 30.0
DISCOVERY_TIMEOUT_S = 5.0
UPLOAD_ATTEMPTS = 3
"""A crew's script retries MAVSDK's upload, which times out now and then at 10 % loss; what is
measured is the start and the flight that follow it."""


def trial(flavor: str, loss: float, seed: int) -> tuple[bool, float, str]:
    """One start: (finished at the last item, seconds from arm to the end, error or "")."""
    import mavsdk
    from mavsdk.plugins.action import action
    from mavsdk.plugins.mission_raw import mission_raw

    from sitl_fakes.autopilot import FakeAutopilot
    from tests.integration.test_fake_start import short_mission

    with FakeAutopilot(flavor=flavor, speedup=30.0, loss_in=loss, loss_out=loss, seed=seed) as fake:
        config = mavsdk.Configuration.create_with_component_type(
            mavsdk.ComponentType.GROUND_STATION
        )
        m = mavsdk.Mavsdk(config)
        try:
            m.add_any_connection(f"udpout://127.0.0.1:{fake.port}")
            system = m.first_autopilot(DISCOVERY_TIMEOUT_S)
            if system is None:
                return False, 0.0, "not discovered"
            raw, act = mission_raw.MissionRaw(system), action.Action(system)
            items = short_mission(flavor)
            wire = [mission_raw.MissionItem(**i.wire_fields()) for i in items]
            for attempt in range(UPLOAD_ATTEMPTS):  # MAVSDK's own upload gives up under loss
                try:
                    raw.upload_mission(wire)
                    break
                except mission_raw.MissionRawError:
                    if attempt == UPLOAD_ATTEMPTS - 1:
                        raise
            started = time.monotonic()
            act.arm()
            raw.start_mission()
            while time.monotonic() - started < FLIGHT_TIMEOUT_S:
                if raw.is_mission_finished():
                    ok = fake.flight_state == "landed" and fake.reached[-1] == len(items) - 1
                    return ok, time.monotonic() - started, "" if ok else fake.flight_state
                time.sleep(0.05)
            return False, time.monotonic() - started, "flight did not finish"
        except Exception as exc:  # a MAVSDK error is the trial's result, not the bench's end
            return False, 0.0, f"{type(exc).__name__}: {exc}"[:80]
        finally:
            m.destroy()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=TRIALS)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    rows = ["| vehicle | loss each way | started and finished | arm to landed, median / max |"]
    rows.append("|---|---|---|---|")
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        for flavor in ("ardupilot", "px4"):
            for loss in LOSSES:
                runs = list(
                    pool.map(
                        trial, [flavor] * args.trials, [loss] * args.trials, range(args.trials)
                    )
                )
                good = [t for ok, t, _ in runs if ok]
                errors = sorted({e for ok, _, e in runs if not ok})
                times = f"{statistics.median(good):.1f} / {max(good):.1f} s" if good else "-"
                rows.append(
                    f"| {flavor} | {loss:.0%} | {len(good)}/{len(runs)} | {times} |"
                    + (f" {'; '.join(errors)}" if errors else "")
                )
                print(rows[-1], flush=True)
    table = (
        "MAVSDK 4 (Action.arm, MissionRaw.start_mission, mission progress) against the fake "
        f"vehicle, {args.trials} trials a row, each in a fresh process and a fresh fake at "
        "30x simulated speed (MAVSDK's upload retried up to 3 times first); ArduPilot is "
        "armed in STABILIZE and switched to AUTO, PX4 armed "
        "in AUTO.LOITER and switched to AUTO.MISSION.\n\n" + "\n".join(rows)
    )
    if not args.no_write:
        from bench.sections import write_section

        write_section("fake-start", "Starting a mission the way a crew does", table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
