"""Headless Chromium driven by Playwright, pointed at the system's browser.

The browser is Debian's ``chromium`` (``tools/bootstrap.py`` installs it where it can);
Playwright's own browser download (``playwright install``) is never used. Each launch
gets a fresh profile folder, and the flags keep Chromium off the network (no component
updates, sync, QUIC or background requests): the HUD page is all it talks to.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

CANDIDATES = ("chromium", "chromium-browser")
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # A driver display is always in front: no background throttling of timers and frames.
    "--disable-background-timer-throttling",
    "--disable-renderer-backgrounding",
    "--disable-backgrounding-occluded-windows",
)
INSTALL_HINT = (
    "install Debian's Chromium (as root: apt-get update && apt-get install -y chromium) "
    "or set IMPORTANCE_CHROMIUM to a Chromium binary; also the Python package playwright "
    "(requirements/dev.txt; never `playwright install`)"
)


class BrowserMissingError(RuntimeError):
    """No usable Chromium or Playwright; the message says what to install."""


def chromium_path() -> Path:
    """The Chromium binary: ``$IMPORTANCE_CHROMIUM``, else ``chromium`` on PATH.

    :raises BrowserMissingError: naming what to install.
    """
    override = os.environ.get("IMPORTANCE_CHROMIUM")
    if override:
        if not os.access(override, os.X_OK):
            raise BrowserMissingError(f"IMPORTANCE_CHROMIUM={override} is not executable")
        return Path(override)
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return Path(found)
        if os.access(f"/usr/bin/{name}", os.X_OK):  # PATH may be minimal (colcon, CI)
            return Path(f"/usr/bin/{name}")
    raise BrowserMissingError(f"no Chromium found; {INSTALL_HINT}")


@contextmanager
def browser_page(width: int = 920, height: int = 600) -> Iterator[Any]:
    """A Playwright page in a fresh headless Chromium; closed (profile removed) on exit.

    :raises BrowserMissingError: Chromium or Playwright is missing.
    """
    executable = chromium_path()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as err:
        raise BrowserMissingError(f"the playwright package is missing; {INSTALL_HINT}") from err
    profile = tempfile.mkdtemp(prefix="importance-chromium-")
    try:
        with sync_playwright() as pw:
            context = pw.chromium.launch_persistent_context(
                profile, executable_path=str(executable), args=list(FLAGS), headless=True,
                viewport={"width": width, "height": height},
            )  # fmt: skip
            try:
                yield context.pages[0] if context.pages else context.new_page()
            finally:
                context.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)
