"""Headless Chromium for the web ground station's tests, and `swarm gcs --web` in the background.

Debian's ``chromium`` and ``chromium-driver`` (``python3 dev.py test`` installs them, as root);
the tests skip, saying why, only when those binaries are absent. Each browser gets a fresh
profile directory and none of Chromium's own network traffic (no updates, sync or first-run
pages).
"""

from __future__ import annotations

import contextlib
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from sitl_util import ROOT

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
URL_LINE = re.compile(r"at (http://\S+/) ")


def need_browser() -> None:
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.exists()]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (apt-get install chromium "
                    "chromium-driver; python3 dev.py test does as root)")


@contextlib.contextmanager
def browser(profile: Path, width: int = 1400, height: int = 1000) -> Iterator[Any]:
    """A headless Chromium driven through chromedriver; console messages are kept."""
    need_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run", "--disable-dev-shm-usage",
                f"--user-data-dir={profile}", f"--window-size={width},{height}"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    profile.mkdir(parents=True, exist_ok=True)
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)
    try:
        yield driver
    finally:
        with contextlib.suppress(Exception):  # a browser a test killed cannot answer
            driver.quit()


def console_errors(driver: Any) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def screenshot(driver: Any, path: Path) -> Path:
    driver.save_screenshot(str(path))
    print(f"screenshot: {path}")
    return path


def wait(predicate: Any, timeout_s: float, what: str, period_s: float = 0.05) -> Any:
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {timeout_s:g} s")
        time.sleep(period_s)


def markers(driver: Any) -> dict[int, tuple[float, float]]:
    """UAV markers on the picture: system id -> (east_m, north_m) the page drew."""
    rows = driver.execute_script(
        "return [...document.querySelectorAll('#layer-uavs g.uav')].map(g => "
        "[+g.dataset.uav, +g.dataset.east, +g.dataset.north]);")
    return {int(r[0]): (float(r[1]), float(r[2])) for r in rows}


class WebGcs:
    """`swarm gcs RUN_DIR --web --port 0` in the background; its URL from its first line."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "swarm.cli", "gcs", *args, "--web", "--port", "0"],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        m = URL_LINE.search(line)
        if m is None:
            self.proc.kill()
            raise AssertionError(f"no URL from swarm gcs --web: {line!r} "
                                 f"{self.proc.communicate()[1]!r}")
        self.url = m.group(1)
        self.output = ""

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            out, err = self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        self.output = out + err
        return self.proc.returncode


@contextlib.contextmanager
def web_gcs(*args: str) -> Iterator[WebGcs]:
    g = WebGcs(*args)
    try:
        yield g
    finally:
        g.stop()

