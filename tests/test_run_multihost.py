"""One swarm spread over the hosts of a Dask cluster (`swarm run --scheduler`).

The placement rule and the file shipping are checked directly; then a scheduler and two workers,
each in a network namespace of its own on a bridge, fly the paper's Table I swarm (7 UAVs) in
lockstep with its OBCs on both workers, and its journals and ground truth equal those of the
same run on this host, byte for byte (40 to 80 s on this loaded 2-core machine: the two 60 s
of sim time runs, the cluster's start-up and the namespaces); and when one worker and its
processes are killed mid-run, the run completes and its run directory holds what the dead
host's OBCs had journaled and its OBCs run again on the other worker (20 to 60 s); and a
ground station on a fourth host tunes a UAV of the spread swarm (about 20 s). The three are
marked slow.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cluster_util import hosts_or_skip, launch_spread_lockstep, radio_bytes
from sitl_util import produced, scenario_copy, swarm

from obc import journal
from obc.journal import Kind
from sim.process import parse_move
from swarm.rig.netns import ROOT, start_cluster, worker_env
from swarm.rig.remote import FileShipper, FileSink
from swarm.scenario import model as scenario
from swarm.scenario.placement import UnknownWorker, host_of, pins_by_address, place
from swarm.scenario.wiring import HostAddresses, RunOptions, resolve

DURATION_S = 60.0
N_UAVS = 7  # the paper's Table I


# -- placement -----------------------------------------------------------------------------

def test_the_sim_and_radio_network_share_a_worker_and_the_obcs_alternate() -> None:
    a, b = "tcp://10.9.0.2:40001", "tcp://10.9.0.3:40002"
    p = place(N_UAVS, [b, a])
    assert p.rig == a  # the first by address, whatever order the scheduler listed them in
    assert p.obcs == (b, a, b, a, b, a, b)  # neighbours i, i + 1 on different hosts
    assert p.workers() == [a, b]
    three = place(5, ["tcp://h1:1", "tcp://h2:1", "tcp://h3:1"])
    assert [three.obcs.count(w) for w in ("tcp://h1:1", "tcp://h2:1", "tcp://h3:1")] == [1, 2, 2]
    alone = place(3, [a])
    assert alone.rig == a and alone.obcs == (a, a, a)
    assert host_of(a) == "10.9.0.2" and host_of("10.9.0.7:8786") == "10.9.0.7"
    with pytest.raises(ValueError, match="no workers"):
        place(3, [])


def test_pinned_uavs_go_to_their_worker_and_the_others_spread_as_before() -> None:
    a, b, c = "tcp://10.9.0.2:1", "tcp://10.9.0.3:1", "tcp://10.9.0.4:1"
    pins = pins_by_address({"worker-a": [1, 2, 3]}, {"worker-a": a, "worker-b": b})
    assert pins == {1: a, 2: a, 3: a}
    p = place(N_UAVS, [b, a], pins)
    assert p.rig == a and p.obcs == (a, a, a, b, a, b, a)  # 4..7 take the turns b, a, b, a
    assert place(N_UAVS, [a, b], {}) == place(N_UAVS, [a, b])
    assert place(4, [a, b, c], {2: c}).obcs == (b, c, c, a)  # 1, 3, 4: b, c, a
    with pytest.raises(UnknownWorker) as info:
        pins_by_address({"worker-z": [1]}, {"worker-b": b, "worker-a": a})
    assert info.value.name == "worker-z" and info.value.known == ("worker-a", "worker-b")
    assert "'worker-z'" in str(info.value) and "worker-a, worker-b" in str(info.value)
    with pytest.raises(ValueError, match="not a worker"):
        place(3, [a], {1: b})


def test_through_a_relay_the_hil_datagrams_go_to_it_and_every_process_binds_its_own_host(
        tmp_path: Path) -> None:
    scn = scenario.load(scenario_copy(tmp_path, "paper-table1-d3"))
    hosts = HostAddresses("10.9.0.2", ("10.9.0.3", "10.9.0.2") * 3 + ("10.9.0.3",))
    direct = resolve(scn, RunOptions(), Path("."), hosts)
    relayed = resolve(scn, RunOptions(hil_via="10.9.0.9"), Path("."), hosts)
    p = relayed.scenario.ports
    assert direct.sim.obc_address(1) == ("10.9.0.3", p.obc_hil_base + 1)
    assert [relayed.sim.obc_address(i) for i in (1, 2)] == \
        [("10.9.0.9", p.obc_hil_base + 1), ("10.9.0.9", p.obc_hil_base + 2)]
    assert relayed.sim.host == "10.9.0.2" and relayed.sim.link_feed == direct.sim.link_feed
    for uav in (1, 2):
        ends, own = relayed.obcs[uav - 1].endpoints, direct.obcs[uav - 1].endpoints
        assert ends.sim == ("10.9.0.9", p.sim) and own.sim == ("10.9.0.2", p.sim)
        assert ends.hil_bind == own.hil_bind == (hosts.obc(uav), p.obc_hil_base + uav)
        assert ends.radio == own.radio  # the radios go direct
    radios = resolve(scn, RunOptions(radio_via="10.9.0.9"), Path("."), hosts)
    assert radios.obcs[0].endpoints.radio == f"socket://10.9.0.9:{p.obc_hil_base + 1}"
    assert direct.obcs[0].endpoints.radio == f"socket://10.9.0.2:{p.obc_hil_base + 1}"
    assert radios.radio_url(scn.n + 1) == f"socket://10.9.0.9:{p.obc_hil_base + scn.n + 1}"
    assert radios.sim == direct.sim  # the HIL datagrams go direct
    with pytest.raises(ValueError, match="serial ports"):
        resolve(scn, RunOptions(radio_via="10.9.0.9"), Path("."))


def test_radio_via_without_a_cluster_is_refused_in_one_line(tmp_path: Path) -> None:
    path = scenario_copy(tmp_path, "paper-table1-d3")
    proc = swarm("run", str(path), "--radio-via", "10.9.0.9", "--out", str(tmp_path / "run"),
                 timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip() == ("swarm run: --radio-via needs --scheduler (on one host the "
                                   "radios are serial ports, not TCP connections)")
    assert not (tmp_path / "run").exists()


def test_the_sim_takes_only_well_formed_moves() -> None:
    assert parse_move("obc 3 10.9.0.3 14643", 7) == (3, "10.9.0.3", 14643)
    for bad in ("obc 8 10.9.0.3 14643", "obc 0 h 1", "obc 3 h 70000", "obc 3 h", "sim 1 h 2",
                "obc x h 2", ""):
        assert parse_move(bad, 7) is None, bad


# -- shipping a process's files --------------------------------------------------------------

def _ship(shipper: FileShipper, sink: FileSink, base: dict[str, int] | None = None) -> int:
    chunks = shipper.scan(limit_bytes=1000)
    for c in chunks:
        sink.write(c, (base or {}).get(c.path, 0))
    return len(chunks)


def test_shipped_chunks_rebuild_what_a_process_wrote(tmp_path: Path) -> None:
    src, dst = tmp_path / "worker", tmp_path / "run"
    (src / "journal").mkdir(parents=True)
    (src / "config").mkdir()
    (src / "radio").mkdir()
    (src / "config" / "obc-1.json").write_text("{}")  # the launcher has its own copy
    os.symlink("/dev/null", src / "radio" / "radio-1")  # a serial port is never read
    dst.mkdir()
    (dst / "logs").mkdir()
    (dst / "logs" / "obc-1.log").write_bytes(b"first start\n")  # an earlier run's log
    shipper, sink = FileShipper(src), FileSink(dst)
    journal_bytes = bytes(range(256)) * 10
    with open(src / "journal" / "uav-1.journal", "wb") as f:
        f.write(journal_bytes[:700])
        f.flush()
        (src / "logs").mkdir()
        (src / "logs" / "obc-1.log").write_bytes(b"second start\n")
        base = {"logs/obc-1.log": len(b"first start\n")}
        _ship(shipper, sink, base)
        f.write(journal_bytes[700:])  # appended after a shipment: only the new bytes go
    (src / "params").mkdir()
    (src / "params" / "uav-1.json").write_text('{"values": {"PUR_RHO": 0.1}}')
    (src / "params" / "uav-1.json.tmp").write_text("half a docu")
    while _ship(shipper, sink, base):  # 1000 bytes a scan: the journal takes several
        pass
    assert (dst / "journal" / "uav-1.journal").read_bytes() == journal_bytes
    # a JSON document replaced whole, shorter than before, arrives whole
    tmp = src / "params" / "new.tmp"
    tmp.write_text('{"values": {}}')
    os.replace(tmp, src / "params" / "uav-1.json")
    time.sleep(0.01)
    assert _ship(shipper, sink, base) == 1
    assert (dst / "params" / "uav-1.json").read_text() == '{"values": {}}'
    assert (dst / "logs" / "obc-1.log").read_bytes() == b"first start\nsecond start\n"
    assert not (dst / "config").exists() and not (dst / "radio").exists()
    assert not list(dst.rglob("*.tmp"))
    assert _ship(shipper, sink, base) == 0  # nothing new, nothing sent
    with pytest.raises(ValueError, match="outside the run directory"):
        from swarm.rig.remote import FileChunk
        sink.write(FileChunk("../escape", 0, b"x", True))


def test_a_worker_ships_all_its_processes_files_in_one_message(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster, Queue

    from swarm.rig.remote import SHIP_EVERY_S, WorkerShipper, shipper_name

    dirs = [tmp_path / name for name in ("obc-1", "obc-2")]
    for i, d in enumerate(dirs, start=1):
        (d / "journal").mkdir(parents=True)
        (d / "journal" / f"uav-{i}.journal").write_bytes(bytes([i]) * 100)
    sleeper = subprocess.Popen(["sleep", "60"])  # the processes' stand-in: their files ship
    with contextlib.ExitStack() as stack:
        stack.callback(sleeper.wait)
        stack.callback(sleeper.kill)
        cluster = stack.enter_context(LocalCluster(n_workers=1, processes=False,
                                                   dashboard_address=None))
        client = stack.enter_context(Client(cluster))
        client.register_plugin(WorkerShipper("t1"))
        plugin = next(iter(cluster.workers.values())).plugins[shipper_name("t1")]
        for i, d in enumerate(dirs, start=1):
            plugin.add({"name": f"obc-{i}", "inc": 0}, FileShipper(d), sleeper)
        out = Queue("swarm-run-t1-out", client=client)
        msg = out.get(timeout=5 * SHIP_EVERY_S)
        assert sorted(m["name"] for m in msg["batch"]) == ["obc-1", "obc-2"]
        for m in msg["batch"]:
            i = int(m["name"][-1])
            assert m["files"] == [[f"journal/uav-{i}.journal", 0, bytes([i]) * 100, True]]
        # taken back, a process's files no longer go with the worker's shipments
        shipper = plugin.take_back({"name": "obc-1", "inc": 0})
        (dirs[0] / "journal" / "uav-1.journal").write_bytes(bytes([1]) * 150)
        (dirs[1] / "journal" / "uav-2.journal").write_bytes(bytes([2]) * 150)
        msg = out.get(timeout=5 * SHIP_EVERY_S)
        assert [m["name"] for m in msg["batch"]] == ["obc-2"]
        assert msg["batch"][0]["files"] == [["journal/uav-2.journal", 100, bytes([2]) * 50,
                                             False]]
        assert shipper is not None and [c.offset for c in shipper.scan()] == [100]
        client.unregister_worker_plugin(shipper_name("t1"))
        # the run's end on the worker: a process still running there does not outlive it
        assert sleeper.wait(timeout=10) == -signal.SIGKILL


class _RefusingQueue:
    """A run's queue whose scheduler is out of reach for the first `refusals` puts."""

    def __init__(self, refusals: int) -> None:
        self.refusals = refusals
        self.sent: list[dict] = []

    def put(self, msg: dict) -> None:
        if self.refusals > 0:
            self.refusals -= 1
            raise OSError("the scheduler is out of reach")
        self.sent.append(msg)


def test_a_shipment_that_did_not_go_is_sent_again_whole(tmp_path: Path) -> None:
    from swarm.rig.remote import WorkerShipper

    src = tmp_path / "obc-1"
    (src / "journal").mkdir(parents=True)
    path = src / "journal" / "uav-1.journal"
    path.write_bytes(b"a" * 100)
    plugin = WorkerShipper("t3")
    plugin._out = _RefusingQueue(refusals=1)
    plugin._procs = {("obc-1", 0): (FileShipper(src), None)}
    with pytest.raises(OSError):
        plugin._ship_once()
    with open(path, "ab") as f:
        f.write(b"b" * 20)
    plugin._ship_once()
    assert plugin._out.sent == [{"batch": [{"name": "obc-1", "inc": 0, "files": [
        ["journal/uav-1.journal", 0, b"a" * 100 + b"b" * 20, True]]}]}]


def test_a_worker_whose_lease_lapses_stops_the_run_s_processes(tmp_path: Path,
                                                              monkeypatch) -> None:
    """The launcher renews each worker's lease; silent for LEASE_S, the worker's processes get
    SIGTERM, and SIGKILL one lease later (here one that ignores SIGTERM)."""
    from distributed import Client, LocalCluster, Queue

    from swarm.rig import remote

    monkeypatch.setattr(remote, "LEASE_S", 1.0)  # the worker runs in this process
    ignores_term = [sys.executable, "-c", "import signal, time; "
                    "signal.signal(signal.SIGTERM, signal.SIG_IGN); time.sleep(60)"]
    with LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.register_plugin(remote.WorkerShipper("t2"))
        worker = next(iter(cluster.workers.values()))
        plugin = worker.plugins[remote.shipper_name("t2")]
        lease = Queue(remote.lease_queue("t2", worker.address), client=client)
        procs = [subprocess.Popen(["sleep", "60"]), subprocess.Popen(ignores_term)]
        try:
            for i, proc in enumerate(procs):
                plugin.add({"name": f"obc-{i}", "inc": 0}, FileShipper(tmp_path), proc)
            renewed_until = time.monotonic() + 3.0
            while time.monotonic() < renewed_until:  # renewed: both live on
                lease.put(0)
                time.sleep(0.3)
            assert [proc.poll() for proc in procs] == [None, None]
            silent_from = time.monotonic()
            assert procs[0].wait(timeout=5) == -signal.SIGTERM
            assert procs[1].wait(timeout=5) == -signal.SIGKILL
            assert time.monotonic() - silent_from >= 2 * remote.LEASE_S - 0.5
        finally:
            for proc in procs:
                proc.kill()
                proc.wait()
        client.unregister_worker_plugin(remote.shipper_name("t2"))


# -- three hosts -----------------------------------------------------------------------------

@pytest.mark.slow
def test_the_table1_swarm_over_three_hosts_equals_the_run_on_one(tmp_path: Path) -> None:
    scenario = scenario_copy(tmp_path, "paper-table1-d3")
    env = worker_env()
    hosts = hosts_or_skip(["sched", "hostA", "hostB"])
    spread = tmp_path / "spread"
    try:
        scheduler, _ = start_cluster(hosts, tmp_path, env)
        t0 = time.monotonic()
        proc = hosts.run("sched", [sys.executable, "-m", "swarm.cli", "run", str(scenario),
                                   "--lockstep", "--duration", str(DURATION_S), "--out",
                                   str(spread), "--quiet", "--no-plots", "--scheduler", scheduler],
                         timeout=300, cwd=ROOT, env=env)
        spread_wall_s = time.monotonic() - t0
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "without a signing key" in proc.stderr  # said, the run goes on
    finally:
        hosts.__exit__(None, None, None)
    a, b = hosts.address("hostA"), hosts.address("hostB")
    run = json.loads((spread / "run.json").read_text())
    workers = {name: host_of(p["worker"]) for name, p in run["processes"].items()}
    assert workers["sim"] == workers["link"] == a
    assert {workers[f"obc-{i}"] for i in range(1, N_UAVS + 1)} == {a, b}  # both ran OBCs
    assert all(p["exit_code"] == 0 for p in run["processes"].values()), run["processes"]
    ends = json.loads((spread / "endpoints.json").read_text())
    assert ends["sim_udp"].startswith(f"{a}:") and ends["link_feed_udp"].startswith(f"{a}:")
    for uav in ends["uavs"]:
        assert uav["gcs_udp"].startswith(f"{workers['obc-' + str(uav['uav'])]}:")
        assert uav["radio"].startswith(f"socket://{a}:")
    counters = json.loads((spread / "sim-result.json").read_text())["counters"]
    assert counters["frames"] == DURATION_S * 50 and counters["timeouts"] == 0, counters
    for name in ("sim", "link", *(f"obc-{i}" for i in range(1, N_UAVS + 1))):
        assert (spread / "logs" / f"{name}.log").exists()  # shipped from its host
    assert json.loads((spread / "link-stats.json").read_text())["nodes"] == N_UAVS + 1

    t0 = time.monotonic()
    local = tmp_path / "local"
    proc = swarm("run", str(scenario), "--lockstep", "--duration", str(DURATION_S), "--out",
                 str(local), "--quiet", "--no-plots", timeout=300)
    local_wall_s = time.monotonic() - t0
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (spread / "truth.csv").read_bytes() == (local / "truth.csv").read_bytes()
    for uav in range(1, N_UAVS + 1):
        js, jl = (journal.read(r / "journal" / f"uav-{uav}.journal") for r in (spread, local))
        assert js.header == jl.header
        assert produced(js) == produced(jl), f"UAV {uav}: outputs or events differ"
        radio = radio_bytes(js)
        assert len(radio) > 1000 and radio == radio_bytes(jl)  # the radios, over TCP
    print(f"spread over two workers: {spread_wall_s:.1f} s; on one host: {local_wall_s:.1f} s")


@pytest.mark.slow
def test_a_killed_worker_s_obcs_restart_on_the_other(tmp_path: Path) -> None:
    """SIGKILL of hostB's worker and of its OBCs (UAVs 1, 3, 5, 7) mid-run: the launcher
    restarts them on hostA (their configuration binds hostA, the sim is told where they
    listen), they answer again and the run completes; their first journals, shipped while they
    ran, hold their records up to shortly before the kill and read as intact or cut short, and
    `swarm report` works on the run directory."""
    scenario = scenario_copy(tmp_path, "paper-table1-d3")
    env = worker_env()
    hosts = hosts_or_skip(["sched", "hostA", "hostB"])
    out = tmp_path / "run"
    killed = (1, 3, 5, 7)
    try:
        scheduler, workers = start_cluster(hosts, tmp_path, env)
        launcher = hosts.popen("sched", [sys.executable, "-m", "swarm.cli", "run", str(scenario),
                                         "--lockstep", "--duration", str(DURATION_S), "--out",
                                         str(out), "--quiet", "--no-plots", "--scheduler",
                                         scheduler],
                               log=tmp_path / "launcher.log", env=env, cwd=ROOT)
        first = out / "journal" / "uav-1.journal"
        deadline = time.monotonic() + 120
        while not (first.exists() and first.stat().st_size > 60_000):  # ~10 s of sim time
            assert launcher.poll() is None and time.monotonic() < deadline, \
                (tmp_path / "launcher.log").read_text()
            time.sleep(0.2)
        pids = json.loads((out / "endpoints.json").read_text())["pids"]
        shipped = {uav: (out / "journal" / f"uav-{uav}.journal").stat().st_size
                   for uav in killed}
        for uav in killed:
            os.kill(pids[f"obc-{uav}"], signal.SIGKILL)  # the same pid space: netns only
        os.killpg(workers["hostB"].pid, signal.SIGKILL)
        assert launcher.wait(timeout=300) == 0, (tmp_path / "launcher.log").read_text()
    finally:
        hosts.__exit__(None, None, None)
    a = hosts.address("hostA")
    events = json.loads((out / "events.json").read_text())
    moved = {e["process"]: host_of(e["worker"]) for e in events if e["event"] == "moved"}
    assert moved == {f"obc-{uav}": a for uav in killed}, events
    restarted = {e["process"] for e in events if e["event"] == "restarted"}
    absent = {e["process"] for e in events if e["event"] == "absent"}
    answering = {e["process"] for e in events if e["event"] == "answering"}
    # A killed OBC the sim timed out answers again; one up again at its new address before
    # the sim's lockstep timeout for it ran out answered in time and was never absent.
    assert restarted == set(moved) and answering == absent and absent <= restarted, events
    run = json.loads((out / "run.json").read_text())
    assert {host_of(run["processes"][f"obc-{uav}"]["worker"]) for uav in killed} == {a}
    ends = json.loads((out / "endpoints.json").read_text())
    assert all(ends["uavs"][uav - 1]["gcs_udp"].startswith(f"{a}:") for uav in killed)
    result = json.loads((out / "sim-result.json").read_text())
    assert result["done"] and result["counters"]["frames"] == DURATION_S * 50
    for uav in killed:
        path = out / "journal" / f"uav-{uav}.journal"
        assert path.stat().st_size >= shipped[uav]  # nothing shipped before the kill is lost
        j = journal.read(path)
        assert j.status in ("intact", "cut short"), j.integrity()  # never damaged
        last_s = max(r.time_us for r in j.records) * 1e-6
        again = journal.read(out / "journal" / f"uav-{uav}.r1.journal")  # on hostA
        times = [r.time_us * 1e-6 for r in again.outputs()]  # its answers, from the kill on
        assert again.status == "intact" and max(times) > 59.0
        back_s = min(times)
        # gone: when the sim found it absent, or (never absent) its first answer from hostA
        gone_s = min([e["sim_t"] for e in events
                      if e["event"] == "absent" and e["process"] == f"obc-{uav}"] or [back_s])
        # journaled until shortly before it was gone (2 s lockstep timeout, 1 s of shipping
        # and 50 ms of journal flush lost, at this machine's speed)
        assert gone_s - 20.0 < last_s <= gone_s <= back_s, (uav, last_s, gone_s)
        print(f"UAV {uav}: journal shipped to sim time {last_s:.2f} s, "
              f"{'absent' if f'obc-{uav}' in absent else 'never absent'}, "
              f"restarted on hostA from {back_s:.2f} s")
    for uav in set(range(1, N_UAVS + 1)) - set(killed):
        assert journal.read(out / "journal" / f"uav-{uav}.journal").status == "intact"
    report = swarm("report", str(out), timeout=300)
    assert report.returncode == 0, report.stdout + report.stderr


@pytest.mark.slow
def test_a_ground_station_on_another_host_tunes_a_uav_of_the_spread_swarm(tmp_path: Path
                                                                          ) -> None:
    """From a fourth host, with nothing but the run directory's endpoints.json: list UAV 1's
    parameters (its OBC on hostB), set its PUR_RHO over UDP (confirmed), read it back over
    the ground station's radio (TCP to the radio network on hostA); the change is journaled
    and its persisted value shipped into the run directory."""
    scenario = scenario_copy(tmp_path, "paper-table1-d3")
    env = worker_env()
    hosts = hosts_or_skip(["sched", "hostA", "hostB", "gcs"])
    out = tmp_path / "run"
    try:
        scheduler, _ = start_cluster(hosts, tmp_path, env)
        launcher = launch_spread_lockstep(hosts, scenario, out, scheduler,
                                          tmp_path / "launcher.log", env)

        def gcs(*args: str) -> subprocess.CompletedProcess[str]:
            return hosts.run("gcs", [sys.executable, "-m", "swarm.cli", "gcs", *args],
                             timeout=60, cwd=ROOT, env=env)

        listed = gcs("list", str(out), "--uav", "1")
        assert listed.returncode == 0, listed.stdout + listed.stderr
        assert "UAV 1: 10 parameters" in listed.stdout
        setting = gcs("set", str(out), "--uav", "1", "PUR_RHO", "0.15")
        assert setting.returncode == 0, setting.stdout + setting.stderr
        assert "UAV 1: PUR_RHO = 0.15 confirmed" in setting.stdout
        got = gcs("get", str(out), "--uav", "1", "PUR_RHO", "--via", "radio")
        assert got.returncode == 0, got.stdout + got.stderr
        assert "UAV 1: PUR_RHO = 0.15" in got.stdout
        time.sleep(1.0)  # a shipment or more
        launcher.send_signal(signal.SIGINT)  # stops the rig in order
        assert launcher.wait(timeout=120) == 130, (tmp_path / "launcher.log").read_text()
    finally:
        hosts.__exit__(None, None, None)
    run = json.loads((out / "run.json").read_text())
    assert host_of(run["processes"]["obc-1"]["worker"]) == hosts.address("hostB")
    j = journal.read(out / "journal" / "uav-1.journal")
    changes = [json.loads(r.payload) for r in j.records if r.kind == Kind.EVENT]
    changes = [e for e in changes if e.get("event") == "param"]
    assert [(e["name"], e["old"], e["via"]) for e in changes] == [("PUR_RHO", 0.1, "udp")]
    persisted = json.loads((out / "params" / "uav-1.json").read_text())["values"]
    assert persisted["PUR_RHO"] == pytest.approx(0.15)
