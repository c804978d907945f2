"""Soak test of mission uploads over bad links: successes, clean failures, silent corruptions.

Scenarios (each a fresh emulator, PX4 flavour, loopback UDP; in this process, or with ``--jobs N``
in N processes at once, each with its own emulator, link seed and share of the uploads):

* ``lossy``: ``--uploads`` uploads (1,000 by default) of a ``--items``-item mission
  (100) at 20 % loss each way with 5 % duplication and 5 % reordering;
* ``sik-burst``: ``--sik-uploads`` (100) uploads over the ``sik-57600`` profile
  with 10 % burst loss (Gilbert–Elliott, fades of 100 ms on average);
* ``sik-clean``: ``--sik-clean`` (10) uploads over ``sik-57600`` without loss,
  timed against the protocol floor:
  ``items × (RTT + serialisation of one request and one item) + (RTT + COUNT + ACK)``
  where RTT = 2 × (latency + mean jitter).

Every upload sends a slightly different mission (the altitude moves with the upload
number) with ``upload(verify=True)`` (``sik-clean``: ``verify=False``, it is timed).  After each one the emulator's *own* stored
mission is compared with the plan: a success whose stored mission differs is a
**silent corruption**; a failure (a :class:`~mavsurv.errors.MavsurvError`) is a
**clean failure** and its message is tallied.

The judge (:func:`stored_ok`) is independent of :mod:`mavsurv.mission.storage`, which the
client's own read-back verifier uses: were the judge to predict the stored record with
the same rules, a wrong rule (say, one that zeroes a field the vehicle was given) would
make a corrupted field and its prediction agree, in the verifier and in the judge alike.
So the soak's emulator keeps every item exactly as it arrived
(:func:`~mavsurv.emulator.storage.store_as_sent`: no autopilot's rule), and the judge
compares that stored record field by field, bit for bit, with the plan as the wire
carries it: each planned item encoded into MISSION_ITEM_INT by pymavlink and decoded
again (float32 params and altitude, int32 x/y; NaN equal only to NaN), in
:func:`wire_record`.  Nothing of mavsurv's storage rules or verifier is involved, and the
client's verifier meets a vehicle that echoes exactly, which it must accept.  The same scenarios run with MAVSDK
(MissionRaw upload and download as the read-back) as the client, in the same run, as the anchor
(``--no-mavsdk`` skips it).

    python benchmarks/soak_upload.py [--uploads 1000] [--sik-uploads 100] [--items 100] [--jobs N] [--json]
    python benchmarks/soak_upload.py --short      # the slice the test suite runs (50 uploads, 4 items)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import struct
import sys
import time
from collections import Counter
from dataclasses import replace
from typing import Any

from mavsurv.emulator import Emulator
from mavsurv.emulator.radio import PRESETS, LinkProfile
from mavsurv.emulator.storage import store_as_sent
from mavsurv.errors import MavsurvError
from mavsurv.link.vehicle_link import VehicleLink
from mavsurv.mission.items import MavCmd, Mission, MissionItem, deg_to_e7
from mavsurv.wire.dialect import mavlink


def mission(n_items: int, k: int) -> Mission:
    """Take-off, waypoints, land; the altitude depends on ``k`` so consecutive uploads differ."""
    lat0, lon0 = 47.397742, 8.545594
    alt = 20.0 + (k % 97) * 0.25
    items = [MissionItem(seq=0, command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(lat0), y=deg_to_e7(lon0), z=alt,
                         param4=math.nan)]
    for i in range(1, n_items - 1):
        row, col = divmod(i, 10)
        items.append(MissionItem(seq=i, command=MavCmd.NAV_WAYPOINT, param2=2.0, param4=math.nan,
                                 x=deg_to_e7(lat0 + row * 1e-4), y=deg_to_e7(lon0 + col * 1e-4), z=alt))
    items.append(MissionItem(seq=n_items - 1, command=MavCmd.NAV_LAND, x=deg_to_e7(lat0), y=deg_to_e7(lon0),
                             z=0.0, param4=math.nan))
    return Mission(items=tuple(items), home_lat_deg=lat0, home_lon_deg=lon0, home_alt_m=488.0,
                   autopilot="px4", name=f"soak{k}")


def frame_bytes() -> dict[str, int]:
    """Wire sizes (MAVLink 2, unsigned) of the frames of an upload, for the floor."""
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    it = mission(3, 0).items[1]
    return {
        "count": len(mavlink.MAVLink_mission_count_message(1, 1, 100, 0).pack(mav)),
        "request": len(mavlink.MAVLink_mission_request_int_message(1, 1, 57, 0).pack(mav)),
        "item": len(mavlink.MAVLink_mission_item_int_message(1, 1, **it.wire_fields()).pack(mav)),
        "ack": len(mavlink.MAVLink_mission_ack_message(255, 190, 0, 0).pack(mav)),
    }


def floor_s(link: LinkProfile, n_items: int) -> float:
    """The protocol floor of one upload over ``link`` (module docstring)."""
    b = frame_bytes()
    rtt = 2 * (link.latency_s + link.jitter_s / 2)
    per_item = rtt + link.serialisation_s(b["request"]) + link.serialisation_s(b["item"])
    return n_items * per_item + rtt + link.serialisation_s(b["count"]) + link.serialisation_s(b["ack"])


#: The MISSION_ITEM_INT fields the judge compares (``current`` is the vehicle's, not the plan's).
JUDGED = ("seq", "frame", "command", "autocontinue", "param1", "param2", "param3", "param4", "x", "y", "z",
          "mission_type")
_WIRE = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)


def wire_record(item: MissionItem) -> tuple[object, ...]:
    """``item`` as the wire carries it: packed into MISSION_ITEM_INT by pymavlink and decoded again.

    Floats as their float32 bytes (every NaN as one token), so equality is bit for bit.
    """
    packed = mavlink.MAVLink_mission_item_int_message(1, 1, **item.wire_fields()).pack(_WIRE)
    back = _WIRE.decode(bytearray(packed))

    def raw(name: str) -> object:
        v = getattr(back, name)
        if isinstance(v, float):
            return "nan" if math.isnan(v) else struct.pack("<f", v)
        return int(v)

    return tuple(raw(name) for name in JUDGED)


def stored_ok(stored: tuple[MissionItem, ...], plan: Mission) -> bool:
    """The judge: the vehicle's stored record equals the plan bit for bit as MISSION_ITEM_INT carries it."""
    return len(stored) == len(plan.items) and all(
        wire_record(a) == wire_record(b) for a, b in zip(plan.items, stored, strict=True))


def soak(client: str, link: LinkProfile, uploads: int, n_items: int, seed: int, speedup: float = 50.0,
         verify: bool = True, first: int = 0) -> dict[str, Any]:
    """Run ``uploads`` uploads with ``client`` ("mavsurv" or "mavsdk") over ``link``; the tallies.

    ``first`` numbers the uploads (``first + 1`` onwards), so shards send different missions.
    """
    ok = failed = corrupt = 0
    messages: Counter[str] = Counter()
    times: list[float] = []
    acked_lost = 0
    with Emulator(autopilot="px4", speedup=speedup, link=link, seed=seed) as emu:
        store_as_sent(emu)  # an exact echo: the judge below needs no storage rule (module docstring)
        if client == "mavsdk":
            from mavsurv.link.mavsdk_backend import MavsdkLink

            conn: Any = MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=30.0)
        else:
            conn = VehicleLink.connect(f"udpout:{emu.address}", timeout_s=30.0)
        with conn:
            for k in range(uploads):
                plan = mission(n_items, first + k + 1)
                t0 = time.perf_counter()
                try:
                    res = conn.upload(plan, verify=verify)
                except MavsurvError as exc:
                    failed += 1
                    messages[_shape(str(exc))] += 1
                    continue
                times.append(time.perf_counter() - t0)
                acked_lost += not res.acknowledged
                # Judge from the vehicle's own storage, not from the client's read-back.
                if stored_ok(emu.mission(0), plan):
                    ok += 1
                else:
                    corrupt += 1
        line = {"in": emu.faults_in.counters(), "out": emu.faults_out.counters()}
        parse_errors = emu.parse_errors
    return {
        "client": client, "uploads": uploads, "items": n_items, "successes": ok, "clean_failures": failed,
        "silent_corruptions": corrupt, "final_ack_lost": acked_lost, "failure_messages": dict(messages),
        "times_s": times, "link_counters": line, "emulator_parse_errors": parse_errors,
    }


def _add_counters(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    return {k: (_add_counters(a[k], b[k]) if isinstance(a[k], dict) else a[k] + b[k]) for k in a}


def merge(parts: list[dict[str, Any]]) -> dict[str, Any]:
    """One tally from the tallies of several shards (sums; median and p95 over all upload times)."""
    out = dict(parts[0])
    for key in ("uploads", "successes", "clean_failures", "silent_corruptions", "final_ack_lost",
                "emulator_parse_errors"):
        out[key] = sum(p[key] for p in parts)
    messages: Counter[str] = Counter()
    for p in parts:
        messages.update(p["failure_messages"])
    out["failure_messages"] = dict(messages)
    out["times_s"] = [t for p in parts for t in p["times_s"]]
    out["link_counters"] = parts[0]["link_counters"]
    for p in parts[1:]:
        out["link_counters"] = _add_counters(out["link_counters"], p["link_counters"])
    times = sorted(out["times_s"])
    out["median_s"] = statistics.median(times) if times else math.nan
    out["p95_s"] = times[max(0, math.ceil(0.95 * len(times)) - 1)] if times else math.nan
    out["shards"] = len(parts)
    return out


def soak_sharded(client: str, link: LinkProfile, uploads: int, n_items: int, seed: int, speedup: float,
                 verify: bool, jobs: int) -> dict[str, Any]:
    """:func:`soak` split over ``jobs`` processes, each with its own emulator and link seed.

    The uploads wait on the vehicle's timers far more than they compute (a lossy session
    uses ~16 % of a core), so several sessions at once shorten the soak without changing
    what one session sees; the CPU they share only makes each link slower.
    """
    jobs = max(1, min(jobs, uploads))
    if jobs == 1:
        return merge([soak(client, link, uploads, n_items, seed, speedup, verify)])
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    sizes = [uploads // jobs + (i < uploads % jobs) for i in range(jobs)]
    starts = [sum(sizes[:i]) for i in range(jobs)]
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futs = [pool.submit(soak, client, link, n, n_items, seed * 1000 + i, speedup, verify, first)
                for i, (n, first) in enumerate(zip(sizes, starts, strict=True))]
        return merge([f.result() for f in futs])


def _shape(message: str) -> str:
    """A failure message without its numbers (address, item), for tallying."""
    out = []
    for word in message.split():
        out.append("N" if any(c.isdigit() for c in word) and not word.startswith("MAV_") else word)
    return " ".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--uploads", type=int, default=1000)
    ap.add_argument("--sik-uploads", type=int, default=100)
    ap.add_argument("--sik-clean", type=int, default=10)
    ap.add_argument("--items", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-mavsdk", action="store_true")
    ap.add_argument("--mavsdk-share", type=float, default=1.0,
                    help="MAVSDK runs this share of each scenario's uploads (time box).")
    ap.add_argument("--jobs", type=int, default=1,
                    help="Concurrent sessions (processes, each with its own emulator) for the lossy and "
                         "burst scenarios; sik-clean, which is timed, always runs alone.")
    ap.add_argument("--mavsdk-jobs", type=int, default=None,
                    help="Concurrent MAVSDK sessions (default: --jobs); its lossy uploads take ~3x longer.")
    ap.add_argument("--short", action="store_true", help="The test-suite slice: 50 lossy uploads of 4 items.")
    ap.add_argument("--json", action="store_true", help="Print one JSON object.")
    a = ap.parse_args(argv)
    if a.short:
        a.uploads, a.sik_uploads, a.sik_clean, a.items, a.no_mavsdk = 50, 0, 0, 4, True
    lossy = LinkProfile(loss=0.2, duplicate=0.05, reorder=0.05)
    sik = PRESETS["sik-57600"]
    sik_burst = replace(sik, burst_loss=0.1)
    clients = ["mavsurv"] + ([] if a.no_mavsdk else ["mavsdk"])
    report: dict[str, Any] = {"machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
                              "command": "python benchmarks/soak_upload.py " + " ".join(argv or sys.argv[1:]),
                              "scenarios": {}}
    scenarios = [("lossy", lossy, a.uploads, 50.0, True), ("sik-burst", sik_burst, a.sik_uploads, 1.0, True),
                 ("sik-clean", sik, a.sik_clean, 1.0, False)]
    for name, link, n, speedup, verify in scenarios:
        if n <= 0:
            continue
        for client in clients:
            t0 = time.perf_counter()
            runs = n if client == "mavsurv" else max(1, round(n * a.mavsdk_share))
            jobs = a.jobs if client == "mavsurv" or a.mavsdk_jobs is None else a.mavsdk_jobs
            r = soak_sharded(client, link, runs, a.items, a.seed, speedup, verify, jobs if verify else 1)
            r["verify"] = verify
            r["wall_s"] = round(time.perf_counter() - t0, 1)
            if name.startswith("sik"):
                r["floor_s"] = floor_s(link, a.items)
                r["median_over_floor"] = r["median_s"] / r["floor_s"] if math.isfinite(r["median_s"]) else None
            report["scenarios"][f"{name}/{client}"] = r
            if not a.json:
                _print(f"{name}/{client}", r)
    if a.json:
        for r in report["scenarios"].values():
            r.pop("times_s")
        print(json.dumps(report, indent=1, default=str))
    return 0


def _print(label: str, r: dict[str, Any]) -> None:
    n = r["uploads"]
    print(f"{label}: {r['successes']}/{n} successes ({100 * r['successes'] / n:.1f} %), "
          f"{r['clean_failures']} clean failures, {r['silent_corruptions']} silent corruptions, "
          f"final ACK lost {r['final_ack_lost']}; median {r['median_s']:.3f} s, p95 {r['p95_s']:.3f} s, "
          f"wall {r['wall_s']} s ({r['shards']} concurrent session(s))")
    if "floor_s" in r:
        ratio = r["median_over_floor"]
        print(f"  floor {r['floor_s']:.3f} s, median/floor " + (f"{ratio:.2f}" if ratio is not None else "n/a"))
    for msg, count in sorted(r["failure_messages"].items(), key=lambda kv: -kv[1])[:5]:
        print(f"  {count} x {msg}")
    sys.stdout.flush()


if __name__ == "__main__":
    sys.exit(main())
