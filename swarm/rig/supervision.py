"""The launcher's supervision policy as a deterministic core: what to do when a process of the
rig exits, hangs or reports, decided without touching a process.

No processes, pipes or clock inside: the wall clock comes in as an argument (``now_s``, seconds
of a monotonic clock, read by the caller), what happened comes in as calls, and what the core
decides comes out as :data:`Action` values the caller carries out in order. The launcher's
:class:`~swarm.rig.launcher.Supervisor` only starts and stops processes, reads their output and
writes files; the tests drive the same core with the clock values they choose.

In (each call returns the actions to carry out now):

* :meth:`SupervisionCore.on_sim_line` a line the sim printed (a status line, its result);
* :meth:`SupervisionCore.on_sim_exit` the sim ended;
* :meth:`SupervisionCore.on_obcs`     a poll of the OBCs: those that exited since, and the
  clock, against which the absent ones are timed;
* :meth:`SupervisionCore.on_exit`     the radio network (or one OBC) exited;
* :meth:`SupervisionCore.on_restarted`, :meth:`SupervisionCore.on_restart_failed` how a
  :class:`Restart` went;
* :meth:`SupervisionCore.note_write_failed` a file of the run could not be written;
  :meth:`SupervisionCore.stop_if_failed` then ends the run.

Out, besides the actions: :meth:`SupervisionCore.next_deadline_s`, the clock reading at which an
absent OBC counts as hung if nothing comes before; what the run's summary reports (restarts,
the sim's last status and result, the first file that could not be written).

Rules:

* An OBC that exits is restarted, unless it said it could not write a file (``WRITE-FAILED``):
  a restarted one could not journal either, so the run stops.
* An OBC the sim reports absent (its lockstep ``timeout`` event) and that has not answered
  again for more than ``hang_timeout_s`` of wall time is killed and restarted (``hung``).
* The radio network is restarted when it exits.
* Each process is restarted at most ``max_restarts`` times (none when ``restart`` is off); the
  next time it is given up: never restarted or timed again. A restart that fails to start the
  process counts as one; the dead process is seen exited at the next poll.
* The sim's end ends the run (recorded as ``exited`` unless it ended with its result and
  status 0).
* Realtime frames the sim sent late become ``missed-frames`` records, at most one per
  ``missed_event_every_s``, the rest with the sim's result.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from obc import formation
from swarm.scenario.model import Supervision

MISSED_EVENT_EVERY_S = 5.0
HISTORY_KEPT = 400  # status positions held for the live settled check; trimmed by a quarter
SETTLE_WINDOW_S = 30.0  # of sim time: the live settled check compares now with this long ago


@dataclass(frozen=True)
class Record:
    """An event for events.json: `doc` without its wall time (the caller stamps it)."""

    doc: dict[str, Any]


@dataclass(frozen=True)
class Retire:
    """Kill `process` if it still runs and release what holds it (before a restart, or given
    up)."""

    process: str


@dataclass(frozen=True)
class Restart:
    """Start `process` again, its `restart`-th time, after it `reason` (exited, hung); report
    how it went with on_restarted or on_restart_failed."""

    process: str
    reason: str
    restart: int


@dataclass(frozen=True)
class Stop:
    """Supervision is over: the run stops (the sim ended, or a file could not be written)."""

    reason: str


Action = Record | Retire | Restart | Stop


@dataclass(frozen=True)
class Exit:
    """How a process ended: its status (None when unknown: its worker left) and, for an OBC,
    the file it said it could not write."""

    code: int | None
    write_failed: str | None = None


def obc_name(uav: int) -> str:
    return f"obc-{uav}"


@dataclass
class SupervisionCore:
    """The supervision state of one run of `n` UAVs under `policy`."""

    policy: Supervision
    n: int
    missed_event_every_s: float = MISSED_EVENT_EVERY_S
    restarts: dict[str, int] = field(default_factory=dict)  # by process name
    given_up: set[str] = field(default_factory=set)
    absent_since_s: dict[int, float] = field(default_factory=dict)  # by UAV: clock reading
    last_status: dict[str, Any] = field(default_factory=dict)
    sim_result: dict[str, Any] | None = None
    write_failed: str | None = None  # the first file of the run that could not be written
    history: list[tuple[float, list[list[float]]]] = field(default_factory=list)
    missed_reported: int = 0  # realtime frames sent late, as far as the records say
    missed_reported_at_s: float = -math.inf

    def record(self, what: str, **fields: Any) -> Record:
        """An event at the sim's last reported time (`fields` may say another)."""
        return Record({"sim_t": self.last_status.get("t"), "event": what} | fields)

    def watched(self, name: str) -> bool:
        """Whether `name` is still supervised (not given up)."""
        return name not in self.given_up

    def note_write_failed(self, what: str) -> None:
        """Only the first failure is reported: the ones after it follow from it."""
        if self.write_failed is None:
            self.write_failed = what

    # -- the sim -------------------------------------------------------------------------------
    def on_sim_line(self, line: str, now_s: float) -> list[Action]:
        """A line of the sim's stdout; anything but a JSON object is not the sim's to say."""
        try:
            msg = json.loads(line)
        except ValueError:
            return []
        if not isinstance(msg, dict):
            return []
        if "result" in msg:
            self.sim_result = msg["result"]
            if not isinstance(self.sim_result, dict):
                return []
            counters = self.sim_result.get("counters") or {}
            # the last ones, not held back by the rate
            out = self._missed(counters.get("missed_frames"), math.inf)
            if self.sim_result.get("write_failed"):
                self.note_write_failed(str(self.sim_result["write_failed"]))
            return out
        self.last_status = msg
        out = self._missed(msg.get("missed"), now_s)
        if "pos" in msg:
            self.history.append((msg["t"], msg["pos"]))
            if len(self.history) > HISTORY_KEPT:
                del self.history[:HISTORY_KEPT // 4]
        event = msg.get("event")
        if isinstance(event, dict):
            out += self._sim_event(event, now_s)
        return out

    def _sim_event(self, event: dict[str, Any], now_s: float) -> list[Action]:
        uav = event.get("uav")
        name = obc_name(uav) if uav is not None else str(event.get("process"))
        if event.get("event") == "timeout":
            if uav is not None:
                self.absent_since_s.setdefault(uav, now_s)
            return [self.record("absent", process=name, sim_t=event.get("t"))]
        if event.get("event") == "answering":
            if uav is not None:
                self.absent_since_s.pop(uav, None)
            return [self.record("answering", process=name)]
        return []

    def _missed(self, missed: Any, now_s: float) -> list[Action]:
        """At most one record per missed_event_every_s, so that a machine that cannot keep up
        does not rewrite events.json at the status rate."""
        if not isinstance(missed, int) or missed <= self.missed_reported:
            return []
        if now_s - self.missed_reported_at_s < self.missed_event_every_s:
            return []
        rec = self.record("missed-frames", process="sim", frames=missed - self.missed_reported,
                          total=missed)
        self.missed_reported, self.missed_reported_at_s = missed, now_s
        return [rec]

    def on_sim_exit(self, code: int | None) -> list[Action]:
        """An exit with the result and status 0 is the run's normal end, not an event."""
        out: list[Action] = []
        if self.sim_result is None or code != 0:
            out.append(self.record("exited", process="sim", code=code))
        return [*out, Stop("the flight-dynamics process ended")]

    # -- OBCs and the radio network ------------------------------------------------------------
    def on_obcs(self, now_s: float, exited: dict[str, Exit]) -> list[Action]:
        """One poll of the OBCs, UAV by UAV: `exited` those that ended (watched ones only are
        looked at), the others timed against their absence."""
        out: list[Action] = []
        for uav in range(1, self.n + 1):
            name = obc_name(uav)
            if not self.watched(name):
                continue
            if name in exited:
                out += self.on_exit(name, exited[name])
            elif self._hung(uav, now_s):
                out += self._restart(name, "hung")
        return out

    def _hung(self, uav: int, now_s: float) -> bool:
        since = self.absent_since_s.get(uav)
        return since is not None and now_s - since > self.policy.hang_timeout_s

    def on_exit(self, name: str, how: Exit) -> list[Action]:
        """A process other than the sim ended."""
        if not self.watched(name):
            return []
        rec = self.record("exited", process=name, code=how.code)
        if how.write_failed is not None:
            self.note_write_failed(how.write_failed)
            return [rec]
        return [rec, *self._restart(name, "exited")]

    def _restart(self, name: str, why: str) -> list[Action]:
        count = self.restarts.get(name, 0)
        if not self.policy.restart or count >= self.policy.max_restarts:
            self.given_up.add(name)
            return [Retire(name), self.record("given-up", process=name, reason=why,
                                              restarts=count)]
        self.restarts[name] = count + 1
        return [Retire(name), Restart(name, why, count + 1)]

    def on_restarted(self, done: Restart, **fields: Any) -> list[Action]:
        """`done` went: the process runs again (`fields`: its pid, its worker); an OBC is
        timed afresh."""
        if done.process.startswith("obc-"):
            self.absent_since_s.pop(int(done.process.split("-")[1]), None)
        return [self.record("restarted", process=done.process, reason=done.reason,
                            restart=done.restart, **fields)]

    def on_restart_failed(self, done: Restart, reason: str) -> list[Action]:
        """`done` did not start the process; it stays dead and is seen exited at the next
        poll, which restarts it again if its count allows."""
        return [self.record("restart-failed", process=done.process, reason=reason)]

    def stop_if_failed(self) -> list[Action]:
        """A run that could not write a file stops: whatever comes next could not be kept."""
        if self.write_failed is None:
            return []
        return [self.record("write-failed", reason=self.write_failed), Stop(self.write_failed)]

    def next_deadline_s(self) -> float | None:
        """The clock reading past which the first absent OBC counts as hung; None when none
        is absent."""
        due = [since + self.policy.hang_timeout_s for uav, since in self.absent_since_s.items()
               if self.watched(obc_name(uav))]
        return min(due, default=None)

    def settled(self, target_en_m: tuple[float, float]) -> bool:
        """A quick live check: one radius and steady separations over the last ~30 s of sim
        time, around `target_en_m` (east, north, m)."""
        if len(self.history) < 2:
            return False
        t_last, pos_last = self.history[-1]
        old = [h for h in self.history if h[0] <= t_last - SETTLE_WINDOW_S]
        if not old:
            return False
        _, pos_old = old[-1]
        a = np.asarray(pos_last)
        b = np.asarray(pos_old)
        m1 = formation.measure(a[:, 0], a[:, 1], target_en_m)
        m0 = formation.measure(b[:, 0], b[:, 1], target_en_m)
        r = m1.radii_m
        dsep = np.degrees(np.abs(np.angle(np.exp(1j * (m1.separations_rad
                                                        - m0.separations_rad)))))
        return bool(r.max() - r.min() < 0.02 * r.mean() and dsep.max() < 2.0 and m1.d >= 1)
