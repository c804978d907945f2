"""Import boundaries of the link part, checked in a fresh interpreter."""

from __future__ import annotations

import subprocess
import sys


def _modules_after(imports: list[str]) -> set[str]:
    code = (
        "import importlib, sys\n"
        f"for m in {imports!r}: importlib.import_module(m)\n"
        "print(' '.join(sorted({k.split('.')[0] for k in sys.modules})))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return set(proc.stdout.split())


def test_pure_helpers_import_no_mavlink() -> None:
    mods = _modules_after(["mavsurv.timelag", "mavsurv.link_verify", "mavsurv.address"])
    assert not {"pymavlink", "mavsdk", "click", "matplotlib"} & mods


def test_mavsdk_and_matplotlib_are_imported_lazily() -> None:
    mods = _modules_after(["mavsurv.link", "mavsurv.link_mavsdk", "mavsurv.fly"])
    assert "pymavlink" in mods
    assert not {"mavsdk", "matplotlib", "click"} & mods


def test_only_the_shim_imports_pymavlink() -> None:
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "mavsurv"
    mine = ["link.py", "link_pump.py", "link_verify.py", "link_mavsdk.py", "_mission_frames.py", "fly.py",
            "timelag.py", "address.py", "cli/vehicle.py"]
    for name in mine:
        text = (root / name).read_text(encoding="utf-8")
        assert "import pymavlink" not in text and "from pymavlink" not in text, name
