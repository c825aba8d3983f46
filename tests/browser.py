"""A real headless Chromium for the tests (Debian's ``chromium``, driven by Playwright's
Python client, which never downloads a browser of its own). ``make test`` installs the
package where it is missing and it can (``deploy/install-chromium.sh``); elsewhere the
tests that need it skip, saying why."""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import pytest

#: flags for a closed network: no background connections, no updates, no sandbox as root
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: where the tests save their screenshots (one per page kind)
SCREENSHOTS = Path(os.environ.get("ROCKCAT_SCREENSHOTS", Path(__file__).resolve().parents[1] / "build" / "screenshots"))


def chromium_path() -> str:
    """Return the Chromium executable, or skip the test saying why there is none."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("no Chromium on this machine (make test installs Debian's chromium as root; "
                "else run 'sudo apt-get install chromium')")


@contextmanager
def browser() -> Iterator[object]:
    """Yield a Playwright ``Browser``: the machine's Chromium, headless."""
    exe = chromium_path()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("the Python package playwright is not installed (pip install -e '.[test]')")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()
