"""Field set-up benchmark: scoutgcs uploading a QGC plan through MAVProxy used as a router.

Run ``python bench/mavproxy_router.py`` (about 3 minutes; ``--quick`` for about one). For each
vehicle flavour and packet loss (0, 10, 20 % on each direction of the vehicle's own link, the
radio side of a field set-up), each of ``--trials`` uploads of PX4's public geofence test plan
(mission + fence, verified by download) gets a fresh fake autopilot (seeded by the trial number)
and, through the router, a fresh ``mavproxy.py --out``.
The baseline in the same run is the same upload straight to the fake at the same loss. A trial
counts only when the upload says verified *and* the fake holds the file's lists. The table goes
into bench/RESULTS.md between the ``files`` markers; the rest of the file is kept.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
os.environ.setdefault("MAVLINK20", "1")

RESULTS = Path(__file__).with_name("RESULTS.md")
FIELD = Path(__file__).resolve().parent.parent / "tests" / "data" / "field"
PLAN = FIELD / "px4_multicopter_mission_geofence_avoid.plan"
LOSSES = (0.0, 0.10, 0.20)
TRIALS = 5
MAVPROXY_SYSID = 250
CONNECT_TIMEOUT_S = 10.0


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _router(master: str, port: int, workdir: str) -> Any:
    import pexpect

    args = ["--master", master, "--out", f"udpin:127.0.0.1:{port}", "--mav20"]
    args += ["--source-system", str(MAVPROXY_SYSID), "--default-modules", "link"]
    args += ["--state-basedir", workdir, "--streamrate", "-1"]
    child = pexpect.spawn("mavproxy.py", args, cwd=workdir, encoding="utf-8", timeout=20)
    child.expect(r"online system \d+")
    return child


def _trial(url: str, fake: Any) -> tuple[bool, float, str]:
    from scoutgcs.errors import ScoutError
    from scoutgcs.link.client import upload
    from scoutgcs.link.connection import connect
    from scoutgcs.mission.formats import read_mission
    from scoutgcs.mission.items import MissionType

    mission = read_mission(PLAN)
    started_s = time.monotonic()
    try:
        with connect(url, timeout_s=CONNECT_TIMEOUT_S) as conn:
            started_s = time.monotonic()  # the upload, not the wait for a first heartbeat
            upload(conn, mission, (MissionType.ALL,))
    except ScoutError as exc:
        return False, time.monotonic() - started_s, str(exc)[:120]
    took_s = time.monotonic() - started_s
    first = 1 if fake.settings.flavor == "ardupilot" else 0
    held = [i.command for i in fake.stored()[first:]] == [i.command for i in mission.items]
    held = held and len(fake.stored(MissionType.FENCE)) == len(mission.fence)
    return held, took_s, "" if held else "verified but the vehicle holds other lists"


def _fresh_trial(flavor: str, loss: float, route: str, seed: int) -> tuple[bool, float, str]:
    """One upload to a fresh fake (a failed trial leaves PX4 busy; trials must not share that),
    through a fresh router when ``route`` is mavproxy. Seeds pair the two routes' trials."""
    from sitl_fakes.autopilot import FakeAutopilot

    fake = FakeAutopilot(flavor=flavor, loss_in=loss, loss_out=loss, seed=seed).start()
    child = None
    try:
        url = fake.connect_url
        if route == "mavproxy":
            port = _free_udp_port()
            child = _router(fake.connect_url, port, tempfile.mkdtemp(prefix="mavproxy-bench-"))
            url = f"udpout:127.0.0.1:{port}"
        return _trial(url, fake)
    finally:
        if child is not None:
            child.close(force=True)
        fake.stop()


GCS_FILE = FIELD / "ardupilot_cmac_copter_navtest.txt"
GCS_WAIT_S = 20.0


def _mavproxy_gcs_trial(loss: float, seed: int) -> bool:
    """MAVProxy itself as the GCS: ``wp load`` of a 21-line ArduPilot file to a fresh fake at
    ``loss``; it counts when the fake holds every item within ``GCS_WAIT_S``."""
    import pexpect

    from sitl_fakes.autopilot import FakeAutopilot

    fake = FakeAutopilot(flavor="ardupilot", loss_in=loss, loss_out=loss, seed=seed).start()
    workdir = tempfile.mkdtemp(prefix="mavproxy-bench-")
    args = ["--master", fake.connect_url, "--mav20", "--source-system", str(MAVPROXY_SYSID)]
    args += ["--default-modules", "wp", "--state-basedir", workdir, "--streamrate", "-1"]
    child = pexpect.spawn("mavproxy.py", args, cwd=workdir, encoding="utf-8", timeout=20)
    try:
        child.expect(r"online system \d+")
        child.sendline(f"wp load {GCS_FILE}")
        want = sum(1 for line in GCS_FILE.read_text().splitlines()[1:] if line.strip())
        deadline = time.monotonic() + GCS_WAIT_S
        while time.monotonic() < deadline:
            if len(fake.stored()) == want and fake.counters.uploads_completed[0]:
                return True
            time.sleep(0.1)
        return False
    except pexpect.ExceptionPexpect:
        return False
    finally:
        child.close(force=True)
        fake.stop()


def run_mavproxy_gcs(trials: int) -> list[tuple[float, int, int]]:
    """(loss, completed, trials) for MAVProxy as the uploading GCS, the reference for how a GCS
    without retransmission fares."""
    out = []
    for loss in LOSSES:
        done = sum(_mavproxy_gcs_trial(loss, seed) for seed in range(trials))
        out.append((loss, done, trials))
        print(f"mavproxy as GCS loss {loss:.0%}: {done}/{trials}", flush=True)
    return out


def run(flavors: tuple[str, ...], trials: int) -> list[dict[str, Any]]:
    rows = []
    for flavor in flavors:
        for loss in LOSSES:
            for route in ("direct", "mavproxy"):
                results = [_fresh_trial(flavor, loss, route, seed) for seed in range(trials)]
                times = [t for ok, t, _ in results if ok]
                rows.append(
                    {
                        "flavor": flavor,
                        "loss": loss,
                        "route": route,
                        "ok": sum(ok for ok, _, _ in results),
                        "trials": trials,
                        "median_s": statistics.median(times) if times else None,
                        "worst_s": max(times) if times else None,
                        "errors": [e for ok, _, e in results if not ok],
                    }
                )
                r = rows[-1]
                print(f"{flavor:9} loss {loss:.0%} {route:8} ok {r['ok']}/{trials} "
                      f"median {r['median_s']} {r['errors'][:1]}", flush=True)  # fmt: skip
    return rows


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def table(rows: list[dict[str, Any]], gcs: list[tuple[float, int, int]], note: str) -> str:
    lines = [
        "Upload + verify of PX4's public geofence test plan (5 mission + 9 fence items) through",
        "`mavproxy.py --out` (the field set-up) against the same upload straight to the fake, at",
        "the same loss on the vehicle's link. Times in seconds over the verified trials.",
        "",
        "| vehicle | loss | direct ok | direct median | via MAVProxy ok | median | worst | "
        "ratio (median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    keyed = {(r["flavor"], r["loss"], r["route"]): r for r in rows}
    for flavor in dict.fromkeys(r["flavor"] for r in rows):
        for loss in LOSSES:
            d, m = keyed.get((flavor, loss, "direct")), keyed.get((flavor, loss, "mavproxy"))
            if d is None or m is None:
                continue
            ratio = (
                f"{m['median_s'] / d['median_s']:.2f}" if m["median_s"] and d["median_s"] else "–"
            )
            direct = f"{d['ok']}/{d['trials']} | {_fmt(d['median_s'])}"
            via = f"{m['ok']}/{m['trials']} | {_fmt(m['median_s'])} | {_fmt(m['worst_s'])}"
            lines.append(f"| {flavor} | {loss:.0%} | {direct} | {via} | {ratio} |")
    failures = [(r["flavor"], r["loss"], r["route"], e) for r in rows for e in r["errors"]]
    lines.append("")
    for flavor, loss, route, error in failures[:6]:
        lines.append(f"- failed ({flavor}, {loss:.0%}, {route}): {error}")
    busy = sum(1 for f in failures if f[0] == "px4" and ("at count" in f[3] or "clear" in f[3]))
    if busy:
        lines.append(
            f"- {busy} PX4 failures are the vehicle staying busy for its 5 s timeout after our "
            "final ACK of a readback was lost (it refuses the next list's COUNT or ignores the "
            "clear): the busy-vehicle handling in the link, with or without the router"
        )
    if gcs:
        shown = ", ".join(f"{loss:.0%}: {done}/{n}" for loss, done, n in gcs)
        lines.append(
            f"\nMAVProxy itself as the GCS (`wp load` of a 21-line ArduPilot file, the fake at the "
            f"same loss, {GCS_WAIT_S:g} s to finish): {shown} completed. It does not re-send a "
            "lost COUNT or last item, so this is how a GCS fails under loss, not a target."
        )
    lines.append(f"\n{note}\n")
    return "\n".join(lines) + "\n"


def write_results(text_block: str) -> None:
    from sections import write_section  # bench/ is on sys.path when a bench runs as a script

    write_section("files", "Field set-up: uploads through MAVProxy", text_block)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="PX4 only, 3 trials per cell")
    parser.add_argument("--trials", type=int, default=None)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    trials = args.trials or (3 if args.quick else TRIALS)
    flavors = ("px4",) if args.quick else ("px4", "ardupilot")
    started_s = time.monotonic()
    rows = run(flavors, trials)
    gcs = run_mavproxy_gcs(trials)
    minutes = (time.monotonic() - started_s) / 60
    note = (
        f"{'quick' if args.quick else 'full'} run: {trials} trials per cell, "
        f"{minutes:.1f} min on a shared 2-core machine"
    )
    block = table(rows, gcs, note)
    print(block)
    if not args.no_write:
        write_results(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
