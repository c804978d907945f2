"""Screenshots of the plan view and the live watch page for docs/view.md (headless Debian Chromium).

    python benchmarks/view_screenshots.py [--out docs/figures]

The plan view: ``mavsurv view missions/harbour-patrol-12x12/route.json``.  The live page:
``mavsurv watch`` against an emulator flying the harbour patrol at 10x, shot mid-flight.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from mavsurv.emulator import Emulator
    from mavsurv.planning.route import Route

    cli = [sys.executable, "-m", "mavsurv"]
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        page = browser.new_page(viewport={"width": 1300, "height": 900})
        html = Path(tmp) / "harbour.html"
        subprocess.run([*cli, "view", "missions/harbour-patrol-12x12/route.json", "-o", str(html)], cwd=ROOT,
                       check=True)
        page.goto(html.as_uri())
        page.locator('[data-kind="target"][data-name="crane"] circle').hover()
        page.screenshot(path=str(args.out / "view-harbour.png"))
        print(f"wrote {args.out / 'view-harbour.png'}")

        route = ROOT / "missions" / "harbour-patrol-12x12" / "route.json"
        m = Route.read(route).survey_map
        lat, lon = m.grid.cell_to_latlon(m.start)
        with Emulator(home=(lat, lon, m.grid.alt_m), speedup=10.0) as emu:
            watch = subprocess.Popen([*cli, "watch", "--udp", emu.address, "--plan", str(route), "--http",
                                      "127.0.0.1:0"], cwd=ROOT, stderr=subprocess.PIPE, text=True)
            try:
                found = re.search(r"at (http://\S+)", watch.stderr.readline() if watch.stderr else "")
                if found is None:
                    raise SystemExit("watch did not start")
                page.goto(found.group(1))
                subprocess.run([*cli, "upload", str(route), "--udp", emu.address, "--start", "-q"], cwd=ROOT,
                               check=True)
                time.sleep(20)
                page.screenshot(path=str(args.out / "watch-harbour.png"))
                print(f"wrote {args.out / 'watch-harbour.png'}")
            finally:
                watch.terminate()
                watch.wait(timeout=10)
        browser.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
