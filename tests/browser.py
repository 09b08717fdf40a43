"""A real headless Chromium for page tests: Debian's ``chromium`` driven by Playwright.

Playwright's own browser downloads are not used: the system executable is, as a field machine
has it. Where Chromium or Playwright is missing, each browser test is skipped with one line that
says which and how to install it; every other test still runs.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM_CANDIDATES = ("chromium", "chromium-browser", "google-chrome")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
"""Headless and quiet: no sandbox (CI runs as root) and no calls home on a closed network."""
PAGE_READY_TIMEOUT_MS = 15_000


def chromium_path() -> str | None:
    for name in CHROMIUM_CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.fixture(scope="session")
def chromium() -> Iterator[Any]:
    """One headless Chromium for the session."""
    path = chromium_path()
    if path is None:
        pytest.skip("browser tests need Chromium: apt-get install chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("browser tests need Playwright: pip install playwright")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


class OpenedPage:
    """A page opened in Chromium, with every console message and page error it produced."""

    def __init__(self, browser: Any, html: Path, viewport: tuple[int, int] = (1200, 800)) -> None:
        self.page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
        self.console: list[tuple[str, str]] = []
        self.requests: list[str] = []
        self.page.on("console", lambda m: self.console.append((m.type, m.text)))
        self.page.on("pageerror", lambda e: self.console.append(("pageerror", str(e))))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(html.resolve().as_uri())
        self.page.wait_for_function(
            "window.scoutgcsPage && window.scoutgcsPage.ready", timeout=PAGE_READY_TIMEOUT_MS
        )

    @property
    def errors(self) -> list[tuple[str, str]]:
        return [(kind, text) for kind, text in self.console if kind in ("error", "pageerror")]

    def close(self) -> None:
        self.page.close()
