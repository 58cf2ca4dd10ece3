"""Headless Chromium for the playground's browser test and its README screenshot.

Debian's ``chromium`` package driven by Playwright (``pip install playwright``; its own browser
downloads are not used): software WebGL through SwiftShader, no background network traffic,
a fresh profile per launch.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vfix.errors import MissingDependency

__all__ = ["CHROMIUM", "CHROMIUM_FLAGS", "launch_chromium"]

CHROMIUM = Path("/usr/bin/chromium")
"""Debian's Chromium (``apt-get install chromium``; ``.ci/run`` installs it when missing)."""

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
)
"""Software WebGL, no sandbox (root in CI), nothing fetched in the background."""


def launch_chromium(playwright: Any, profile: str | Path, width: int = 960, height: int = 640):
    """A persistent Playwright browser context on :data:`CHROMIUM` with a fresh profile.

    Args:
        playwright: the object of ``playwright.sync_api.sync_playwright()``.
        profile: an empty directory for the user data (``--user-data-dir``).
        width, height: viewport [px].

    Raises:
        MissingDependency: Chromium is not installed.
    """
    if not CHROMIUM.is_file():
        raise MissingDependency(
            f"{CHROMIUM} not found: the playground's browser test and screenshot need Debian's "
            "chromium (apt-get install chromium)"
        )
    return playwright.chromium.launch_persistent_context(
        str(profile),
        executable_path=str(CHROMIUM),
        args=list(CHROMIUM_FLAGS),
        headless=True,
        viewport={"width": int(width), "height": int(height)},
    )
