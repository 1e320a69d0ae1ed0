"""A finished run in the browser (headless Chromium): `swarm gcs RUN_DIR --web` on the golden
run (3 Zagis, 30 s) plays it back; the slider at T shows truth.csv's positions at T. The
Table I swarm (7 UAVs, `swarm simulate` for 20 s: ground truth, no journals) and the golden
run fit a 1280-pixel window, and the golden run's modes are named from t = 0."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from selenium.webdriver.support.ui import Select
from sitl_util import ROOT
from web_browser import browser, console_errors, markers, screenshot, wait, web_gcs

from swarm import cli
from swarm.runs.trajectory import read_truth

GOLDEN = Path(__file__).parent / "golden" / "sixdof-3"
# Every table's box and every column header's, with the header's text width beside its own:
# what a reader sees cut off or beyond the right edge of the window.
TABLE_BOXES_JS = """
const out = [];
for (const tab of document.querySelectorAll('table')) {
  const r = tab.getBoundingClientRect();
  if (!r.width) continue;  // hidden (the live page's tables in a recording)
  out.push([`table#${tab.id}`, r.left, r.right, 0, 0]);
  for (const th of tab.querySelectorAll('th')) {
    const b = th.getBoundingClientRect();
    out.push([`#${tab.id} th ${th.textContent}`, b.left, b.right, th.scrollWidth, th.clientWidth]);
  }
}
return {width: document.documentElement.clientWidth,
        scroll: document.documentElement.scrollWidth, boxes: out};
"""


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


@pytest.fixture(scope="module")
def table1_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("table1") / "run"
    assert cli.main(["simulate", str(ROOT / "scenarios" / "paper-table1-d3.yaml"),
                     "--duration", "20", "--out", str(out), "--quiet"]) == 0
    return out


def _uav_modes(driver: object) -> list[str]:
    return driver.execute_script(  # type: ignore[attr-defined]
        "return [...document.querySelectorAll('#table td.mode')].map(c => c.textContent);")


def _assert_the_tables_fit(driver: object) -> None:
    got = driver.execute_script(TABLE_BOXES_JS)  # type: ignore[attr-defined]
    width = got["width"]
    outside = [b for b in got["boxes"] if b[1] < 0 or b[2] > width + 0.5]
    cut = [b for b in got["boxes"] if b[3] > b[4] + 1]  # the header's text wider than its cell
    assert outside == [] and cut == [], (width, outside, cut)
    assert got["scroll"] <= width, got  # nothing beyond the right edge: no sideways scrolling


def test_at_1280_pixels_the_tables_fit_and_modes_are_named_from_t0(
        tmp_path: Path, table1_run: Path) -> None:
    n_table1 = 7
    with web_gcs(str(table1_run)) as gcs, browser(tmp_path / "p7", width=1280) as page:
        page.get(gcs.url)
        wait(lambda: _shown_t(page) is not None, 10, "the first recorded frame")
        _assert_the_tables_fit(page)
        rows = page.execute_script(
            "return [...document.querySelectorAll('#formation tr')].map(r => "
            "[...r.children].map(c => c.textContent));")
        assert [r[0] for r in rows] == ["", *(f"f{i}{i % n_table1 + 1} deg"
                                              for i in range(1, n_table1 + 1)), "R m", "d"]
        assert rows[0] == ["", "predicted", "measured", "difference"]
        assert rows[1][1] == "110.10"  # Table I's analytic f12 (scenarios/paper-table1-d3.yaml)
        assert len(page.find_elements("css selector", "#table tr[data-uav]")) == n_table1
        assert _uav_modes(page) == ["-"] * n_table1  # ground truth alone: no OBC, no mode
        screenshot(page, tmp_path / "table1-1280.png")
        assert console_errors(page) == []
    with web_gcs(str(GOLDEN)) as gcs, browser(tmp_path / "p3", width=1280) as page:
        page.get(gcs.url)
        wait(lambda: _shown_t(page) == 0.0, 10, "the frame at 0 s")
        # every OBC journaled from 0 s and its first pursuit step at 1 s: in init till then
        assert _uav_modes(page) == ["init", "init", "init"]
        _assert_the_tables_fit(page)
        _slide(page, 12.4)
        wait(lambda: _shown_t(page) == pytest.approx(12.4), 5, "the frame at 12.4 s")
        assert _uav_modes(page) == ["pursuit", "pursuit", "blind"]  # UAV 3 cannot see
        assert console_errors(page) == []
    # what it read, said before the page was served
    assert f"swarm gcs: reading {GOLDEN}: truth.csv and 3 OBC journals" in gcs.output
    assert "swarm gcs: read 30 s of 3 UAVs in " in gcs.output
