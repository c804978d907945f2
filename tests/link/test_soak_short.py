"""The short soak (benchmarks/soak_upload.py --short): 50 uploads at 20 % loss, 5 % duplication and
reordering; no silent corruption, judged from the emulator's own stored record, bit for bit against pymavlink's encoding of the plan
(independent of mavsurv.mission.storage)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(240)
def test_short_soak_has_no_silent_corruption_and_almost_no_failures():
    p = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "soak_upload.py"), "--short", "--json"],
                       capture_output=True, text=True, timeout=230, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)["scenarios"]["lossy/mavsurv"]
    assert r["uploads"] == 50 and r["items"] == 4
    assert r["silent_corruptions"] == 0
    assert r["successes"] + r["clean_failures"] == 50
    assert r["successes"] >= 49, r["failure_messages"]  # the full soak's goal is >= 99.5 %
    line = r["link_counters"]
    assert line["in"]["dropped"] > 0 and line["out"]["dropped"] > 0  # the faults really were there
    assert line["in"]["duplicated"] + line["out"]["duplicated"] > 0


@pytest.mark.timeout(120)
def test_soak_shards_over_processes_add_up():
    args = ["--uploads", "6", "--items", "4", "--jobs", "2", "--no-mavsdk", "--sik-uploads", "0", "--sik-clean", "0",
            "--json"]
    p = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "soak_upload.py"), *args],
                       capture_output=True, text=True, timeout=110, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)["scenarios"]["lossy/mavsurv"]
    assert r["shards"] == 2 and r["uploads"] == 6
    assert r["successes"] + r["clean_failures"] == 6 and r["silent_corruptions"] == 0
    sent = r["link_counters"]["in"]
    assert sent["dropped"] > 0 and all(isinstance(v, int) for v in sent.values())


def _soak_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("soak_upload", ROOT / "benchmarks" / "soak_upload.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.timeout(60)
def test_the_judge_sees_a_corruption_a_storage_rule_would_hide():
    """The judge compares the emulator's as-sent record with pymavlink's own encoding of the plan, not with
    mavsurv.mission.storage: a waypoint's param3, which PX4's rule zeroes, changed in storage is still caught."""
    from dataclasses import replace

    import numpy as np

    from mavsurv.emulator import Emulator
    from mavsurv.emulator.storage import change_item, corrupt_mission
    from mavsurv.link.vehicle_link import VehicleLink
    from mavsurv.mission.storage import stored_item

    soak = _soak_module()
    imports = [ln for ln in (ROOT / "benchmarks" / "soak_upload.py").read_text().splitlines()
               if ln.startswith(("from ", "import "))]
    assert not [ln for ln in imports if "mission.storage" in ln or "link.verify" in ln]
    plan = soak.mission(4, 7)
    with Emulator(autopilot="px4", speedup=50) as emu, VehicleLink.connect(f"udpout:{emu.address}",
                                                                           timeout_s=10) as link:
        soak.store_as_sent(emu)
        assert link.upload(plan).verified
        assert soak.stored_ok(emu.mission(0), plan)
        corrupt_mission(emu, change_item(1, param3=7.0))
        stored = emu.mission(0)
    assert stored[1].param3 == 7.0
    # by PX4's rule the two are the same record (pass radius not kept): a rule-based judge would see nothing
    assert stored_item(plan.items[1], "px4") == stored_item(stored[1], "px4")
    assert not soak.stored_ok(stored, plan)
    # one float32 step of altitude, a NaN yaw given a value, a lost item: all caught; the exact record passes
    up = float(np.nextafter(np.float32(plan.items[2].z), np.float32(1e9)))
    assert not soak.stored_ok((*plan.items[:2], replace(plan.items[2], z=up), *plan.items[3:]), plan)
    assert not soak.stored_ok((*plan.items[:3], replace(plan.items[3], param4=0.0)), plan)
    assert not soak.stored_ok(plan.items[:-1], plan)
    assert soak.stored_ok(tuple(plan.items), plan)
