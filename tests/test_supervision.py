"""The launcher's supervision policy, driven directly (swarm.rig.supervision): no process, socket or
sleep; the tests own the clock. What a real run does with the same rules is in
test_faults.py, test_sitl.py::test_killed_obc_is_restarted_and_the_run_completes and
test_run_multihost.py::test_a_killed_worker_s_obcs_restart_on_the_other.
"""

from __future__ import annotations

import inspect
import json
import math
import signal
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from sim_core_util import Driver, answer, new_core, sim_config

from obc import formation
from swarm.rig.launcher import Supervisor
from swarm.rig.spawner import Child, LocalSpawner, Spawner
from swarm.rig.supervision import Exit, Record, Restart, Retire, Stop, SupervisionCore
from swarm.runlayout import RunLayout
from swarm.scenario.model import Supervision, load
from swarm.scenario.wiring import RunOptions

ROOT = Path(__file__).resolve().parents[1]

N = 3
POLICY = Supervision(restart=True, max_restarts=3, hang_timeout_s=5.0)


def core(policy: Supervision = POLICY, n: int = N) -> SupervisionCore:
    return SupervisionCore(policy, n)


def events(actions: list) -> list[tuple[str, str | None]]:
    return [(a.doc["event"], a.doc.get("process")) for a in actions if isinstance(a, Record)]


def restarts(actions: list) -> list[Restart]:
    return [a for a in actions if isinstance(a, Restart)]


def status(t_s: float, **extra: object) -> str:
    return json.dumps({"t": t_s, "frame": int(t_s * 50), "absent": [], **extra})


def timeout(uav: int, t_s: float) -> str:
    return status(t_s, event={"t": t_s, "uav": uav, "event": "timeout"})


def answering(uav: int, t_s: float) -> str:
    return status(t_s, event={"uav": uav, "event": "answering"})


def die(c: SupervisionCore, name: str, now_s: float = 0.0, code: int = -9) -> list:
    """`name` exits; a restart the core asks for comes up."""
    acts = c.on_obcs(now_s, {name: Exit(code)}) if name.startswith("obc-") \
        else c.on_exit(name, Exit(code))
    for r in restarts(acts):
        acts += c.on_restarted(r, pid=1000 + r.restart)
    return acts


# -- a dead OBC ----------------------------------------------------------------------------------

def test_a_dead_obc_is_restarted_once_and_recorded() -> None:
    c = core()
    c.on_sim_line(status(100.0), now_s=0.0)
    acts = c.on_obcs(0.0, {"obc-2": Exit(-signal.SIGKILL)})
    assert acts[0] == Record({"sim_t": 100.0, "event": "exited", "process": "obc-2",
                              "code": -signal.SIGKILL})
    # the dead one is released before the new one starts
    assert acts[1:] == [Retire("obc-2"), Restart("obc-2", "exited", 1)]
    assert c.restarts == {"obc-2": 1}
    done = c.on_restarted(acts[2], pid=4242)
    assert done == [Record({"sim_t": 100.0, "event": "restarted", "process": "obc-2",
                            "reason": "exited", "restart": 1, "pid": 4242})]
    assert c.watched("obc-2")


def test_an_obc_whose_worker_was_lost_is_restarted_as_exited() -> None:
    """A worker that left the cluster ends its processes with no status (swarm.rig.remote)."""
    c = core()
    acts = c.on_obcs(0.0, {"obc-1": Exit(None)})
    assert acts[0].doc["code"] is None
    assert restarts(acts) == [Restart("obc-1", "exited", 1)]


def test_only_the_obcs_that_exited_are_touched_in_uav_order() -> None:
    c = core()
    acts = c.on_obcs(0.0, {"obc-3": Exit(1), "obc-1": Exit(0)})
    assert [(r.process, r.restart) for r in restarts(acts)] == [("obc-1", 1), ("obc-3", 1)]
    assert events(acts) == [("exited", "obc-1"), ("exited", "obc-3")]
    assert "obc-2" not in c.restarts


def test_repeated_deaths_give_up_after_max_restarts() -> None:
    c = core()
    for k in range(1, POLICY.max_restarts + 1):
        assert [r.restart for r in restarts(die(c, "obc-1"))] == [k]
    last = die(c, "obc-1")
    assert restarts(last) == []
    assert last[1:] == [Retire("obc-1"), Record({"sim_t": None, "event": "given-up",
                                                 "process": "obc-1", "reason": "exited",
                                                 "restarts": POLICY.max_restarts})]
    assert not c.watched("obc-1")
    # given up: not looked at again, neither dead nor hung
    assert c.on_obcs(1.0, {"obc-1": Exit(-9)}) == []
    c.on_sim_line(timeout(1, 50.0), now_s=2.0)
    assert c.next_deadline_s() is None
    assert c.on_obcs(100.0, {}) == []
    assert c.restarts == {"obc-1": POLICY.max_restarts}


def test_each_uav_has_its_own_restart_count() -> None:
    c = core(Supervision(max_restarts=1))
    die(c, "obc-1")
    assert [r.restart for r in restarts(die(c, "obc-2"))] == [1]
    assert ("given-up", "obc-1") in events(die(c, "obc-1"))
    assert c.watched("obc-2") and c.watched("obc-3")


def test_restart_off_gives_up_at_the_first_death() -> None:
    c = core(Supervision(restart=False))
    acts = die(c, "obc-2")
    assert restarts(acts) == [] and ("given-up", "obc-2") in events(acts)
    assert c.restarts == {}


@given(policy=st.builds(Supervision, restart=st.booleans(),
                        max_restarts=st.integers(0, 6)),
       deaths=st.lists(st.integers(1, N), max_size=30))
def test_no_process_is_restarted_more_than_its_limit(policy: Supervision,
                                                     deaths: list[int]) -> None:
    c = core(policy)
    started = {uav: 0 for uav in range(1, N + 1)}
    gave_up = {uav: 0 for uav in range(1, N + 1)}
    for uav in deaths:
        acts = die(c, f"obc-{uav}")
        started[uav] += len(restarts(acts))
        gave_up[uav] += events(acts).count(("given-up", f"obc-{uav}"))
    limit = policy.max_restarts if policy.restart else 0
    for uav in range(1, N + 1):
        died = deaths.count(uav)
        assert started[uav] == min(died, limit)
        assert gave_up[uav] == (1 if died > limit else 0)
        assert c.watched(f"obc-{uav}") == (died <= limit)


def test_a_restart_that_fails_counts_and_the_next_poll_tries_again() -> None:
    c = core(Supervision(max_restarts=2))
    first = restarts(c.on_obcs(0.0, {"obc-1": Exit(1)}))[0]
    assert events(c.on_restart_failed(first, "obc-1 did not start")) == [
        ("restart-failed", "obc-1")]
    second = restarts(c.on_obcs(1.0, {"obc-1": Exit(None)}))
    assert [r.restart for r in second] == [2]
    c.on_restart_failed(second[0], "again")
    assert ("given-up", "obc-1") in events(c.on_obcs(2.0, {"obc-1": Exit(None)}))


def test_an_obc_that_could_not_write_stops_the_run_instead_of_restarting() -> None:
    c = core()
    assert c.stop_if_failed() == []
    acts = c.on_obcs(0.0, {"obc-2": Exit(1, "cannot write journal/uav-2.journal: full")})
    assert events(acts) == [("exited", "obc-2")] and restarts(acts) == []
    c.note_write_failed("a later failure, a consequence of the first")
    assert c.write_failed == "cannot write journal/uav-2.journal: full"
    stop = c.stop_if_failed()
    assert events(stop) == [("write-failed", None)]
    assert stop[0].doc["reason"] == c.write_failed
    assert stop[-1] == Stop(c.write_failed)


# -- a hung OBC ----------------------------------------------------------------------------------

def test_an_absent_obc_is_hung_only_after_the_hang_timeout() -> None:
    c = core()
    acts = c.on_sim_line(timeout(2, 50.0), now_s=100.0)
    assert acts == [Record({"sim_t": 50.0, "event": "absent", "process": "obc-2"})]
    assert c.next_deadline_s() == 105.0
    assert c.on_obcs(104.9, {}) == []
    assert c.on_obcs(105.0, {}) == []  # more than the timeout, not as long as it
    acts = c.on_obcs(105.01, {})
    assert acts == [Retire("obc-2"), Restart("obc-2", "hung", 1)]
    c.on_restarted(acts[1], pid=7)
    # timed afresh: the restarted one is not hung again by the old absence
    assert c.next_deadline_s() is None and c.on_obcs(200.0, {}) == []


def test_a_repeated_timeout_does_not_restart_the_hang_clock() -> None:
    c = core()
    c.on_sim_line(timeout(1, 50.0), now_s=100.0)
    c.on_sim_line(timeout(1, 52.0), now_s=103.0)
    assert c.next_deadline_s() == 105.0
    assert restarts(c.on_obcs(105.5, {})) == [Restart("obc-1", "hung", 1)]


def test_an_obc_answering_again_is_not_hung() -> None:
    c = core()
    c.on_sim_line(timeout(3, 50.0), now_s=100.0)
    assert events(c.on_sim_line(answering(3, 53.0), now_s=104.0)) == [("answering", "obc-3")]
    assert c.next_deadline_s() is None
    assert c.on_obcs(1000.0, {}) == []


def test_a_dead_obc_is_restarted_as_exited_even_when_also_absent() -> None:
    c = core()
    c.on_sim_line(timeout(2, 50.0), now_s=100.0)
    acts = c.on_obcs(110.0, {"obc-2": Exit(-9)})
    assert [r.reason for r in restarts(acts)] == ["exited"]


def test_a_hung_obc_past_its_limit_is_killed_and_given_up() -> None:
    c = core(Supervision(max_restarts=0))
    c.on_sim_line(timeout(1, 50.0), now_s=100.0)
    acts = c.on_obcs(106.0, {})
    assert acts[0] == Retire("obc-1")  # a stopped process is killed, not left behind
    assert events(acts) == [("given-up", "obc-1")] and acts[1].doc["reason"] == "hung"
    assert c.on_obcs(200.0, {}) == []


def test_the_sims_own_timeout_lines_declare_a_hang() -> None:
    """The seam with the sim: status lines a SimCore writes when UAV 2 stops answering, fed
    to the supervision core on the same clock, make it absent, then hung."""
    sim = new_core(sim_config(lockstep=True, duration_s=60.0))
    drv = Driver(sim)
    drv.start()
    sup = core()
    seen = 0
    absent: list[tuple[str, float]] = []
    while not absent:
        for h in drv.heard[seen:]:  # UAVs 1 and 3 answer every frame at once, 2 never
            if h.uav != 2:
                drv.deliver(answer(h.uav, h.t_us, 0.0), settle=False)
        seen = len(drv.heard)
        drv.at(max(drv.now_s, sim.deadline_s))
        for line in sim.records.status:
            absent += [(act.doc["process"], drv.now_s)
                       for act in sup.on_sim_line(json.dumps(line), drv.now_s)
                       if isinstance(act, Record) and act.doc["event"] == "absent"]
        sim.records.status.clear()
        assert sim.time_us < 30_000_000, "the sim never reported an OBC absent"
    assert [name for name, _ in absent] == ["obc-2"]
    absent_at = absent[0][1]
    assert sup.next_deadline_s() == absent_at + POLICY.hang_timeout_s
    assert restarts(sup.on_obcs(absent_at + POLICY.hang_timeout_s + 0.01, {})) == [
        Restart("obc-2", "hung", 1)]


# -- the radio network and the sim ---------------------------------------------------------------

def test_the_radio_network_is_restarted_with_a_count_of_its_own() -> None:
    c = core(Supervision(max_restarts=1))
    die(c, "obc-1")
    acts = die(c, "link")
    assert events(acts)[0] == ("exited", "link")
    assert [(r.process, r.reason, r.restart) for r in restarts(acts)] == [("link", "exited", 1)]
    assert ("given-up", "link") in events(die(c, "link"))
    assert c.on_exit("link", Exit(1)) == []
    assert c.restarts == {"obc-1": 1, "link": 1}


def test_the_sims_death_ends_the_run() -> None:
    c = core()
    c.on_sim_line(status(60.0), now_s=0.0)
    acts = c.on_sim_exit(-signal.SIGKILL)
    assert acts[0] == Record({"sim_t": 60.0, "event": "exited", "process": "sim",
                              "code": -signal.SIGKILL})
    assert acts[-1] == Stop("the flight-dynamics process ended") and len(acts) == 2


def test_the_sims_normal_end_is_no_event() -> None:
    c = core()
    c.on_sim_line(json.dumps({"result": {"done": True, "t": 600.0, "counters": {}}}), 0.0)
    assert [type(a) for a in c.on_sim_exit(0)] == [Stop]
    assert c.sim_result == {"done": True, "t": 600.0, "counters": {}}
    # a status 1 after its result is still an exit worth recording
    assert events(c.on_sim_exit(1)) == [("exited", "sim")]


def test_the_sims_write_failure_stops_the_run() -> None:
    c = core()
    c.on_sim_line(json.dumps({"result": {"write_failed": "cannot write truth.csv"}}), 0.0)
    assert c.write_failed == "cannot write truth.csv"
    assert isinstance(c.stop_if_failed()[-1], Stop)


def test_lines_that_are_not_the_sims_json_change_nothing() -> None:
    c = core()
    for line in ("", "READY\n", "[1, 2]", "17", "{not json"):
        assert c.on_sim_line(line, 0.0) == []
    assert c.last_status == {} and c.sim_result is None


# -- missed realtime frames ----------------------------------------------------------------------

def test_missed_frames_are_recorded_at_most_once_per_interval_and_all_at_the_end() -> None:
    c = core()
    got = []
    for now_s, missed in ((0.0, 10), (3.0, 20), (4.99, 25), (5.0, 30), (6.0, 30), (12.0, 31)):
        got += c.on_sim_line(status(now_s, missed=missed), now_s)
    got += c.on_sim_line(json.dumps({"result": {"counters": {"missed_frames": 40}}}), 12.5)
    docs = [a.doc for a in got]
    assert [(d["frames"], d["total"]) for d in docs] == [(10, 10), (20, 30), (1, 31), (9, 40)]
    assert all(d["event"] == "missed-frames" and d["process"] == "sim" for d in docs)
    assert sum(d["frames"] for d in docs) == docs[-1]["total"]  # every frame, once


def test_a_missed_count_that_did_not_grow_is_no_event() -> None:
    c = core()
    c.on_sim_line(status(0.0, missed=5), 0.0)
    assert c.on_sim_line(status(1.0, missed=5), 100.0) == []
    assert c.on_sim_line(status(1.0, missed="5"), 200.0) == []


# -- what the progress line shows ----------------------------------------------------------------

def _circle(t_s: float, radius_m: float, sep_deg: tuple[float, ...]) -> str:
    angles = [math.radians(a) for a in np.cumsum((0.0, *sep_deg[:-1]))]
    pos = [[radius_m * math.cos(a), radius_m * math.sin(a), 100.0] for a in angles]
    return status(t_s, pos=pos)


def test_settled_needs_a_steady_circle_for_thirty_seconds() -> None:
    eq = formation.equilibrium([0.9, 0.8, 0.7], 1, 15.0, 0.2)
    sep = tuple(eq.separations_deg)
    c = core()
    assert not c.settled((0.0, 0.0))
    c.on_sim_line(_circle(0.0, eq.radius_m, sep), 0.0)
    c.on_sim_line(_circle(20.0, eq.radius_m, sep), 1.0)
    assert not c.settled((0.0, 0.0))  # not 30 s of it yet
    c.on_sim_line(_circle(31.0, eq.radius_m, sep), 2.0)
    assert c.settled((0.0, 0.0))
    moved = (sep[0] + 5.0, sep[1] - 5.0, sep[2])
    c.on_sim_line(_circle(32.0, eq.radius_m, moved), 3.0)
    assert not c.settled((0.0, 0.0))


def test_the_history_is_bounded() -> None:
    c = core()
    for k in range(1000):
        c.on_sim_line(_circle(float(k), 60.0, (120.0, 120.0, 120.0)), float(k))
    assert len(c.history) <= 400 and c.history[-1][0] == 999.0


# -- the wrapper carries the actions out -----------------------------------------------------------

@dataclass
class FakeChild(Child):
    """A process that is never started: it runs until signalled."""

    signals: list[int] = field(default_factory=list)
    closed: bool = False

    def alive(self) -> bool:
        return not self.signals

    def signal(self, sig: int) -> None:
        self.signals.append(sig)

    def wait(self, timeout: float) -> int | None:
        return None if self.alive() else -self.signals[-1]

    def close(self) -> None:
        self.closed = True


@dataclass
class FakeSpawner:
    """Every process on one worker, never moved."""

    spawned: list[tuple[str, tuple[str, ...], tuple[Path, ...]]] = field(default_factory=list)

    def child(self, name: str, command: str, config: Path, extra: Sequence[str], log: Path, *,
              batch: bool = False, group_nice: bool = False, short_slice: bool = False,
              restore: Sequence[Path] = ()) -> Child:
        self.spawned.append((name, tuple(extra), tuple(restore)))
        return FakeChild(name, [command], log)

    def worker_of(self, name: str) -> str | None:
        return "tcp://10.0.0.2:8788"

    def relocate(self, uav: int) -> str | None:
        return None

    def tell_sim(self, line: str) -> None:
        raise AssertionError("nothing moved")

    def close(self) -> None:
        """Nothing held."""


def test_the_supervisor_kills_what_the_core_retires_and_spawns_through_its_spawner(
        tmp_path: Path) -> None:
    scn = load(ROOT / "scenarios" / "paper-fig6-three.yaml")
    layout = RunLayout(tmp_path)
    layout.make()
    spawner = FakeSpawner()
    sup = Supervisor(scn, layout, RunOptions(lockstep=True), spawner=spawner)
    hung = FakeChild("obc-2", ["obc"], tmp_path / "obc-2.log")
    sup.children["obc-2"] = hung
    sup._carry_out([Retire("obc-2"), sup.core.record("given-up", process="obc-2")])
    assert hung.signals == [signal.SIGKILL] and hung.closed  # a stopped process is killed
    assert json.loads((tmp_path / "events.json").read_text())[-1]["event"] == "given-up"
    # a restarted OBC: its restart number, and its tuned parameters carried to wherever it runs
    sup.core.restarts["obc-2"] = 2
    layout.params(2).parent.mkdir(parents=True, exist_ok=True)
    layout.params(2).write_text("{}")
    sup._obc_child(2)
    assert spawner.spawned == [("obc-2", ("--restart", "2"),
                                (layout.params(2).relative_to(tmp_path),))]
    assert sup._where(hung) == {"worker": "tcp://10.0.0.2:8788"}


def _methods(cls: type) -> dict[str, inspect.Signature]:
    return {n: inspect.signature(v) for n, v in vars(cls).items()
            if inspect.isfunction(v) and not n.startswith("_")}


def test_both_spawners_are_the_protocol() -> None:
    """The supervisor has one code path for both: every method the protocol names, taking
    the same parameters (distributed is imported only here and in a cluster run)."""
    from swarm.rig.remote import RemoteRig

    wanted = _methods(Spawner)
    assert set(wanted) == {"child", "worker_of", "relocate", "tell_sim", "close"}
    for impl in (LocalSpawner, RemoteRig, FakeSpawner):
        have = _methods(impl)
        for name, sig in wanted.items():
            assert list(have[name].parameters) == list(sig.parameters), (impl, name)
