"""A headless Debian Chromium driven by Playwright, shared by the view tests.

Playwright's own browser download does not work here; the system's ``chromium``
(Debian package, installed by ``.ci/run``) is launched by path.  A page is loaded
with every request recorded, so a test can prove that nothing left the machine.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = os.environ.get("MAVSURV_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    if not Path(CHROMIUM).exists():
        pytest.fail(f"no Chromium at {CHROMIUM}: install Debian's 'chromium' package (.ci/run does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@dataclass
class LoadedPage:
    """A page with every request and every console error it caused."""

    page: Any
    requests: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)


@pytest.fixture
def open_page(browser: Any) -> Iterator[Any]:
    contexts = []

    def _open(url: str) -> LoadedPage:
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
        contexts.append(ctx)
        page = ctx.new_page()
        lp = LoadedPage(page)
        page.on("request", lambda r: lp.requests.append(r.url))
        page.on("console", lambda m: lp.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: lp.errors.append(str(e)))
        page.goto(url, wait_until="load")
        return lp

    yield _open
    for ctx in contexts:
        ctx.close()
