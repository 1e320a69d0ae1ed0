"""The web ground station's pieces without a browser: the page protocol, the document it is
pushed, the recording's frames and the server (real aiohttp on a free port)."""

from __future__ import annotations

import asyncio
import json
import math
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from test_gcs_view import HOME, TARGET, Uav, circle_state

from groundstation.swarmstate import Geometry, SwarmState
from groundstation.web import protocol, snapshot
from groundstation.web.recording import Recording
from groundstation.web.server import STATIC_DIR, WebServer
from obc import formation
from swarm.runs import recorded
from swarm.runs.trajectory import read_truth
from swarm.scenario.model import load as load_scenario
from wire.modes import CUSTOM_MODE

GOLDEN = Path(__file__).parent / "golden" / "sixdof-3"
# Table I of the paper (7 agents, d = 3): rho and the separations of its eq. 26
TABLE1_RHO = [0.1, 0.2, 0.5, 0.6, 0.4, 0.3, 0.8]


# -- protocol ------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, says", [
    ("not json", "not JSON"),
    ("[1, 2]", "not an object"),
    ('{"type": "launch"}', "type: 'launch'"),
    ('{"type": "set", "uav": 1, "name": "PUR_RHO", "value": 0.3, "key": "x"}',
     "unknown field 'key'"),
    ('{"type": "set", "uav": 0, "name": "PUR_RHO", "value": 0.3}', "uav: 0"),
    ('{"type": "set", "uav": true, "name": "PUR_RHO", "value": 0.3}', "uav: True"),
    ('{"type": "set", "uav": 1, "name": "PUR RHO;", "value": 0.3}', "name: 'PUR RHO;'"),
    ('{"type": "set", "uav": 1, "name": "A_NAME_LONGER_THAN_16", "value": 1}', "name:"),
    ('{"type": "set", "uav": 1, "name": "PUR_RHO", "value": "0.3"}', "value: '0.3'"),
    ('{"type": "set", "uav": 1, "name": "PUR_RHO", "value": 1e999}', "value: inf"),
    ('{"type": "preview", "separations": "60,a,80"}', "separations: '60,a,80'"),
    ('{"type": "preview", "separations": [60]}', "separations: [60]"),
    ('{"type": "reshape", "separations": [60, 300], "radius_m": -5}', "radius_m: -5"),
    ('{"type": "frame", "t": null}', "t: None"),
    ("x" * (protocol.MAX_MESSAGE_BYTES + 1), "at most"),
])
def test_a_malformed_message_is_refused_naming_what_is_wrong(text: str, says: str) -> None:
    with pytest.raises(protocol.ProtocolError) as err:
        protocol.parse(text)
    assert says in str(err.value)
    assert "\n" not in str(err.value)


def test_well_formed_requests() -> None:
    assert protocol.parse('{"type": "set", "uav": "all", "name": "pur_rho", "value": 1}') \
        == protocol.SetRequest(None, "PUR_RHO", 1.0)
    assert protocol.parse('{"type": "reshape", "separations": "60, 110,80,110"}') \
        == protocol.FormationRequest((60.0, 110.0, 80.0, 110.0), None, send=True)
    # out of range is the OBC's business: it refuses with its reason, the page shows it
    assert protocol.parse('{"type": "set", "uav": 2, "name": "PUR_RHO", "value": 7}').value == 7


# -- the document ----------------------------------------------------------------------------------

def test_predicted_places_are_the_equilibrium_polygon_turned_onto_the_swarm() -> None:
    eq = formation.equilibrium(TABLE1_RHO, 3, 15.0, 0.1)
    # UAVs exactly on the equilibrium, the polygon turned by 37 deg: the places are the UAVs
    angles = math.radians(37.0) + np.concatenate(([0.0], np.cumsum(eq.separations_rad)[:-1]))
    east = TARGET[0] + eq.radius_m * np.cos(angles)
    north = TARGET[1] + eq.radius_m * np.sin(angles)
    places = snapshot.predicted_places(eq, east, north, TARGET)
    assert np.array(places) == pytest.approx(np.column_stack([east, north]), abs=1e-9)
    # displaced UAVs: the places keep the paper's separations and radius (99.35 m, Table I)
    rng = np.random.default_rng(1)
    places = np.array(snapshot.predicted_places(eq, east + rng.normal(0, 20, 7),
                                                north + rng.normal(0, 20, 7), TARGET))
    m = formation.measure(places[:, 0], places[:, 1], TARGET)
    assert np.degrees(m.separations_rad) == pytest.approx(eq.separations_deg, abs=1e-9)
    assert m.radii_m == pytest.approx([99.35] * 7, abs=0.01)


def test_document_shows_prediction_fallback_and_silence() -> None:
    rho, k, speed = [0.9, 0.8, 0.7], 0.2, 15.0
    state, eq = circle_state(rho, k, speed)
    state.update(Uav(2).heartbeat(mode=CUSTOM_MODE["blind"]), "udp", 10.5)  # UAV 2 blind
    for i in (1, 2):  # UAV 3 not heard since t = 10
        state.update(Uav(i).heartbeat(), "udp", 14.0)
    state.update(Uav(2).heartbeat(mode=CUSTOM_MODE["blind"]), "udp", 14.0)
    doc = snapshot.snapshot(state, 14.0, mode="live", tracks={}, series={}, load=None,
                            writes=[], events=[], signed=False)
    json.dumps(doc, allow_nan=False)  # plain JSON: no NaN or inf reaches the page
    by_id = {u["sysid"]: u for u in doc["uavs"]}
    assert [by_id[i]["fallback"] for i in (1, 2, 3)] == [None, "blind", None]
    assert [by_id[i]["silent"] for i in (1, 2, 3)] == [False, False, True]
    # the paper's equilibrium for rho = 0.9 0.8 0.7, k = 0.2, V = 15: R = 64.86 m (Fig. 6-8)
    assert doc["predicted"]["radius_m"] == pytest.approx(64.86, abs=0.01)
    assert doc["predicted"]["separations_deg"] == pytest.approx(eq.separations_deg, abs=1e-3)
    assert doc["measured"]["separations_deg"] == pytest.approx(eq.separations_deg, abs=0.01)
    assert by_id[1]["params"] == {"PUR_RHO": 0.9, "PUR_K": 0.2}


def test_history_keeps_a_bounded_track_by_distance() -> None:
    state = SwarmState(Geometry(HOME, TARGET, 15.0), expected=1)
    u = Uav(1)
    state.update(u.heartbeat(), "udp", 0.0)
    h = snapshot.History()
    for i in range(2000):  # 1 m steps along a straight line: 2 km
        state.update(u.position(float(i), 0.0), "udp", i * 0.1)
        h.add(state, i * 0.1, None)
    track = h.tracks_doc()["1"]
    east = [p[0] for p in track]
    assert 1999.0 - snapshot.TRACK_STEP_M <= east[-1] <= 1999.0  # the page adds the newest
    assert east[-1] - east[0] == pytest.approx(snapshot.TRACK_LENGTH_M, abs=snapshot.TRACK_STEP_M)
    # one point per step of at least TRACK_STEP_M (the 1e-7 deg positions round some to 3 m)
    assert 0.6 * snapshot.TRACK_LENGTH_M / snapshot.TRACK_STEP_M <= len(track) \
        <= snapshot.TRACK_LENGTH_M / snapshot.TRACK_STEP_M + 2
    assert len(h.series) <= snapshot.SERIES_S / snapshot.SERIES_PERIOD_S + 1


# -- recordings ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def golden_recording() -> Recording:
    return Recording(recorded.load(GOLDEN, load_scenario(GOLDEN / "scenario.yaml")))


def test_a_recorded_frame_is_truth_csv_at_that_time(golden_recording: Recording) -> None:
    traj = read_truth(GOLDEN / "truth.csv", 3)
    for t in (0.0, 7.4, 21.2, float(traj.time_s[-1])):
        i = int(np.flatnonzero(np.isclose(traj.time_s, t))[0])
        for asked in (t, t + 0.1):  # between two samples: the one before
            doc = golden_recording.frame(asked)
            assert doc["t"] == pytest.approx(t)
            got = {u["sysid"]: (u["east_m"], u["north_m"], u["heading_deg"])
                   for u in doc["uavs"]}
            want = {k + 1: (traj.east_m[i, k], traj.north_m[i, k], traj.course_deg[i, k])
                    for k in range(3)}
            for k in want:  # positions to 1 cm, headings to 0.1 deg (what the page gets)
                assert got[k][:2] == pytest.approx(want[k][:2], abs=0.006)
                assert got[k][2] == pytest.approx(want[k][2], abs=0.051)


def test_a_recording_has_the_journals_gains_modes_and_radio(golden_recording: Recording) -> None:
    scn = load_scenario(GOLDEN / "scenario.yaml")
    doc = golden_recording.frame(20.0)
    assert [u["rho"] for u in doc["uavs"]] == pytest.approx(list(scn.agents.rho))
    eq = formation.equilibrium(list(scn.agents.rho), 1, scn.agents.speed_mps, scn.agents.k)
    assert doc["predicted"]["radius_m"] == pytest.approx(eq.radius_m, abs=1e-3)
    hello = golden_recording.hello()
    # each OBC journaled its first mode at 1 s (the first pursuit step); UAV 3 is blind
    modes = {e["uav"]: (e["t"], e["text"]) for e in hello["timeline"] if e["kind"] == "mode"}
    assert modes == {1: (1.0, "mode init -> pursuit"), 2: (1.0, "mode init -> pursuit"),
                     3: (1.0, "mode init -> blind")}
    assert scn.agents.sees_target == (True, True, False)
    assert [u["fallback"] for u in doc["uavs"]] == [None, None, "blind"]
    # the radio load is what the journals say the OBCs wrote to their radios
    from obc import journal

    written = sum(len(r.payload) for p in sorted((GOLDEN / "journal").iterdir())
                  for r in journal.read(p).records
                  if r.kind == journal.Kind.OUTPUT and r.channel == journal.Channel.RADIO
                  and 10.0 <= r.time_us * 1e-6 < 11.0)
    assert golden_recording.frame(11.0)["load"]["bytes_per_s"] == pytest.approx(written)
    assert written > 0


def test_a_recording_names_each_mode_from_the_first_sample() -> None:
    """Every OBC of the golden run journaled its first record at 0 s and its first pursuit
    step at 1 s: in between it is in init (wire.modes), as swarm.runs.modes.shares counts it."""
    seen: list[tuple[list[str], int]] = []
    run = recorded.load(GOLDEN, load_scenario(GOLDEN / "scenario.yaml"),
                        lambda files, i: seen.append(([f.name for f in files], i)))
    names = ["truth.csv", "uav-1.journal", "uav-2.journal", "uav-3.journal"]
    assert seen == [(names, i) for i in range(4)]  # each file told before it is read
    rec = Recording(run)

    def modes_at(t: float) -> list[str]:
        return [u["mode"] for u in rec.frame(t)["uavs"]]

    assert modes_at(0.0) == modes_at(0.9) == ["init", "init", "init"]
    assert modes_at(1.0) == modes_at(20.0) == ["pursuit", "pursuit", "blind"]


def test_a_recording_without_journals_shows_no_mode(tmp_path: Path) -> None:
    for name in ("scenario.yaml", "truth.csv"):
        shutil.copy(GOLDEN / name, tmp_path / name)
    rec = Recording(recorded.load(tmp_path, load_scenario(tmp_path / "scenario.yaml")))
    assert [u["mode"] for u in rec.frame(5.0)["uavs"]] == ["-", "-", "-"]


# -- the server ------------------------------------------------------------------------------------

@pytest.fixture()
def served(golden_recording: Recording):  # type: ignore[no-untyped-def]
    server = WebServer(golden_recording)
    host, port = server.start("127.0.0.1", 0)
    try:
        yield server, f"http://{host}:{port}/"
    finally:
        server.stop()


async def _talk(url: str, texts: list[str], replies: int, then: int = 0,
                **kw: object) -> list[dict]:
    """hello, `replies` messages after each of `texts`, then `then` more."""
    import aiohttp

    out: list[dict] = []
    async with aiohttp.ClientSession() as s, s.ws_connect(url + "ws", **kw) as ws:
        out.append(json.loads((await ws.receive(5)).data))  # hello
        for text in texts:
            await ws.send_str(text)
            for _ in range(replies):
                out.append(json.loads((await ws.receive(5)).data))
        for _ in range(then):
            out.append(json.loads((await ws.receive(5)).data))
    return out


def test_malformed_messages_get_an_error_and_the_page_goes_on(served) -> None:  # type: ignore[no-untyped-def]
    server, url = served
    msgs = asyncio.run(_talk(url, ["{oops", '{"type": "frame", "t": "soon"}',
                                   '{"type": "frame", "t": 7.4}'], 1))
    assert msgs[0]["type"] == "hello" and msgs[0]["mode"] == "recording"
    assert msgs[1] == {"type": "error", "error": "message is not JSON"}
    assert msgs[2] == {"type": "error", "error": "t: 'soon' is not a finite number"}
    assert msgs[3]["type"] == "snapshot" and msgs[3]["t"] == pytest.approx(7.4)


def test_only_pages_of_this_server_may_open_the_websocket(served) -> None:  # type: ignore[no-untyped-def]
    import aiohttp

    server, url = served
    with pytest.raises(aiohttp.WSServerHandshakeError) as err:
        asyncio.run(_talk(url, [], 0, origin="http://evil.example"))
    assert err.value.status == 403
    host = url.split("/")[2]
    assert asyncio.run(_talk(url, [], 0, origin=f"http://{host}"))[0]["type"] == "hello"


def test_every_asset_is_served_by_the_process_and_none_comes_from_elsewhere(served) -> None:  # type: ignore[no-untyped-def]
    import urllib.error
    import urllib.request

    server, url = served
    with urllib.request.urlopen(url) as r:
        html = r.read().decode()
        assert "default-src 'self'" in r.headers["Content-Security-Policy"]
    refs = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert refs and all(ref.startswith("/static/") for ref in refs)
    for ref in refs:
        with urllib.request.urlopen(url + ref.lstrip("/")) as r:
            assert r.status == 200 and len(r.read()) > 0
    for path in STATIC_DIR.iterdir():  # no fetch of anything but this server
        text = path.read_text()
        assert re.findall(r"https?://(?!www\.w3\.org/2000/svg)", text) == [], path.name
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(url + "static/..%2F..%2Fserver.py")
    assert err.value.code == 404


def test_a_page_that_never_reads_costs_the_publisher_nothing(served) -> None:  # type: ignore[no-untyped-def]
    """A page that stops reading (its socket buffers full) holds one document at most, and
    publish() returns at once; another page still gets the newest document."""
    import socket

    server, url = served
    host, port = url.split("/")[2].split(":")
    stuck = socket.create_connection((host, int(port)))
    stuck.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    stuck.sendall(b"GET /ws HTTP/1.1\r\nHost: %s:%s\r\nUpgrade: websocket\r\n"
                  b"Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                  b"Sec-WebSocket-Version: 13\r\n\r\n" % (host.encode(), port.encode()))
    try:
        deadline = time.monotonic() + 5
        while server.page_count < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert server.page_count == 1
        big = {"type": "snapshot", "pad": "x" * 200_000}
        for i in range(300):  # 60 MB offered to a page that reads nothing
            server.publish({**big, "i": i})
        msgs = asyncio.run(_talk(url, [], 0, then=1))  # hello, then the newest document at once
        assert msgs[1]["type"] == "snapshot"
        deadline = time.monotonic() + 5  # the last publish has reached the server's loop
        while msgs[1]["i"] != 299 and time.monotonic() < deadline:
            msgs = asyncio.run(_talk(url, [], 0, then=1))
        assert msgs[1]["i"] == 299
        deadline = time.monotonic() + 5  # the reading page has gone
        while server.page_count > 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert server.page_count == 1  # the stuck page is still connected ...
        assert server.pending_bytes <= 2 * len(json.dumps(big))  # ... holding one document
    finally:
        stuck.close()


# -- signed writes ---------------------------------------------------------------------------------

def _serve_obc(core: object, sock: object, deadline_s: float) -> None:
    """Play one OBC's ground-station port: each datagram to the core, its answers back."""
    sock.settimeout(0.02)  # type: ignore[attr-defined]
    while time.monotonic() < deadline_s:
        try:
            data, addr = sock.recvfrom(65536)  # type: ignore[attr-defined]
        except TimeoutError:
            return
        for _, out in core.on_gcs(data):  # type: ignore[attr-defined]
            sock.sendto(out, addr)  # type: ignore[attr-defined]


@pytest.mark.parametrize("signed", [True, False])
def test_the_server_signs_writes_and_the_key_never_reaches_a_page(signed: bool) -> None:
    import hashlib
    import socket

    from groundstation.links import UdpLink
    from groundstation.signing import GcsCodec
    from groundstation.station import GroundStation
    from groundstation.web.live import LiveFace
    from obc.config import ObcConfig
    from obc.core import ObcCore
    from obc.signing import now_timestamp
    from wire import fastmav
    from wire.hil import OBC_COMPID, mavlink, new_mavlink

    key = hashlib.sha256(b"web gcs test key").digest()
    core = ObcCore(ObcConfig(sysid=1, n_uavs=2, signing=True,
                             signing_epoch_us=now_timestamp() * 10), None, key)
    obc = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    obc.bind(("127.0.0.1", 0))
    link = UdpLink(GcsCodec(key if signed else None, 1), [], {1: obc.getsockname()})
    station = GroundStation([link], SwarmState(Geometry(HOME, TARGET, 15.0), expected=2))
    face = LiveFace(station, title="test", signed=signed)
    docs: list[str] = []
    try:
        hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_FIXED_WING,
                                               mavlink.MAV_AUTOPILOT_GENERIC, 0, 1, 4, 3)
        obc.sendto(fastmav.pack(hb, new_mavlink(1, OBC_COMPID)), ("127.0.0.1", link._sock
                                                                   .getsockname()[1]))
        face.request(1, protocol.SetRequest(1, "PUR_RHO", 0.25))
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not (face.writes and face.writes[0]["state"]
                                                   != "pending"):
            face.step()
            _serve_obc(core, obc, deadline)
            docs.append(json.dumps(face.document(station.now())))
        docs.append(json.dumps(face.hello()))
    finally:
        station.close()
        obc.close()
    write = face.writes[0]
    changes = [e for e in core.events if e["event"] == "param"]
    if signed:
        assert write["state"] == "confirmed", write
        assert [(e["name"], e["new"]) for e in changes] == [("PUR_RHO", 0.25)]
    else:  # the OBC refuses an unsigned write, and the page is told its reason
        refusal = [e for e in core.events if e["event"] == "sign-refused"]
        assert write["state"] == "refused" and changes == [] and refusal
        assert "unsigned" in write["reason"]
    assert json.loads(docs[-1])["signed"] is signed
    for text in docs:  # neither the key nor anything derived from its bytes
        assert key.hex() not in text and key.hex().upper() not in text


# -- the command line ------------------------------------------------------------------------------

def test_a_port_in_use_is_a_one_line_error() -> None:
    import socket

    from gcs_rig import gcs

    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    try:
        port = busy.getsockname()[1]
        r = gcs(str(GOLDEN), "--web", "--port", str(port), timeout=60)
    finally:
        busy.close()
    assert r.returncode == 2
    *reading, error = r.stderr.splitlines()  # what it read, then one line saying why not
    assert f"--port {port}: cannot listen" in error, r.stderr
    assert [line.split(" ")[2:4] for line in reading] == [["reading", str(GOLDEN) + ":"],
                                                          ["read", "30"]], r.stderr
    r = gcs(str(GOLDEN), "--web", "--port", "70000", timeout=60)
    assert (r.returncode, r.stderr.strip()) == (2, "swarm gcs: --port 70000: must be 0..65535")


def test_listening_beyond_this_machine_warns() -> None:
    from web_browser import web_gcs

    with web_gcs(str(GOLDEN), "--bind", "0.0.0.0") as g:
        assert g.url.startswith("http://0.0.0.0:")
    assert "warning: listening on 0.0.0.0, not only on this machine" in g.output
    with web_gcs(str(GOLDEN)) as g:
        assert g.url.startswith("http://127.0.0.1:")  # the default: this machine only
    assert "warning" not in g.output and g.proc.returncode == 0


def test_ctrl_c_stops_the_page_also_when_started_with_sigint_ignored() -> None:
    """A shell without job control starts background jobs with SIGINT ignored (and a CI
    runner may too); Ctrl-C must still stop the ground station, as it stops `swarm run`."""
    import signal
    import subprocess
    import sys

    from web_browser import URL_LINE

    proc = subprocess.Popen(
        [sys.executable, "-m", "swarm.cli", "gcs", str(GOLDEN), "--web", "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        assert proc.stdout is not None
        assert URL_LINE.search(proc.stdout.readline())
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and "swarm gcs: stopped" in err, (proc.returncode, err)
