"""A finished run in the browser (headless Chromium): `swarm gcs RUN_DIR --web` on the golden
run (3 Zagis, 30 s) plays it back; the slider at T shows truth.csv's positions at T."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from selenium.webdriver.support.ui import Select
from web_browser import browser, console_errors, markers, screenshot, wait, web_gcs

from swarm.trajectory import read_truth

GOLDEN = Path(__file__).parent / "golden" / "sixdof-3"


def _slide(driver: object, t: float) -> None:
    """Move the slider as a user's drag does: set it, then the input event."""
    driver.execute_script(  # type: ignore[attr-defined]
        "const s = document.getElementById('slider'); s.value = arguments[0];"
        "s.dispatchEvent(new Event('input', {bubbles: true}));", t)


def _shown_t(driver: object) -> float | None:
    v = driver.execute_script(  # type: ignore[attr-defined]
        "return document.getElementById('picture').dataset.t;")
    return None if v is None else float(v)


def test_the_slider_shows_truth_csv_at_that_time(tmp_path: Path) -> None:
    traj = read_truth(GOLDEN / "truth.csv", 3)
    with web_gcs(str(GOLDEN)) as gcs, browser(tmp_path / "profile") as page:
        page.get(gcs.url)
        wait(lambda: _shown_t(page) is not None, 10, "the first recorded frame")
        assert page.find_element("id", "mode").text == "recording"
        for t in (12.4, 3.0, 27.8):
            _slide(page, t)
            wait(lambda t=t: _shown_t(page) == pytest.approx(t), 5, f"the frame at {t} s")
            i = int(np.flatnonzero(np.isclose(traj.time_s, t))[0])
            drawn = markers(page)
            assert sorted(drawn) == [1, 2, 3]
            for k in range(3):
                assert drawn[k + 1] == pytest.approx(
                    (traj.east_m[i, k], traj.north_m[i, k]), abs=0.006)
        shot = screenshot(page, tmp_path / "recording.png")
        # play at 2x from 5 s (the end, 30 s, is 12.5 s away): the frames shown advance and
        # so do the markers; paused, they stay
        _slide(page, 5.0)
        wait(lambda: _shown_t(page) == pytest.approx(5.0), 5, "the frame at 5 s")
        before = markers(page)
        Select(page.find_element("id", "speed")).select_by_value("2")
        page.find_element("id", "play").click()
        wait(lambda: (_shown_t(page) or 0) > 7.0, 10, "playing past 7 s")
        assert markers(page) != before
        page.find_element("id", "play").click()  # pause
        assert page.find_element("id", "play").text == "play"
        paused = wait(lambda: (t := _shown_t(page)) == _shown_t(page) and t, 5, "paused")
        time.sleep(0.5)
        assert _shown_t(page) == paused < 30.0
        # the blind UAV is marked so, and the gains' time line is drawn
        assert page.execute_script(
            "return document.querySelector('#layer-uavs g.uav[data-uav=\"3\"]')"
            ".classList.contains('fallback');")
        assert page.execute_script("return document.querySelectorAll('#timeline line').length") \
            == 3
        assert console_errors(page) == []
    assert gcs.proc.returncode == 0, gcs.output
    assert shot.stat().st_size > 10_000
