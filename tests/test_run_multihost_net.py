"""A swarm spread over hosts, with a network between them that delays, jitters and reorders,
and with signed parameter writes from another host.

The relay (tests/udp_relay.py; this kernel has no netem) is checked directly: its delays, the
overtaking between flows, the order within one, or with --reorder-within-flows the overtaking
within one too. Then, on network namespaces (a scheduler, two
workers, the relay; 30 to 60 s on this 2-core machine), the paper's Table I swarm in
lockstep with every HIL datagram between the sim and the OBCs through the relay
(`swarm run --hil-via`), and every radio's TCP connection (`--radio-via`), reordered within
flows too (the OBCs put their frames back in the
sim's order, obc/frameorder.py), gives the journals and ground truth of the run on one host byte for
byte; UAVs 1, 2, 3, pinned to hostB by the scenario's `placement:`, run there, and a pin to a
worker the cluster lacks stops the run before it starts. And with a signing key in the
scenario, a ground station on a fourth host sets PUR_RHO signed (confirmed, journaled) and an
unsigned write from that host is refused (10 to 30 s). Both are marked slow.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from cluster_util import hosts_or_skip, launch_spread_lockstep, radio_bytes
from sitl_util import produced, scenario_copy, swarm
from udp_relay import DelayLine, NetProfile, RouteStats, serve

from obc import journal
from obc.journal import Kind
from swarm.rig.netns import ROOT, start_cluster, worker_env
from swarm.scenario import model as scenario
from swarm.scenario.placement import host_of, place

N_UAVS = 7  # the paper's Table I
DURATION_S = 30.0
# the relay between the hosts: 1 to 5 ms each way, one datagram in five 6 ms more
PROFILE = NetProfile(delay_ms=1.0, jitter_ms=4.0, reorder=0.2, reorder_ms=6.0)


# -- the relay -------------------------------------------------------------------------------

def test_the_delay_line_delays_overtakes_between_flows_and_keeps_each_flow_in_order() -> None:
    line = DelayLine(PROFILE, random.Random(18))
    sent: dict[int, list[tuple[float, int]]] = {}  # flow: (sent at, index)
    leaves = []
    for k in range(2000):
        flow = k % 7
        now_s = k * 0.5e-3  # 2 kHz over seven flows
        leave_s = line.push(flow, ("10.0.0.9", 1), ("10.0.0.2", 2), k.to_bytes(2, "big"), now_s)
        wait_ms = (leave_s - now_s) * 1e3
        assert wait_ms >= PROFILE.delay_ms
        sent.setdefault(flow, []).append((now_s, k))
        leaves.append(wait_ms)
    out = line.due(10.0)
    order = [int.from_bytes(data, "big") for _, _, data in out]
    assert sorted(order) == list(range(2000)) and line.due(20.0) == []
    for flow in range(7):  # within a flow, the order it was sent in
        mine = [k for k in order if k % 7 == flow]
        assert mine == sorted(mine)
    # between flows, many overtake (independent draws over 1 to 11 ms, a datagram every 0.5 ms)
    assert 0.3 * 2000 < line.overtaken < 2000
    # most waits are the profile's own (the rest: held behind its flow's previous datagram)
    own = [w for w in leaves if w <= PROFILE.delay_ms + PROFILE.jitter_ms + PROFILE.reorder_ms]
    assert len(own) > 0.7 * len(leaves)
    def delays(seed: int) -> list[float]:
        line = DelayLine(PROFILE, random.Random(seed))
        return [line.push(k % 7, ("h", 1), ("d", 2), b"x", k * 0.0005) for k in range(200)]

    assert delays(18) == delays(18)  # seeded: the same delays
    assert delays(18) != delays(19)


def test_the_relay_forwards_every_datagram_after_its_delay() -> None:
    dest = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dest.bind(("127.0.0.1", 0))
    dest.settimeout(2.0)
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    relay_port = probe.getsockname()[1]
    probe.close()
    line = DelayLine(NetProfile(delay_ms=20.0, jitter_ms=5.0, reorder=0.0),
                     random.Random(1))
    stop = [False]
    got_stats: list[dict[int, object]] = []
    thread = threading.Thread(target=lambda: got_stats.append(
        serve("127.0.0.1", {relay_port: dest.getsockname()}, line, stop)))
    thread.start()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        time.sleep(0.2)  # bound
        t0 = time.monotonic()
        for k in range(20):
            sender.sendto(bytes([k]) * 50, ("127.0.0.1", relay_port))
        first = dest.recv(100)
        assert time.monotonic() - t0 >= 0.019  # the delay, at least
        rest = [dest.recv(100) for _ in range(19)]
        assert [d[0] for d in [first, *rest]] == list(range(20))  # one flow: in order
    finally:
        stop[0] = True
        thread.join(5)
        sender.close()
        dest.close()
    (stats,) = got_stats
    assert stats[relay_port].datagrams == 20 and stats[relay_port].bytes == 1000


def test_within_flows_a_datagram_may_overtake_the_earlier_ones_of_its_own_flow() -> None:
    line = DelayLine(dataclasses.replace(PROFILE, within_flows=True), random.Random(18))
    for k in range(2000):
        line.push(k % 7, ("10.0.0.9", 1), ("10.0.0.2", 2), k.to_bytes(2, "big"), k * 0.5e-3)
    order = [int.from_bytes(data, "big") for _, _, data in line.due(10.0)]
    assert sorted(order) == list(range(2000))
    swapped = sum(1 for flow in range(7) for a, b in itertools.pairwise(
        [k for k in order if k % 7 == flow]) if a > b)
    # a flow's datagrams 3.5 ms apart, waits of 1 to 11 ms: a good share come out of order
    assert 0.05 * 2000 < line.overtaken_in_flow < 0.5 * 2000 and swapped > 0.05 * 2000


def exit_stats(run: Path, uav: int) -> dict[str, int]:
    """The OBC wrapper's I/O statistics, from its journal's exit record."""
    j = journal.read(run / "journal" / f"uav-{uav}.journal")
    for r in reversed(j.records):
        if r.kind == Kind.EVENT and json.loads(r.payload).get("event") == "exit":
            return json.loads(r.payload)["stats"]
    raise AssertionError(f"UAV {uav}: no exit record in its journal")


def test_a_tcp_route_joins_each_connection_and_delays_both_directions_in_order() -> None:
    server = socket.create_server(("127.0.0.1", 0))
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    probe.bind(("127.0.0.1", 0))
    relay_port = probe.getsockname()[1]
    probe.close()
    line = DelayLine(NetProfile(delay_ms=20.0, jitter_ms=5.0, reorder=0.5, reorder_ms=10.0,
                                within_flows=True), random.Random(3))
    stop = [False]
    tcp_stats: dict[int, RouteStats] = {}
    thread = threading.Thread(target=serve, args=(
        "127.0.0.1", {}, line, stop, {relay_port: server.getsockname()}, tcp_stats))
    thread.start()
    try:
        time.sleep(0.2)  # bound
        client = socket.create_connection(("127.0.0.1", relay_port), timeout=5.0)
        server.settimeout(5.0)
        far, _ = server.accept()
        far.settimeout(5.0)
        sent = bytes(range(256)) * 40  # in 64 chunks, a reordering profile: a stream stays whole
        t0 = time.monotonic()
        for k in range(64):
            client.sendall(sent[k * 160:(k + 1) * 160])
        got = b""
        while len(got) < len(sent):
            got += far.recv(65536)
        assert time.monotonic() - t0 >= 0.019 and got == sent
        far.sendall(b"back" * 100)
        back = b""
        while len(back) < 400:
            back += client.recv(65536)
        assert back == b"back" * 100
        client.close()
        assert far.recv(100) == b""  # the close went through too
        far.close()
    finally:
        stop[0] = True
        thread.join(5)
        server.close()
    st = tcp_stats[relay_port]
    assert (st.datagrams, st.bytes, st.bytes_back) == (1, len(sent), 400)


# -- over the namespaces ------------------------------------------------------------------------

@pytest.mark.slow
def test_the_table1_swarm_through_a_delaying_reordering_relay_equals_the_run_on_one(
        tmp_path: Path) -> None:
    """The sim on hostA, the OBCs on hostA and hostB; every HIL datagram between the sim and
    an OBC goes through the relay on a host of its own, and so do the radios' TCP links to the
    radio network (the sim's feed to it goes direct); the run equals the one on one host."""
    pins = [1, 2, 3]  # and 4..7 spread over both workers
    path = scenario_copy(tmp_path, "paper-table1-d3", placement={"hostB": pins})
    ports = scenario.load(path).ports
    (tmp_path / "other").mkdir()
    elsewhere = scenario_copy(tmp_path / "other", "paper-table1-d3", placement={"hostC": [1]})
    env = worker_env()
    hosts = hosts_or_skip(["sched", "hostA", "hostB", "relay"])
    a, b, via = (hosts.address(h) for h in ("hostA", "hostB", "relay"))
    # the launcher's placement rule (the ports of a worker's address do not change it)
    placement = place(N_UAVS, [f"tcp://{a}:1", f"tcp://{b}:1"],
                      {uav: f"tcp://{b}:1" for uav in pins})
    routes = [f"{ports.sim}={a}:{ports.sim}"] + [
        f"{ports.obc_hil_base + i}={host_of(placement.obc(i))}:{ports.obc_hil_base + i}"
        for i in range(1, N_UAVS + 1)]
    # the radios' TCP connections to the radio network on hostA (the ground station's too)
    tcp_routes = [f"{ports.obc_hil_base + i}={a}:{ports.obc_hil_base + i}"
                  for i in range(1, N_UAVS + 2)]
    stats_file = tmp_path / "relay.json"
    spread = tmp_path / "spread"
    try:
        relay = hosts.popen("relay", [
            sys.executable, str(ROOT / "tests" / "udp_relay.py"), "--listen", via,
            *(f"--route={r}" for r in routes), *(f"--tcp-route={r}" for r in tcp_routes),
            "--delay-ms", str(PROFILE.delay_ms),
            "--jitter-ms", str(PROFILE.jitter_ms), "--reorder", str(PROFILE.reorder),
            "--reorder-ms", str(PROFILE.reorder_ms), "--reorder-within-flows", "--seed", "18",
            "--stats", str(stats_file)], stdout=subprocess.PIPE)
        assert relay.stdout is not None and relay.stdout.readline().strip() == b"READY"
        scheduler, _ = start_cluster(hosts, tmp_path, env)
        unknown = hosts.run("sched", [sys.executable, "-m", "swarm.cli", "run", str(elsewhere),
                                      "--lockstep", "--out", str(tmp_path / "none"), "--quiet",
                                      "--scheduler", scheduler], timeout=120, cwd=ROOT, env=env)
        assert unknown.returncode == 2, unknown.stdout + unknown.stderr
        assert unknown.stderr.strip().splitlines()[-1] == (
            f"swarm run: {elsewhere}: placement.hostC: no worker of that name in the cluster at "
            f"{scheduler} (it has hostA, hostB)")
        assert not (tmp_path / "none").exists()  # nothing started
        t0 = time.monotonic()
        proc = hosts.run("sched", [sys.executable, "-m", "swarm.cli", "run", str(path),
                                   "--lockstep", "--duration", str(DURATION_S), "--out",
                                   str(spread), "--quiet", "--no-plots", "--scheduler", scheduler,
                                   "--hil-via", via, "--radio-via", via], timeout=400,
                         cwd=ROOT, env=env)
        spread_wall_s = time.monotonic() - t0
        assert proc.returncode == 0, proc.stdout + proc.stderr
        relay.send_signal(signal.SIGTERM)
        assert relay.wait(timeout=30) == 0
    finally:
        hosts.__exit__(None, None, None)
    run = json.loads((spread / "run.json").read_text())
    assert all(host_of(run["processes"][f"obc-{i}"]["worker"]) == host_of(placement.obc(i))
               for i in range(1, N_UAVS + 1)), run["processes"]  # the routes were right
    frames = int(DURATION_S * 50)
    counters = json.loads((spread / "sim-result.json").read_text())["counters"]
    assert counters["frames"] == frames and counters["timeouts"] == 0, counters
    relayed = json.loads(stats_file.read_text())
    to_sim = relayed["routes"][str(ports.sim)]
    # every frame and every answer went through the relay (the last frame's answers may
    # come after the sim has ended)
    assert to_sim["datagrams"] >= N_UAVS * (frames - 1)
    for i in range(1, N_UAVS + 1):
        assert relayed["routes"][str(ports.obc_hil_base + i)]["datagrams"] >= frames - 1
    assert relayed["overtaken"] > frames  # and overtook one another
    for i in range(1, N_UAVS + 1):  # each OBC's radio: one connection, traffic both ways
        radio = relayed["tcp_routes"][str(ports.obc_hil_base + i)]
        assert radio["connections"] >= 1 and radio["bytes"] > 1000 and \
            radio["bytes_back"] > 1000, (i, radio)
    # also within a flow: a frame before the one sent ahead of it, which each OBC put back
    assert relayed["overtaken_in_flow"] > 0.01 * frames * N_UAVS
    reordered = [exit_stats(spread, uav).get("frames_reordered", 0)
                 for uav in range(1, N_UAVS + 1)]
    assert sum(reordered) > 0.01 * frames * N_UAVS, reordered

    t0 = time.monotonic()
    local = tmp_path / "local"
    proc = swarm("run", str(path), "--lockstep", "--duration", str(DURATION_S), "--out",
                 str(local), "--quiet", "--no-plots", timeout=300)
    local_wall_s = time.monotonic() - t0
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (spread / "truth.csv").read_bytes() == (local / "truth.csv").read_bytes()
    for uav in range(1, N_UAVS + 1):
        js, jl = (journal.read(r / "journal" / f"uav-{uav}.journal") for r in (spread, local))
        assert js.header == jl.header
        assert produced(js) == produced(jl), f"UAV {uav}: outputs or events differ"
        radio = radio_bytes(js)
        assert len(radio) > 500 and radio == radio_bytes(jl)
    per_uav_s = DURATION_S * N_UAVS
    to_obcs_b = sum(relayed["routes"][str(ports.obc_hil_base + i)]["bytes"]
                    for i in range(1, N_UAVS + 1))
    print(f"through the relay: {spread_wall_s:.1f} s, on one host: {local_wall_s:.1f} s; "
          f"{relayed['overtaken']} datagrams overtaken ({relayed['overtaken_in_flow']} within "
          f"a flow; frames put back in order by the OBCs {reordered}); per UAV and second of "
          f"sim time: "
          f"sim->OBC {to_obcs_b / per_uav_s:.0f} B, OBC->sim {to_sim['bytes'] / per_uav_s:.0f} B")


UNSIGNED_WRITE = """
import sys
from gcs_rig import Client
client = Client(sys.argv[1], bind_host=sys.argv[2])
client.hello()
client.set("PUR_RHO", 0.31)
echo, text = client.answer_to_set("PUR_RHO")
print(None if echo is None else round(echo.param_value, 4), text)
"""


@pytest.mark.slow
def test_with_a_key_another_host_s_signed_write_goes_and_an_unsigned_one_is_refused(
        tmp_path: Path) -> None:
    """A signing key in the scenario, UAV 1's OBC on hostB, a ground station on a fourth host:
    `swarm gcs set` (signed with the scenario's key, found through the run directory) is
    confirmed and journaled; a bare unsigned PARAM_SET from the same host is refused (the
    value stays, STATUSTEXT says why, the journal has a sign-refused event)."""
    key_file = tmp_path / "swarm.key"
    key_file.write_text("a passphrase for the swarm over hosts\n")
    path = scenario_copy(tmp_path, "paper-table1-d3",
                         **{"signing.key_file": str(key_file)})
    env = worker_env()
    hosts = hosts_or_skip(["sched", "hostA", "hostB", "gcs"])
    out = tmp_path / "run"
    try:
        scheduler, _ = start_cluster(hosts, tmp_path, env)
        launcher = launch_spread_lockstep(hosts, path, out, scheduler,
                                          tmp_path / "launcher.log", env)
        signed = hosts.run("gcs", [sys.executable, "-m", "swarm.cli", "gcs", "set", str(out),
                                   "--uav", "1", "PUR_RHO", "0.15"],
                           timeout=60, cwd=ROOT, env=env)
        assert signed.returncode == 0, signed.stdout + signed.stderr
        assert "UAV 1: PUR_RHO = 0.15 confirmed" in signed.stdout
        address = json.loads((out / "endpoints.json").read_text())["uavs"][0]["gcs_udp"]
        plain = hosts.run("gcs", [sys.executable, "-c", UNSIGNED_WRITE, address,
                                  hosts.address("gcs")], timeout=60, cwd=ROOT,
                          env=dict(env, PYTHONPATH=str(ROOT / "tests")))
        assert plain.returncode == 0, plain.stdout + plain.stderr
        value, _, text = plain.stdout.strip().partition(" ")
        assert value == "0.15" and "PARAM_SET refused: unsigned" in text  # no change
        time.sleep(1.0)  # a shipment or more
        launcher.send_signal(signal.SIGINT)  # stops the rig in order
        assert launcher.wait(timeout=120) == 130, (tmp_path / "launcher.log").read_text()
    finally:
        hosts.__exit__(None, None, None)
    assert "without a signing key" not in (tmp_path / "launcher.log").read_text()
    run = json.loads((out / "run.json").read_text())
    assert host_of(run["processes"]["obc-1"]["worker"]) == hosts.address("hostB")
    j = journal.read(out / "journal" / "uav-1.journal")
    events = [json.loads(r.payload) for r in j.records if r.kind == Kind.EVENT]
    changes = [(e["name"], e["old"], e["via"]) for e in events if e.get("event") == "param"]
    assert changes == [("PUR_RHO", 0.1, "udp")]  # the signed write only
    refused = [e for e in events if e.get("event") == "sign-refused"]
    assert [e["reason"] for e in refused] == ["unsigned"], refused
    persisted = json.loads((out / "params" / "uav-1.json").read_text())["values"]
    assert persisted["PUR_RHO"] == pytest.approx(0.15)
