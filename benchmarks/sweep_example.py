"""The worked example of docs/sweeps.md: a sweep of the bundled maps, its table and plots.

Runs ``mavsurv sweep missions/*.yaml --seeds 20 --out out/sweep-example`` (each map's own
objective, every method of it), prints summary.md and copies the two plots to docs/figures/.

    python benchmarks/sweep_example.py
"""

from __future__ import annotations

import glob
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    out = ROOT / "out" / "sweep-example"
    shutil.rmtree(out, ignore_errors=True)
    maps = sorted(glob.glob(str(ROOT / "missions" / "*.yaml")))
    cmd = [sys.executable, "-m", "mavsurv", "sweep", *maps, "--seeds", "20", "--out", str(out), "-q"]
    proc = subprocess.run(cmd, cwd=ROOT, check=False, capture_output=True, text=True)
    print(proc.stdout, proc.stderr, sep="")
    if proc.returncode != 0:
        return proc.returncode
    for name in ("quality_per_map.png", "quality_vs_time.png"):
        shutil.copyfile(out / name, ROOT / "docs" / "figures" / f"sweep-{name.replace('_', '-')}")
    print((out / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
