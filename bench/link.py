"""Link benchmark: upload + verify time and success vs mission size and packet loss.

Run ``python bench/link.py`` (12 cells x 20 trials, about 15 minutes; ``--quick`` runs 5 trials a
cell; ``--matrix`` the wider 45-cell plan of sizes and losses; ``--worst --trials 10`` scoutgcs
with and without ``--no-verify`` against MAVSDK's server at 0 and 20 % loss, judged by its worst
trial; ``--client``/``--server`` keep only the cells of one ground client or vehicle, e.g. to try a
change of the uploader). Each trial
starts its own vehicle (our fake autopilot in PX4 flavour, or MAVSDK's MissionRawServer), a
LinkProxy with the given loss on *each* direction and 30 ms one-way latency, and one ground
client: ours (scoutgcs.link.client.upload, which verifies by download) or MAVSDK's
(MissionRaw.upload_mission, then download_mission). A trial succeeds only when the client says so
*and* the vehicle holds the items (readback rules); a client success with wrong vehicle contents is
counted as a false success. Trials of one cell run concurrently in separate processes (they are
latency bound, not CPU bound). The seeded random-fault soak uploads to the fake with random faults
and no proxy. The table goes into bench/RESULTS.md between the link markers; the rest of the file
is kept.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import socket
import statistics
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

os.environ.setdefault("MAVLINK20", "1")

LATENCY_S = 0.03
NOMINAL_RTT_S = 2 * LATENCY_S
TRIALS = 20
QUICK_TRIALS = 5
TAIL_LOSSES = (0.0, 0.10, 0.20)
WORST_RATIO = 2.5
"""The worst trial at 20 % loss against the loss-free median (a lost final ACK must not cost a
second upload)."""
CONNECT_TIMEOUT_S = 10.0
HOME_E7 = (473977420, 85455940)
SOAK_UPLOADS = 200
SOAK_SEED = 20240


@dataclass(frozen=True)
class Cell:
    client: str  # ours | mavsdk
    server: str  # fake | mavsdk
    n: int
    loss: float


def tail_plan() -> list[Cell]:
    """N = 100 at 0, 10 and 20 % loss, every client against every vehicle: the cells whose
    medians and tails (p95, max) the issue's targets are about."""
    return [
        Cell(client, server, 100, loss)
        for client in ("ours", "mavsdk")
        for server in ("fake", "mavsdk")
        for loss in TAIL_LOSSES
    ]


def worst_plan() -> list[Cell]:
    """N = 100 against MAVSDK's server (it never repeats a lost final ACK) loss-free and at 20 %
    loss, with and without the verifying download: the worst trial against the loss-free p50."""
    return [
        Cell(client, "mavsdk", 100, loss) for client in ("ours", "ours-nv") for loss in (0.0, 0.20)
    ]


def matrix_plan() -> list[Cell]:
    """N = 10 and 100 at every loss for all four client/vehicle pairs; N = 500 loss-free for all
    and at 10 % loss for ours against the fake (each 500-item trial takes about a minute)."""
    cells = []
    for client in ("ours", "mavsdk"):
        for server in ("fake", "mavsdk"):
            for loss in (0.0, 0.05, 0.10, 0.20, 0.30):
                cells.append(Cell(client, server, 10, loss))
                cells.append(Cell(client, server, 100, loss))
            cells.append(Cell(client, server, 500, 0.0))
    cells.append(Cell("ours", "fake", 500, 0.10))
    return cells


def _items(n: int) -> list[Any]:
    from scoutgcs.mission.items import MavCmd, MavFrame, MissionItem

    return [
        MissionItem(
            seq=seq,
            frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            command=MavCmd.NAV_WAYPOINT,
            current=int(seq == 0),
            x=HOME_E7[0] + 37 * seq,
            y=HOME_E7[1] - 11 * seq,
            z=30.0 + 0.25 * (seq % 40),
        )
        for seq in range(n)
    ]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _to_ours(item: Any) -> Any:
    from scoutgcs.mission.items import MissionItem

    return MissionItem.from_wire(item)


class _MavsdkServer:
    def __init__(self) -> None:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw_server import MissionRawServer

        self.port = _free_udp_port()
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        self.sdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        self.server = MissionRawServer(self.sdk.server_component())
        self.received: list[Any] = []
        self.server.subscribe_incoming_mission(self._got)

    def _got(self, result: Any, plan: Any, _user: Any) -> None:
        self.received = [_to_ours(i) for i in plan.mission_items]

    @property
    def target_url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def stored(self) -> list[Any]:
        return list(self.received)

    def close(self) -> None:
        self.server.destroy()
        self.sdk.destroy()


def run_trial(cell: Cell, seed: int) -> dict[str, Any]:
    """One upload + verify through a fresh proxy and vehicle; never raises."""
    import logging

    from scoutgcs.link.readback import readback_differences
    from scoutgcs.mission.items import Autopilot, Mission
    from sitl_fakes.autopilot import FakeAutopilot
    from sitl_fakes.proxy import LinkProxy

    logging.disable(logging.CRITICAL)
    items = _items(cell.n)
    out: dict[str, Any] = {"ok": False, "false_success": False, "upload_s": None, "error": ""}
    vehicle: Any = None
    proxy: Any = None
    try:
        if cell.server == "fake":
            vehicle = FakeAutopilot("udpin:127.0.0.1:0", flavor="px4", seed=seed).start()
            target = vehicle.connect_url
        else:
            vehicle = _MavsdkServer()
            target = vehicle.target_url
        proxy = LinkProxy(
            "udpin:127.0.0.1:0", target, loss=cell.loss, latency_s=LATENCY_S, seed=seed
        ).start()
        started_s = time.monotonic()
        if cell.client in ("ours", "ours-nv"):
            from scoutgcs.link.client import upload
            from scoutgcs.link.connection import connect

            mission = Mission(items=tuple(items), autopilot=Autopilot.GENERIC)
            with connect(proxy.connect_url, timeout_s=CONNECT_TIMEOUT_S) as conn:
                t0 = time.monotonic()
                report = upload(conn, mission, verify=cell.client == "ours")
            listed = report.lists[0]
            out.update(
                upload_s=listed.upload_s,
                verify_s=listed.verify_s,
                total_s=time.monotonic() - t0,
                rtt_s=report.rtt_s,
                attempts=listed.attempts,
            )
            client_ok = True
        else:
            client_ok = _mavsdk_client(proxy.connect_url, items, out)
        out["wall_s"] = time.monotonic() - started_s
        if client_ok:
            time.sleep(0.05)  # let the MAVSDK server's callback land
            diffs = readback_differences(items, vehicle.stored(), Autopilot.PX4)
            out["ok"] = not diffs
            out["false_success"] = bool(diffs)
            if diffs:
                out["error"] = "FALSE SUCCESS: " + "; ".join(diffs[:2])
    except Exception as exc:  # a benchmark records every failure and keeps going
        text = f"{type(exc).__name__}: {exc}".splitlines()[0]
        out["error"] = text.split("; params")[0][:160]
        if not str(exc):
            out["error"] += traceback.format_exc(limit=1).splitlines()[-1]
    finally:
        if proxy is not None:
            proxy.stop()
        if vehicle is not None:
            (vehicle.close if cell.server == "mavsdk" else vehicle.stop)()
    return out


def _mavsdk_client(url: str, items: list[Any], out: dict[str, Any]) -> bool:
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionItem, MissionRaw

    from scoutgcs.link.readback import readback_differences
    from scoutgcs.mission.items import Autopilot

    host_port = url.split(":", 1)[1]
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpout://{host_port}")
        system = sdk.first_autopilot(CONNECT_TIMEOUT_S)
        if system is None:
            raise RuntimeError("MAVSDK found no autopilot")
        raw = MissionRaw(system)
        theirs = [MissionItem(**i.wire_fields()) for i in items]
        t0 = time.monotonic()
        raw.upload_mission(theirs)
        t1 = time.monotonic()
        got = [_to_ours(i) for i in raw.download_mission()]
        t2 = time.monotonic()
        out.update(upload_s=t1 - t0, verify_s=t2 - t1, total_s=t2 - t0)
        diffs = readback_differences(items, got, Autopilot.PX4)
        if diffs:
            raise RuntimeError("MAVSDK download differs: " + diffs[0])
        raw.destroy()
        return True
    finally:
        sdk.destroy()


def run_cell(pool: ProcessPoolExecutor, cell: Cell, trials: int) -> dict[str, Any]:
    futures = [pool.submit(run_trial, cell, 1000 * cell.n + int(cell.loss * 100) * 7 + t)
               for t in range(trials)]  # fmt: skip
    results = [f.result() for f in futures]
    ok = [r for r in results if r["ok"]]
    summary: dict[str, Any] = {
        "cell": cell,
        "trials": trials,
        "success": len(ok),
        "false_success": sum(r["false_success"] for r in results),
        "errors": sorted({r["error"] for r in results if r["error"]}),
    }
    for key in ("upload_s", "verify_s", "total_s"):
        values = sorted(r[key] for r in ok if r.get(key) is not None)
        summary[key] = statistics.median(values) if values else None
        summary[f"{key}_p95"] = _nearest_rank(values, 0.95) if values else None
        summary[f"{key}_max"] = values[-1] if values else None
    rtts = [r["rtt_s"] for r in ok if r.get("rtt_s")]
    summary["rtt_s"] = statistics.median(rtts) if rtts else None
    return summary


def _nearest_rank(ordered: list[float], q: float) -> float:
    """The q-quantile by nearest rank (p95 of 20 trials is the 19th value)."""
    import math

    return ordered[max(0, math.ceil(q * len(ordered)) - 1)]


def soak_specs(count: int) -> list[dict[str, Any]]:
    """The soak's trials, drawn from one seeded generator (so a failing trial can be replayed)."""
    import numpy as np

    rng = np.random.default_rng(SOAK_SEED)
    specs = []
    for trial in range(count):
        faults: dict[str, Any] = {
            "loss_in": float(rng.choice([0.0, 0.05, 0.1, 0.2, 0.3])),
            "loss_out": float(rng.choice([0.0, 0.05, 0.1, 0.2, 0.3])),
            "duplicate": float(rng.choice([0.0, 0.05, 0.2])),
            "reorder": float(rng.choice([0.0, 0.05, 0.2])),
            "latency_s": float(rng.choice([0.0, 0.005, 0.02])),
        }
        roll = rng.random()
        if roll < 0.15:
            faults["reject_with"] = int(rng.choice([1, 2, 3, 4, 5, 14]))
            faults["reject_at_seq"] = int(rng.integers(0, 6))
        elif roll < 0.25:
            faults["reboot_at_seq"] = int(rng.integers(1, 6))
            faults["reboot_s"] = 0.5
        specs.append(
            {
                "trial": trial,
                "flavor": str(rng.choice(["ardupilot", "px4"])),
                "n": int(rng.integers(2, 40)),
                "faults": faults,
            }
        )
    return specs


def soak_trial(spec: dict[str, Any]) -> tuple[str, str]:
    """One soak upload: ("verified" | "failed" | "unclear" | "false_success", reason)."""
    from scoutgcs.config import LinkSettings
    from scoutgcs.errors import TransferFailed
    from scoutgcs.link.client import upload
    from scoutgcs.link.connection import connect
    from scoutgcs.link.readback import readback_differences
    from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem
    from sitl_fakes.autopilot import FakeAutopilot

    settings = LinkSettings(max_retries=8, upload_attempts=2, total_timeout_s=15.0)
    autopilot = Autopilot.ARDUPILOT if spec["flavor"] == "ardupilot" else Autopilot.PX4
    items = []
    for seq in range(spec["n"]):
        if seq == 0 and autopilot == Autopilot.ARDUPILOT:
            items.append(MissionItem(0, MavFrame.GLOBAL, MavCmd.NAV_WAYPOINT, current=1,
                                     x=HOME_E7[0], y=HOME_E7[1], z=488.0))  # fmt: skip
            continue
        items.append(MissionItem(seq, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_WAYPOINT,
                                 current=int(seq == 0), x=HOME_E7[0] + 41 * seq,
                                 y=HOME_E7[1] + 13 * seq, z=20.0 + seq))  # fmt: skip
    with FakeAutopilot(
        "udpin:127.0.0.1:0", flavor=spec["flavor"], seed=spec["trial"], **spec["faults"]
    ) as fake:
        try:
            with connect(fake.connect_url, timeout_s=CONNECT_TIMEOUT_S) as conn:
                upload(conn, Mission(items=tuple(items), autopilot=autopilot), settings=settings)
        except TransferFailed as exc:
            text = str(exc)
            clear = "failed at" in text or "verify" in text
            reason = text.split(": ", 1)[1][:60] if ": " in text else text[:60]
            return ("failed" if clear else "unclear", reason)
        diffs = readback_differences(items, fake.stored(), autopilot)
    return ("false_success", diffs[0]) if diffs else ("verified", "")


def run_soak(pool: ProcessPoolExecutor, count: int) -> dict[str, Any]:
    """Seeded random faults against the fake (no proxy): verified identical, or a clear failure."""
    started_s = time.monotonic()
    outcomes = list(pool.map(soak_trial, soak_specs(count)))
    tally: dict[str, Any] = {k: 0 for k in ("verified", "failed", "unclear", "false_success")}
    reasons: dict[str, int] = {}
    for kind, reason in outcomes:
        tally[kind] += 1
        if reason:
            reasons[reason] = reasons.get(reason, 0) + 1
    tally["count"] = count
    tally["wall_s"] = time.monotonic() - started_s
    tally["reasons"] = sorted(reasons.items(), key=lambda kv: -kv[1])[:6]
    return tally


def _fmt(value: float | None, digits: int = 2) -> str:
    return "" if value is None else f"{value:.{digits}f}"


def _trio(s: dict[str, Any], key: str) -> str:
    return " / ".join(_fmt(s.get(k)) for k in (key, f"{key}_p95", f"{key}_max"))


def render(summaries: list[dict[str, Any]], soak: dict[str, Any] | None, note: str) -> str:
    lines = [
        f"_{note}_",
        "",
        "Loss is per direction; one-way latency 30 ms (nominal round trip 60 ms). Times are",
        "p50 / p95 / max over the successful trials (p95 by nearest rank); `total` is upload",
        "plus the verifying download. `p95 vs loss-free` divides a cell's p95 by the p50 of the",
        "same client and vehicle without loss. MAVSDK's server never re-sends a lost final ACK",
        "and abandons a transfer after 5 repeats of one request; scoutgcs settles a lost final",
        "ACK by reading the list back (with --no-verify, by one count query) instead of",
        "uploading it again.",
        "",
        "| client | vehicle | N | loss | success | upload s p50 / p95 / max | total s p50 / p95 / "
        "max | p95 vs loss-free (upload, total) | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        c = s["cell"]
        success = f"{s['success']}/{s['trials']}"
        if s["false_success"]:
            success += f" ({s['false_success']} FALSE)"
        errors = "; ".join(e[:90] for e in s["errors"][:2]).replace("|", "/")
        server = "fake (PX4)" if c.server == "fake" else "MAVSDK server"
        client = {"ours": "scoutgcs", "ours-nv": "scoutgcs --no-verify"}.get(
            c.client, "MAVSDK MissionRaw"
        )
        ratios = ", ".join(_fmt(_vs_free(summaries, s, key)) for key in ("upload_s", "total_s"))
        lines.append(
            f"| {client} | {server} | {c.n} | {c.loss:.0%} | {success} | {_trio(s, 'upload_s')} "
            f"| {_trio(s, 'total_s')} | {ratios} | {errors} |"
        )
    lines += ["", *targets(summaries)]
    if soak is not None:
        lines += [
            "",
            f"Random-fault soak against the fake (seed {SOAK_SEED}, {soak['count']} uploads, "
            f"{soak['wall_s']:.0f} s): {soak['verified']} verified identical, {soak['failed']} "
            f"failed with a diagnosis, {soak['unclear']} failed unclearly, "
            f"**{soak['false_success']} false successes**.",
            "Most common failure reasons: "
            + "; ".join(f"{k} ({v})" for k, v in soak["reasons"]).replace("|", "/"),
        ]
    return "\n".join(lines) + "\n"


def _vs_free(summaries: list[dict[str, Any]], s: dict[str, Any], key: str) -> float | None:
    c = s["cell"]
    base = next((b for b in summaries if b["cell"] == Cell(c.client, c.server, c.n, 0.0)), None)
    if base is None or base.get(key) is None or s.get(f"{key}_p95") is None:
        return None
    return float(s[f"{key}_p95"]) / float(base[key])


def targets(summaries: list[dict[str, Any]]) -> list[str]:
    """The issue's tail targets for scoutgcs, against the fake and MAVSDK's server."""
    out = ["Targets (scoutgcs, N = 100; p95 against the loss-free p50):"]
    for client, label in (("ours", "with the readback"), ("ours-nv", "with --no-verify")):
        lossy = next((x for x in summaries if x["cell"] == Cell(client, "mavsdk", 100, 0.20)), None)
        free = next((x for x in summaries if x["cell"] == Cell(client, "mavsdk", 100, 0.0)), None)
        if lossy is None or free is None or not free.get("total_s") or not lossy.get("total_s"):
            continue
        worst = float(lossy["total_s_max"]) / float(free["total_s"])
        all_ok = lossy["success"] == lossy["trials"]
        verdict = "met" if all_ok and worst <= WORST_RATIO else "MISSED"
        out.append(
            f"- MAVSDK server, 20 % loss, {label}: worst of {lossy['trials']} trials "
            f"{worst:.2f} x the loss-free p50 (target <= {WORST_RATIO:g} x, "
            f"{lossy['success']}/{lossy['trials']} succeeded: {verdict})"
        )
    for server, label in (("mavsdk", "MAVSDK server"), ("fake", "fake (PX4)")):
        cells = {
            s["cell"].loss: s
            for s in summaries
            if (s["cell"].client, s["cell"].server, s["cell"].n) == ("ours", server, 100)
        }
        ten, twenty = cells.get(0.10), cells.get(0.20)
        if ten is not None:
            r_up, r_total = (_vs_free(summaries, ten, k) for k in ("upload_s", "total_s"))
            if r_up is not None and r_total is not None:
                verdict = "met" if r_up <= 1.6 else "MISSED"
                out.append(
                    f"- {label}, 10 % loss, p95 <= 1.6 x: upload {r_up:.2f}, total "
                    f"{r_total:.2f} ({verdict} for the upload)"
                )
        if twenty is not None:
            r_up, r_total = (_vs_free(summaries, twenty, k) for k in ("upload_s", "total_s"))
            all_ok = twenty["success"] == twenty["trials"]
            if r_up is not None and r_total is not None:
                verdict = "met" if all_ok and r_up <= 2.5 else "MISSED"
                out.append(
                    f"- {label}, 20 % loss, 100 % success and p95 <= 2.5 x: "
                    f"{twenty['success']}/{twenty['trials']}, upload {r_up:.2f}, total "
                    f"{r_total:.2f} ({verdict} for the upload)"
                )
    return out


def write_results(table: str, worst: bool = False) -> None:
    """Replace only the text between the link markers (re-read just before writing); the
    ``--worst`` plan has its own section."""
    from bench.sections import write_section

    if worst:
        write_section("link-worst", "Vehicle link: the worst trial at 20 % loss", table)
    else:
        write_section("link", "Vehicle link", table)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_TRIALS} trials a cell")
    parser.add_argument("--matrix", action="store_true", help="the 45-cell plan of sizes/losses")
    parser.add_argument(
        "--worst",
        action="store_true",
        help="scoutgcs with and without --no-verify against MAVSDK's server at 0 and 20 %% loss",
    )
    parser.add_argument("--trials", type=int, default=None, help=f"default {TRIALS}")
    parser.add_argument("--jobs", type=int, default=5, help="concurrent trial processes")
    parser.add_argument("--soak", type=int, default=None, help="soak uploads (default 200/40)")
    parser.add_argument("--no-write", action="store_true", help="print only")
    parser.add_argument(
        "--client", choices=("ours", "ours-nv", "mavsdk"), help="only this ground client"
    )
    parser.add_argument("--server", choices=("fake", "mavsdk"), help="only this vehicle")
    args = parser.parse_args(argv)
    cells = [
        cell
        for cell in (worst_plan() if args.worst else matrix_plan() if args.matrix else tail_plan())
        if args.client in (None, cell.client) and args.server in (None, cell.server)
    ]
    if args.trials is None:
        args.trials = QUICK_TRIALS if args.quick else TRIALS
    soak_count = args.soak if args.soak is not None else (40 if args.quick else SOAK_UPLOADS)
    started_s = time.monotonic()
    summaries = []
    ctx = multiprocessing.get_context("spawn")  # MAVSDK's C++ threads do not survive fork
    with ProcessPoolExecutor(max_workers=args.jobs, mp_context=ctx) as pool:
        for cell in cells:
            s = run_cell(pool, cell, args.trials)
            summaries.append(s)
            print(
                f"{cell.client:6} {cell.server:6} N={cell.n:3} loss={cell.loss:.0%} "
                f"ok {s['success']}/{s['trials']} up {_fmt(s['upload_s'])} "
                f"verify {_fmt(s['verify_s'])} {s['errors'][:1]}",
                flush=True,
            )
        soak = run_soak(pool, soak_count) if soak_count > 0 else None
    if soak is not None:
        print(f"soak: {soak}", flush=True)
    minutes = (time.monotonic() - started_s) / 60
    note = (
        f"{'quick' if args.quick else 'full'} run: {len(cells)} cells x {args.trials} trials, "
        f"{args.jobs} concurrent, {minutes:.1f} min on a shared 2-core machine"
    )
    table = render(summaries, soak, note)
    print(table)
    if not args.no_write:
        write_results(table, worst=args.worst)
    return 0


if __name__ == "__main__":
    sys.exit(main())
