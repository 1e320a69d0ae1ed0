"""The web ground station against a running swarm, in headless Chromium.

One realtime (x4) swarm of 4 unicycle UAVs (V = 15 m/s, k = 0.2, rho = 0.5 each, started on
their equilibrium circle) and one `swarm gcs RUN_DIR --web` serve every test of this module;
the tests run in order (a gain set, then a reshape from there). Marked slow: about 60 s of
wall time (the reshape waits 130 s of sim time, the settling time of k = 0.2 with margin:
see test_gcs_live.py).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gcs_rig import SPEED_MPS, K, Rig, circle_scenario, param_events
from selenium.webdriver.common.actions.action_builder import ActionBuilder
from selenium.webdriver.support.ui import Select
from web_browser import WebGcs, browser, console_errors, markers, need_browser, screenshot, wait

from obc import formation
from obc.laws.cyclic_pursuit import CyclicPursuit
from obc.paramdefs import OBC_PARAMS
from swarm.runs.trajectory import read_truth

pytestmark = pytest.mark.slow

RHO = [0.5, 0.5, 0.5, 0.5]
REQUESTED = [60.0, 110.0, 80.0, 110.0]
RESHAPE_SETTLE_S = 130.0  # sim time
# Realtime x4 and a 15 s neighbour timeout: on a 2-core machine shared with other test runs,
# x10 missed half its frames and late radio broadcasts sent UAVs to the target-only fallback,
# which broke the formation the tests measure (the suite runs one test at a time).
SPEED_UP = 4
NEIGHBOUR_TIMEOUT_S = 15.0
SEP_TOL_DEG = 2.0


@pytest.fixture(scope="module")
def swarm(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Rig, WebGcs]]:
    need_browser()
    tmp = tmp_path_factory.mktemp("web-live")
    scn = circle_scenario(tmp, RHO, duration_s=3000, name="web-live",
                          control={"neighbour_timeout": NEIGHBOUR_TIMEOUT_S})
    rig = Rig(scn, tmp / "run",
              "--realtime", "--speed", str(SPEED_UP))
    gcs = None
    try:
        rig.wait_started(timeout_s=180.0)  # start-up took over 60 s at load average 30
        rig.wait_sim_time(3.0)
        gcs = WebGcs(str(rig.out))
        yield rig, gcs
    finally:
        if gcs is not None:
            assert gcs.stop() == 0, gcs.output
        rig.stop()


def _predicted_seps(page: Any) -> list[float]:
    cells = page.execute_script(
        "return [...document.querySelectorAll('#formation td.pred')].map(c => c.textContent);")
    return [float(c) for c in cells[:-2]]  # f12..fn1, R, d


def _seen(page: Any) -> list[float]:
    """The times of the last documents the page drew."""
    return list(page.execute_script("return S.seen;"))


def _count(page: Any) -> int:
    return int(page.execute_script("return +document.getElementById('picture').dataset.count"
                                   " || 0;"))


def _write(page: Any, uav: int, name: str) -> dict[str, str] | None:
    """The newest write of `name` to `uav` listed on the page: its state and its text."""
    return page.execute_script(
        "const li = document.querySelector(`#writes li[data-uav='${arguments[0]}']"
        "[data-name='${arguments[1]}']`);"
        "return li ? {state: li.dataset.state, text: li.textContent} : null;", uav, name)


def _type_param(page: Any, uav: str, name: str, value: str) -> None:
    # every parameter fetched (the table grows, and is rebuilt, as values arrive)
    n_params = len(CyclicPursuit.params) + len(OBC_PARAMS)
    wait(lambda: page.execute_script("return document.querySelectorAll('#params tr[data-param]')"
                                     ".length;") == n_params, 20, "every parameter")
    Select(page.find_element("id", "param-uav")).select_by_value(uav)
    field = wait(lambda: page.find_elements("css selector", f"input[data-param='{name}']"),
                 10, f"the {name} editor")[0]
    field.clear()
    field.send_keys(value)
    page.find_element("css selector", f"button[data-set='{name}']").click()


def test_the_page_shows_every_uav_moving(swarm: tuple[Rig, WebGcs], tmp_path: Path) -> None:
    rig, gcs = swarm
    with browser(tmp_path / "profile") as page:
        page.get(gcs.url)
        first = wait(lambda: (m := markers(page)) and len(m) == 4 and m, 10, "4 markers")
        # measured by the page itself, from its load event to its first picture drawn
        # (WebDriver's own round trips take seconds on a loaded machine)
        first_ms, loaded_ms = page.execute_script(
            "return [+document.body.dataset.firstFrameMs, +document.body.dataset.loadedMs];")
        assert first_ms - loaded_ms < 1000.0, \
            f"markers shown {first_ms - loaded_ms:.0f} ms after the page loaded"
        wait(lambda: all(math.dist(markers(page)[i], first[i]) > 10.0 for i in first), 5,
             "every marker moving")
        assert page.find_element("id", "mode").text == "live"
        # the table has one row per UAV, in pursuit
        modes = page.execute_script(
            "return [...document.querySelectorAll('#table td.mode')].map(c => c.textContent);")
        assert modes == ["pursuit"] * 4
        screenshot(page, tmp_path / "live.png")
        assert console_errors(page) == []


def test_a_gain_set_in_the_page_is_confirmed_or_refused_by_the_obc(
        swarm: tuple[Rig, WebGcs], tmp_path: Path) -> None:
    rig, gcs = swarm
    journal = rig.out / "journal" / "uav-3.journal"
    eq0 = formation.equilibrium(RHO, 1, SPEED_MPS, K)
    rho1 = [0.5, 0.5, 0.3, 0.5]
    eq1 = formation.equilibrium(rho1, 1, SPEED_MPS, K)
    with browser(tmp_path / "profile") as page:
        page.get(gcs.url)
        wait(lambda: len(_predicted_seps(page)) == 4, 10, "the predicted formation")
        assert _predicted_seps(page) == pytest.approx(eq0.separations_deg, abs=0.006)
        _type_param(page, "3", "PUR_RHO", "0.3")
        w = wait(lambda: (x := _write(page, 3, "PUR_RHO")) and x["state"] != "pending" and x,
                 15, "the PUR_RHO write to UAV 3 confirmed")
        assert w["state"] == "confirmed" and "echo 0.3" in w["text"], w
        changes = [e for e in param_events(journal) if e["event"] == "param"]
        assert [(e["name"], e["old"], e["via"]) for e in changes] == [("PUR_RHO", 0.5, "udp")]
        assert changes[0]["new"] == pytest.approx(0.3)
        # the picture predicts from the new gains: the paper's equilibrium of rho1
        wait(lambda: _predicted_seps(page) == pytest.approx(eq1.separations_deg, abs=0.006),
             5, "the new prediction")
        places = page.execute_script(
            "return [...document.querySelectorAll('#layer-places circle.pred-place')]"
            ".map(c => [+c.getAttribute('cx'), -c.getAttribute('cy')]);")
        m = formation.measure([p[0] for p in places], [p[1] for p in places], (0.0, 0.0))
        assert np.degrees(m.separations_rad) == pytest.approx(eq1.separations_deg, abs=0.05)
        assert m.radii_m == pytest.approx([eq1.radius_m] * 4, abs=0.02)

        # out of range (PUR_RHO is 0.001 .. 1): the OBC refuses and the page shows its reason
        _type_param(page, "2", "PUR_RHO", "5")
        w = wait(lambda: (x := _write(page, 2, "PUR_RHO")) and x["state"] != "pending" and x,
                 15, "the refusal")
        # the journal reaches the disk at its next flush (JOURNAL_FLUSH_S): the page may
        # show the refusal first
        refusals = wait(lambda: [e for e in param_events(rig.out / "journal" / "uav-2.journal")
                                 if e["event"] == "param-refused"], 5, "the refusal journaled")
        assert len(refusals) == 1 and "PUR_RHO" in refusals[0]["reason"]
        assert w["state"] == "refused"
        assert refusals[0]["reason"] in w["text"], (refusals, w)
        assert not [e for e in param_events(rig.out / "journal" / "uav-2.journal")
                    if e["event"] == "param"]
        assert console_errors(page) == []


def test_reshaping_from_the_page_reaches_the_separations_keeping_the_radius(
        swarm: tuple[Rig, WebGcs], tmp_path: Path) -> None:
    rig, gcs = swarm
    rho_now = [_rho_in_force(rig, i) for i in range(1, 5)]
    radius_now = formation.equilibrium(rho_now, 1, SPEED_MPS, K).radius_m
    with browser(tmp_path / "profile") as page:
        page.get(gcs.url)
        wait(lambda: len(_predicted_seps(page)) == 4, 10, "the predicted formation")
        # dragging a predicted place along the circle previews the separations it makes: the
        # two beside it change, the others stay
        wait(lambda: _drag_place(page, 2), 30, "a drag of place 2")
        dragged = [float(f) for f in page.find_element("id", "seps").get_attribute("value")
                   .split(",")]
        assert len(dragged) == 4 and sum(dragged) == pytest.approx(360.0, abs=0.3), dragged
        same = [abs(f - g) < 0.15 for f, g in zip(dragged, _predicted_seps(page), strict=True)]
        assert sum(same) == 2 and any(same[i] and same[(i + 1) % 4] for i in range(4)), \
            (dragged, _predicted_seps(page))
        note = wait(lambda: page.find_element("id", "plan").text, 5, "the dragged preview")
        assert note.startswith(("preview: keeps R", "cannot: ")), note
        page.find_element("id", "seps").clear()
        page.find_element("id", "seps").send_keys("60,110,80,110,20")
        page.find_element("id", "preview-btn").click()
        # replies come in order: this waits past any late preview of the drag
        error = wait(lambda: (t := page.find_element("id", "plan").text).startswith(
            "cannot: 5 separations for 4 UAVs") and t, 10, "the preview's refusal, saying why")
        field = page.find_element("id", "seps")
        field.clear()
        field.send_keys(",".join(f"{f:g}" for f in REQUESTED))
        page.find_element("id", "preview-btn").click()
        note = wait(lambda: (t := page.find_element("id", "plan").text) != error and t, 5,
                    "the preview")
        assert note.startswith("preview: keeps R"), note
        # the radius kept is the equilibrium radius of the gains in force (obc.formation)
        assert float(re.search(r"keeps R = ([\d.]+) m", note).group(1)) == \
            pytest.approx(radius_now, abs=0.006)
        shown_places = page.execute_script(
            "return document.querySelectorAll('#layer-preview circle.preview-place').length;")
        assert shown_places == 4  # the predicted picture is drawn before anything is sent
        assert not page.find_elements("css selector", "#writes li[data-name='PUR_RHO']"
                                      "[data-uav='1']")  # nothing sent by a preview
        page.find_element("id", "send-btn").click()
        wait(lambda: all((w := _write(page, i, "PUR_RHO")) and w["state"] == "confirmed"
                         for i in (1, 2, 3, 4)), 20, "every UAV confirming its new PUR_RHO")
        t_sent = rig.sim_time()
        screenshot(page, tmp_path / "reshape.png")
        assert console_errors(page) == []
    rig.wait_sim_time(t_sent + RESHAPE_SETTLE_S, timeout_s=3 * RESHAPE_SETTLE_S / SPEED_UP)
    final = [_rho_in_force(rig, i) for i in range(1, 5)]
    design = formation.design([math.radians(f) for f in REQUESTED], speed_mps=SPEED_MPS,
                              radius_m=radius_now, k=K)
    assert final == pytest.approx(list(design.rho), rel=1e-6)  # what the OBCs journaled
    traj = read_truth(rig.out / "truth.csv", 4)
    sel = traj.time_s >= traj.time_s[-1] - 10.0
    m = formation.measure(traj.east_m[sel], traj.north_m[sel], (0.0, 0.0))
    seps = np.degrees(np.angle(np.mean(np.exp(1j * m.separations_rad), axis=0))) % 360.0
    assert seps == pytest.approx(REQUESTED, abs=SEP_TOL_DEG)
    assert abs(m.radii_m.mean() - radius_now) < 0.02 * radius_now


def _rho_in_force(rig: Rig, uav: int) -> float:
    """PUR_RHO of a UAV now, from its journal (the scenario's, else the last change)."""
    changes = [e for e in param_events(rig.out / "journal" / f"uav-{uav}.journal")
               if e["event"] == "param" and e["name"] == "PUR_RHO"]
    return float(changes[-1]["new"]) if changes else RHO[uav - 1]


def _drag_place(page: Any, uav: int) -> bool:
    """Press on a predicted place, drag it 30 px along the circle, release: True once the
    separations field shows the result (a press on the circle takes the place nearest by
    angle; the caller tries again if a loaded machine delivered it late)."""
    x, y, tx, ty = page.execute_script(
        "const c = (e) => { const r = e.getBoundingClientRect();"
        " return [r.x + r.width / 2, r.y + r.height / 2]; };"
        "return [...c(document.querySelector(`#layer-places circle.pred-place[data-uav="
        "'${arguments[0]}']`)), ...c(document.querySelector('#layer-target g'))];", uav)
    d = math.hypot(x - tx, y - ty)
    dx, dy = -(y - ty) / d * 30, (x - tx) / d * 30  # 30 px along the circle
    drag = ActionBuilder(page)
    drag.pointer_action.move_to_location(int(x), int(y)).pointer_down() \
        .move_to_location(int(x + dx), int(y + dy)).pointer_up()
    drag.perform()
    return bool(page.find_element("id", "seps").get_attribute("value"))


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            with contextlib.suppress(OSError), open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
                children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out += children.get(p, [])
        todo += children.get(p, [])
    return out


def test_a_page_killed_costs_the_other_page_and_the_run_nothing(
        swarm: tuple[Rig, WebGcs], tmp_path: Path) -> None:
    rig, gcs = swarm
    with browser(tmp_path / "a") as a, browser(tmp_path / "b") as b:
        for page in (a, b):
            page.get(gcs.url)
            wait(lambda page=page: len(markers(page)) == 4, 10, "4 markers")
        # both pages show the same state: the documents each drew (by their time) are shared
        wait(lambda: len(set(_seen(a)) & set(_seen(b))) >= 5, 10, "both pages on one document")
        # the first browser dies without closing anything (as a crashed or killed one)
        for pid in _descendants(a.service.process.pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        t0, count0, where0 = rig.sim_time(), _count(b), markers(b)
        wait(lambda: _count(b) >= count0 + 8, 10, "page b updating")
        assert markers(b) != where0
        rig.wait_sim_time(t0 + 20.0, timeout_s=3 * 20.0 / SPEED_UP)
        assert console_errors(b) == []
    assert gcs.proc.poll() is None  # the ground station serves on
    events = json.loads((rig.out / "events.json").read_text()) \
        if (rig.out / "events.json").exists() else []
    assert [e for e in events if e["event"] in ("restarted", "exited", "absent")] == []


def test_the_page_over_the_radio(swarm: tuple[Rig, WebGcs], tmp_path: Path) -> None:
    """--via radio: the ground station is the radio network's last node, as in the paper."""
    rig, _ = swarm
    radio = WebGcs(str(rig.out), "--via", "radio")
    try:
        with browser(tmp_path / "profile") as page:
            page.get(radio.url)
            wait(lambda: len(markers(page)) == 4, 15, "4 markers heard on the radio")
            links = page.execute_script(
                "return [...document.querySelectorAll('#table tr[data-uav]')].map(r => "
                "r.lastElementChild.textContent);")
            assert links == ["radio"] * 4
            def rssi_cells() -> list[str] | None:
                cells = page.execute_script(
                    "return [...document.querySelectorAll('#table tr[data-uav]')].map(r => "
                    "r.children[14].textContent);")
                return cells if all(c != "-" for c in cells) else None

            rssi = wait(rssi_cells, 10, "the RSSI of every UAV")
            assert all(-100 <= float(c) <= 0 for c in rssi)  # dBm, above the sensitivity
            assert page.find_element("id", "load-caption").text == "radio channel busy (%)"
            assert console_errors(page) == []
    finally:
        assert radio.stop() == 0, radio.output
