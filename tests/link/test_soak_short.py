"""The short soak (benchmarks/soak_upload.py --short): 50 uploads at 20 % loss, 5 % duplication and
reordering; no silent corruption, judged from the emulator's own stored mission."""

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
