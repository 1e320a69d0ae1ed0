"""The interactive ground station: the screen refreshed at 1 Hz or faster, commands typed below.

On a terminal the screen is redrawn in place (ANSI cursor-home and clear codes, no curses) and
keys are read one by one (cbreak mode), so typing is never interrupted by a refresh. Anywhere
else (a pipe, a test) each refresh is printed as a block of lines ending with a form feed and
commands are read line by line; the end of the input ends the session.

Commands (also ``help``)::

    list [UAV|all]              every parameter, by index, with units and meanings
    get UAV|all NAME            one parameter
    set UAV|all NAME VALUE      confirmed write (echo checked, 3 tries)
    formation SEP1,SEP2,... [R] new separations (deg) at the radius now (or R m)
    quit
"""

from __future__ import annotations

import contextlib
import os
import shlex
import shutil
import sys
from collections import deque
from collections.abc import Iterator
from typing import IO, Any

from groundstation import actions
from groundstation.actions import Action
from groundstation.links import RadioLink, UdpLink
from groundstation.paramclient import ParamOp
from groundstation.station import GroundStation
from groundstation.view import screen
from obc.formation import FormationError

MESSAGES_KEPT = 12
HELP = [
    "list [UAV|all]   get UAV|all NAME   set UAV|all NAME VALUE",
    "formation SEP1,SEP2,...[ R_m]  (separations f12,f23,...,fn1 in deg; keeps the radius)",
    "quit",
]
CLEAR_TO_EOL = "\x1b[K"
HOME = "\x1b[H"
CLEAR_BELOW = "\x1b[J"


class TerminalApp:
    def __init__(self, station: GroundStation, *, out: IO[str] | None = None,
                 inp: IO[str] | None = None, refresh_s: float = 0.5,
                 title: str = "swarm gcs") -> None:
        self.station = station
        self.out = out or sys.stdout
        self.inp = inp if inp is not None else sys.stdin
        self.refresh_s = min(refresh_s, 1.0)
        self.title = title
        self.messages: deque[str] = deque(maxlen=MESSAGES_KEPT)
        self.actions: list[Action] = []
        self._typed = ""
        self._pending_input = ""
        self._quit = False
        self._tty = _isatty(self.out) and _isatty(self.inp)
        self._input_open = True
        self._gain_ops: dict[tuple[int, str], ParamOp] = {}
        self._status_seen: dict[int, int] = {}
        self._udp_mark: tuple[float, int] | None = None  # (time, bytes) of the last rate
        self._udp_last_rate: float | None = None
        self.frames = 0

    # -- commands ----------------------------------------------------------------------------
    def say(self, line: str) -> None:
        self.messages.append(line)

    def command(self, line: str) -> None:
        """Run one typed command (results arrive in the messages as operations finish)."""
        try:
            words = shlex.split(line)
        except ValueError as exc:
            self.say(f"? {exc}")
            return
        if not words:
            return
        verb, args = words[0].lower(), words[1:]
        state = self.station.state
        try:
            if verb in ("quit", "exit", "q"):
                self._quit = True
                return
            if verb == "help":
                for h in HELP:
                    self.say(h)
                return
            if verb == "list":
                action = actions.list_action(actions.resolve_uavs(
                    state, args[0] if args else actions.ALL), compact=True)
            elif verb == "get" and len(args) == 2:
                action = actions.get_action(actions.resolve_uavs(state, args[0]), args[1])
            elif verb == "set" and len(args) == 3:
                action = actions.set_action(actions.resolve_uavs(state, args[0]), args[1],
                                            float(args[2]))
            elif verb == "formation" and len(args) in (1, 2):
                from groundstation.reshape import parse_separations

                radius = float(args[1]) if len(args) == 2 else None
                action = actions.formation_action(state, parse_separations(args[0]), radius)
            else:
                self.say(f"? {line.strip()}: see 'help'")
                return
        except (ValueError, FormationError) as exc:
            self.say(f"? {exc}")
            return
        if not action.ops:
            self.say(f"{action.title}: no UAV to ask")
            return
        for text in action.preface:
            self.say(text)
        self.say(f"{action.title}: sent")
        for op in action.ops:
            self.station.params.add(op)
        self.actions.append(action)

    def _finish_actions(self) -> None:
        for action in [a for a in self.actions if a.done]:
            self.actions.remove(action)
            for text in action.result():
                self.say(text)

    def _ask_gains(self) -> None:
        for key, op in list(self._gain_ops.items()):
            if op.done and not op.ok:
                del self._gain_ops[key]  # ask again later
        pending = set(self._gain_ops)
        for op in actions.gain_requests(self.station.state, pending):
            self._gain_ops[(op.sysid, op.name)] = self.station.params.add(op)

    def _collect_status(self) -> None:
        for u in self.station.state.sorted():
            new = u.status_total - self._status_seen.get(u.sysid, 0)
            if new > 0:
                for _, text in list(u.status)[-new:]:
                    self.say(f"UAV {u.sysid}: {text}")
            self._status_seen[u.sysid] = u.status_total

    # -- screen ------------------------------------------------------------------------------
    def render(self) -> list[str]:
        st = self.station
        now = st.now()
        radio = st.link_of(RadioLink)
        load = None if radio is None else radio.load
        udp = st.link_of(UdpLink)
        udp_rate = None
        if udp is not None:
            udp_rate = self._udp_rate(udp, now)
        height = shutil.get_terminal_size().lines - 1 if self._tty else None
        return screen(st.state, now, load=load, udp_bytes_per_s=udp_rate,
                      udp_send_errors=0 if udp is None else udp.send_errors,
                      messages=list(self.messages), title=self.title,
                      prompt=self._typed if self._tty else None, height=height)

    def _udp_rate(self, udp: UdpLink, now: float) -> float | None:
        if self._udp_mark is None:
            self._udp_mark = (now, udp.bytes_in)
            return None
        t0, b0 = self._udp_mark
        if now - t0 >= 1.0:
            self._udp_last_rate = (udp.bytes_in - b0) / (now - t0)
            self._udp_mark = (now, udp.bytes_in)
        elif self._udp_last_rate is None and now - t0 > 0.2:
            return (udp.bytes_in - b0) / (now - t0)  # the first second, as far as it went
        return self._udp_last_rate

    def draw(self) -> None:
        lines = self.render()
        if self._tty:
            self.out.write(HOME + "".join(f"{ln}{CLEAR_TO_EOL}\n" for ln in lines[:-1])
                           + lines[-1] + CLEAR_TO_EOL + CLEAR_BELOW)
        else:
            self.out.write("\n".join(lines) + "\n\f\n")
        self.out.flush()
        self.frames += 1

    # -- input -------------------------------------------------------------------------------
    def _read_input(self) -> None:
        if self._tty:
            data = os.read(self.inp.fileno(), 1024).decode(errors="replace")
            for ch in data:
                if ch in "\r\n":
                    line, self._typed = self._typed, ""
                    self.command(line)
                elif ch in "\x7f\b":
                    self._typed = self._typed[:-1]
                elif ch == "\x04":  # Ctrl-D
                    self._quit = True
                elif ch.isprintable():
                    self._typed += ch
            return
        # Raw reads and our own line buffer: a buffered readline would keep lines that
        # select() then never reports.
        raw = os.read(self.inp.fileno(), 4096)
        if not raw:
            self._input_open = False
            self._quit = True
            return
        self._pending_input += raw.decode(errors="replace")
        while "\n" in self._pending_input:
            line, self._pending_input = self._pending_input.split("\n", 1)
            self.command(line)
            if self._quit:
                return

    # -- loop --------------------------------------------------------------------------------
    def run(self) -> int:
        with _cbreak(self.inp if self._tty else None):
            next_draw = self.station.now()
            while not self._quit:
                now = self.station.now()
                if now >= next_draw:
                    self._ask_gains()
                    self._collect_status()
                    self._finish_actions()
                    self.draw()
                    next_draw = now + self.refresh_s
                extra = [self.inp] if self._input_open else []
                ready = self.station.pump(min(0.1, max(0.0, next_draw - now)), extra)
                if ready:
                    self._read_input()
            self._finish_actions()
            if self._tty:
                self.out.write("\n")
                self.out.flush()
        return 0


def _isatty(f: Any) -> bool:
    try:
        return bool(f.isatty())
    except (AttributeError, ValueError):
        return False


@contextlib.contextmanager
def _cbreak(inp: IO[str] | None) -> Iterator[None]:
    """Keys one by one without echo, restored on the way out."""
    if inp is None:
        yield
        return
    import termios
    import tty

    fd = inp.fileno()
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        new = termios.tcgetattr(fd)
        new[3] &= ~termios.ECHO
        termios.tcsetattr(fd, termios.TCSANOW, new)
        yield
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
