"""Ground station: live telemetry, formation picture and gain tuning of a running swarm.

    swarm gcs RUN_DIR                       interactive (UDP to every OBC; --via radio: the
    swarm gcs --radio PORT | --udp H:P ...  ground station's own XBee radio of the run)
    swarm gcs RUN_DIR --web [--port 8080] [--bind 127.0.0.1]
                                            the same in a browser (a finished run: played back)

    swarm gcs set RUN_DIR --uav 3 PUR_RHO 0.4         one-shot, for scripts: exit 0 only once
    swarm gcs get RUN_DIR [--uav N|all] PUR_RHO       every UAV concerned confirmed (set) or
    swarm gcs list RUN_DIR [--uav N|all]              answered (get, list); non-zero with a
    swarm gcs formation RUN_DIR 60,110,80,110         one-line reason otherwise

From a run directory it reads endpoints.json (where each OBC listens, the ground station's
radio) and scenario.yaml (the target, the home point, the speed, the signing key file). With
a signing key (the scenario's `signing.key_file`, or --key) every packet it sends is MAVLink 2
signed; the key is never printed or logged. `formation` designs the gains for the requested
separations (f12, f23, ..., fn1 in degrees) keeping the radius in force and k, pushes PUR_RHO to
every UAV, and prints the requested, predicted and measured formation side by side.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from swarm.errors import UsageError, UserError

DEFAULT_TIMEOUT_S = 15.0
DISCOVERY_ALL_S = 2.5  # 'all' without a run directory: listen this long for heartbeats
DEFAULT_WEB_PORT = 8080
DEFAULT_REFRESH_S = 0.5
DEFAULT_WEB_BIND = "127.0.0.1"


class _AnyName:
    """The actions as argparse's choices, letting any first word through (_ActionOrRunDir)."""

    def __init__(self, names: dict[str, Any]) -> None:
        self._names = names

    def __contains__(self, key: object) -> bool:
        return True

    def __iter__(self) -> Any:
        return iter(self._names)


class _ActionOrRunDir(argparse._SubParsersAction):
    """`swarm gcs RUN_DIR` means `swarm gcs ui RUN_DIR`: a first word that is no action."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # argparse only tests a word's membership in choices and lists them, as _AnyName does
        self.choices = _AnyName(self._name_parser_map)  # type: ignore[assignment]  # not a dict

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        if values and values[0] not in self._name_parser_map:
            values = ["ui", *values]
        super().__call__(parser, namespace, values, option_string)


class _Intermixed(argparse.ArgumentParser):
    """An action's parser: its words may come before, between or after the options."""

    _inner = False

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        if self._inner:  # parse_known_intermixed_args calls back into this
            return super().parse_known_args(args, namespace)
        self._inner = True
        try:
            return self.parse_known_intermixed_args(args, namespace)
        finally:
            self._inner = False


def _connection(p: argparse.ArgumentParser, default: Any) -> None:
    g = p.add_argument_group("connection")
    g.add_argument("--radio", metavar="PORT", default=default,
                   help="the ground station's XBee (a pty such as RUN/radio/radio-N, "
                        "/dev/ttyUSB0 or socket://host:port)")
    g.add_argument("--udp", metavar="HOST:PORT", action="append", default=default,
                   help="an OBC's ground-station port (repeat for each UAV)")
    g.add_argument("--via", choices=("udp", "radio"), default=default,
                   help="with RUN_DIR: which link to use (default udp)")
    g.add_argument("--scenario", type=Path, default=default,
                   help="scenario file for the target, home, speed and key (without RUN_DIR)")
    g.add_argument("--key", type=Path, default=default,
                   help="signing key file (default: the scenario's signing.key_file)")
    g.add_argument("--link-id", type=int, default=default,
                   help="MAVLink signing link id (default: the scenario's signing.link_id; "
                        "one-shot commands: the next one)")
    g.add_argument("--timeout", type=float, default=default,
                   help=f"one-shot commands: give up after S seconds (default "
                        f"{DEFAULT_TIMEOUT_S:g})")


def _web_options(p: argparse.ArgumentParser, suppress: Any) -> None:
    g = p.add_argument_group("web page")
    g.add_argument("--web", action="store_true", default=suppress or False,
                   help="serve the ground station as a web page instead of the terminal view")
    g.add_argument("--port", type=int, default=suppress or DEFAULT_WEB_PORT,
                   help=f"--web: TCP port (default {DEFAULT_WEB_PORT}; 0: any free port)")
    g.add_argument("--bind", default=suppress or DEFAULT_WEB_BIND,
                   help=f"--web: address to listen on (default {DEFAULT_WEB_BIND}: this "
                        "machine only)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    _connection(p, None)
    p.add_argument("--refresh", type=float, default=DEFAULT_REFRESH_S,
                   help=f"interactive: screen period in s (default {DEFAULT_REFRESH_S:g}, "
                        "at most 1)")
    _web_options(p, None)
    sub = p.add_subparsers(dest="action", metavar="[ACTION]", action=_ActionOrRunDir,
                           parser_class=_Intermixed)

    def add(name: str, help_text: str, words: str) -> argparse.ArgumentParser:
        sp = sub.add_parser(name, help=help_text, description=help_text)
        _connection(sp, argparse.SUPPRESS)
        sp.add_argument("words", nargs="*", metavar=words)
        return sp

    ui = add("ui", "interactive ground station (the default: `swarm gcs RUN_DIR`)", "RUN_DIR")
    ui.add_argument("--refresh", type=float, default=argparse.SUPPRESS,
                    help=f"screen period in s (default {DEFAULT_REFRESH_S:g}, at most 1)")
    _web_options(ui, argparse.SUPPRESS)
    s = add("set", "set a parameter; exit 0 once every UAV concerned confirmed it",
            "[RUN_DIR] NAME VALUE")
    s.add_argument("--uav", required=True, help="system id, or 'all'")
    g = add("get", "read a parameter of one UAV or all", "[RUN_DIR] NAME")
    g.add_argument("--uav", default="all", help="system id, or 'all' (default)")
    ls = add("list", "every parameter of one UAV or all", "[RUN_DIR]")
    ls.add_argument("--uav", default="all", help="system id, or 'all' (default)")
    f = add("formation", "new separations at the radius now, pushed to every UAV",
            "[RUN_DIR] SEP1,SEP2,...")
    f.add_argument("--radius", type=float, help="keep this radius (m) instead of the one now")


def _split(args: argparse.Namespace) -> tuple[Path | None, list[str]]:
    """(run directory, the action's own words)."""
    action = args.action or "ui"
    words = list(getattr(args, "words", []))
    wanted = {"ui": 0, "set": 2, "get": 1, "list": 0, "formation": 1}[action]
    if len(words) == wanted + 1:
        return Path(words[0]), words[1:]
    if len(words) == wanted:
        return None, words
    raise UsageError(f"gcs {action}: expected [RUN_DIR] followed by {wanted} argument(s), "
                     f"got {' '.join(words) or 'none'}")


# -- building the ground station -----------------------------------------------------------------

def _read_run_dir(run_dir: Path) -> tuple[dict[str, Any], Any]:
    from swarm.scenario import model as scenario

    ends_path = run_dir / "endpoints.json"
    try:
        ends = json.loads(ends_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UsageError(f"{run_dir}: no endpoints.json (not the directory of a running "
                         "`swarm run`?)") from None
    except (OSError, ValueError) as exc:
        raise UsageError(f"{ends_path}: unreadable ({exc})") from None
    return ends, scenario.load(run_dir / "scenario.yaml")


def build_station(args: argparse.Namespace, run_dir: Path | None) -> Any:
    from groundstation.links import RadioLink, UdpLink
    from groundstation.signing import GcsCodec, key_from
    from groundstation.station import GroundStation
    from groundstation.swarmstate import Geometry, SwarmState
    from obc.signing import SigningKeyError
    from wire import geo
    from wire.address import parse_host_port
    from wire.hil import DEFAULT_HOST

    ends: dict[str, Any] | None = None
    scn = None
    if run_dir is not None:
        ends, scn = _read_run_dir(run_dir)
    elif args.scenario is not None:
        from swarm.scenario import model as scenario

        scn = scenario.load(args.scenario)
    if run_dir is None and not args.radio and not args.udp:
        raise UsageError("give a run directory, --radio PORT or --udp HOST:PORT")
    key_file = args.key if args.key is not None else (
        scn.signing.key_file if scn is not None else None)
    try:
        key = key_from(key_file)
    except SigningKeyError as exc:
        raise UsageError(str(exc)) from None
    if args.link_id is not None:
        link_id = args.link_id
    else:
        # Each signing channel has its own replay stream in the OBCs: a one-shot command
        # signs on the next link id, so that it can run while an interactive ground station
        # signs on the scenario's (two clocks on one stream would look like replays).
        link_id = scn.signing.link_id if scn is not None else 1
        if (args.action or "ui") != "ui":
            link_id = (link_id + 1) % 256
    if not 0 <= link_id <= 255:
        raise UsageError(f"--link-id {link_id}: must be 0..255")
    codec = GcsCodec(key, link_id)
    geometry = Geometry()
    if scn is not None:
        home = scn.sim.home
        geometry = Geometry(geo.GeoOrigin(home[0], home[1], home[2]), scn.target_en_m,
                            scn.agents.speed_mps)
    state = SwarmState(geometry, expected=scn.n if scn is not None and ends is not None
                       else None)
    firmware = scn.link.firmware if scn is not None else "802.15.4"
    api_mode = scn.link.api_mode if scn is not None else 1
    baud = scn.link.baud if scn is not None else 115200
    links: list[Any] = []
    try:
        radio_port = args.radio
        if radio_port is None and ends is not None and args.via == "radio":
            radio_port = ends.get("ground_station_radio")
            if not radio_port:
                raise UsageError(f"{run_dir}: endpoints.json names no ground-station radio")
        udp_addrs = [parse_host_port(a, DEFAULT_HOST) for a in (args.udp or [])]
        known: dict[int, tuple[str, int]] = {}
        if ends is not None and args.via != "radio" and not args.radio:
            for u in ends["uavs"]:
                known[int(u["sysid"])] = parse_host_port(u["gcs_udp"], DEFAULT_HOST)
            udp_addrs += list(known.values())
        if udp_addrs:
            links.append(UdpLink(codec, udp_addrs, known))
        if radio_port:
            links.append(RadioLink(codec, str(radio_port), firmware=firmware,
                                   api_mode=api_mode, baud=baud))
    except ValueError as exc:
        for link in links:
            link.close()
        raise UsageError(str(exc)) from None
    except OSError as exc:
        for link in links:
            link.close()
        raise UserError(f"cannot open the link: {exc}") from None
    command_link = next((ln for ln in links if ln.name == (args.via or "udp")), links[0])
    return GroundStation(links, state, command_link=command_link)


# -- one-shot commands ---------------------------------------------------------------------------

def _await_uavs(station: Any, uavs: list[int], timeout_s: float) -> None:
    """Until each UAV has been heard (and, on the radio, its address learnt)."""
    link = station.command_link

    def heard() -> bool:
        return all(u in station.state.uavs and (not hasattr(link, "knows") or link.knows(u))
                   for u in uavs)

    if not station.wait_for(heard, timeout_s):
        missing = [u for u in uavs if u not in station.state.uavs]
        raise UserError(f"UAV {', '.join(map(str, missing or uavs))} not heard within "
                        f"{timeout_s:g} s on {link.name} (is the swarm running?)")


def _targets(station: Any, which: str, timeout_s: float) -> list[int]:
    from groundstation import actions

    state = station.state
    if which == actions.ALL and state.expected is None:
        station.wait_for(lambda: False, min(DISCOVERY_ALL_S, timeout_s))
        if not state.uavs:
            raise UserError(f"no UAV heard within {min(DISCOVERY_ALL_S, timeout_s):g} s")
    try:
        uavs = actions.resolve_uavs(state, which)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    _await_uavs(station, uavs, timeout_s)
    return uavs


def _finish(action: Any) -> int:
    for line in action.describe():
        print(line)
    if not action.ok:
        errors = action.errors or [f"{action.title}: not done in time"]
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise UserError(errors[0] + more)
    return 0


def _one_shot(args: argparse.Namespace, station: Any, words: list[str]) -> int:
    from groundstation import actions
    from groundstation.reshape import parse_separations
    from obc.formation import FormationError

    timeout = args.timeout if args.timeout is not None else DEFAULT_TIMEOUT_S
    deadline = time.monotonic() + timeout

    def left() -> float:
        return max(0.1, deadline - time.monotonic())

    if args.action == "formation":
        try:
            seps = parse_separations(words[0])
        except FormationError as exc:
            raise UsageError(str(exc)) from None
        state = station.state
        if state.geometry.target_en_m is None:
            raise UsageError("formation needs the target: give RUN_DIR or --scenario")
        uavs = _targets(station, actions.ALL, left())
        gets = actions.gain_requests(state, set())
        station.run(gets, left())
        failed = [op.error for op in gets if op.error]
        if failed:
            raise UserError(failed[0])
        if not station.wait_for(lambda: state.complete() is not None, left()):
            raise UserError(f"no position of every UAV {uavs} within {timeout:g} s")
        try:
            action = actions.formation_action(state, seps, args.radius)
        except FormationError as exc:
            raise UserError(str(exc)) from None
        for line in action.preface:
            print(line)
    else:
        uavs = _targets(station, args.uav, left())
        if args.action == "set":
            try:
                value = float(words[1])
            except ValueError:
                raise UsageError(f"{words[1]!r}: the value must be a number") from None
            action = actions.set_action(uavs, words[0], value)
        elif args.action == "get":
            action = actions.get_action(uavs, words[0])
        else:
            action = actions.list_action(uavs)
    station.run(action.ops, left())
    return _finish(action)


# -- the web page ---------------------------------------------------------------------------------

def _is_loopback(host: str) -> bool:
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class _ReadingShown:
    """What opening a recording reads, on stderr: the files and their size, a progress line
    per file (on a terminal), then what was read and how long it took."""

    def __init__(self, run_dir: Path) -> None:
        from swarm.progress import ProgressLine

        self.run_dir = run_dir
        self.line = ProgressLine()
        self.start_s = time.monotonic()
        self.sizes: list[int] = []

    def __call__(self, files: Sequence[Path], i: int) -> None:
        if i == 0:
            self.sizes = [_size(f) for f in files]
            print(f"swarm gcs: reading {self.run_dir}: {files[0].name} and {len(files) - 1} "
                  f"OBC journals ({sum(self.sizes) / 1e6:.1f} MB)", file=sys.stderr, flush=True)
        done_mb = sum(self.sizes[:i]) / 1e6
        self.line.show(f"swarm gcs: reading {files[i].name} ({i + 1} of {len(files)} files, "
                       f"{done_mb:.0f} of {sum(self.sizes) / 1e6:.0f} MB read)", force=True)

    def done(self, span_s: float, n: int) -> None:
        self.line.done()
        print(f"swarm gcs: read {span_s:g} s of {n} UAVs in "
              f"{time.monotonic() - self.start_s:.1f} s", file=sys.stderr, flush=True)


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0  # missing: reading it says so


@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """The cyclic garbage collector off: reading a recording makes a million journal records
    that hold no cycles, and the collector's passes over them were a third of the reading
    time (2.6 s of CPU for the Table I run of 7 UAVs, 1.7 s without). Only used before the
    web server's thread starts."""
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


def _recorded_face(run_dir: Path) -> Any | None:
    """The recording of a finished run, or None when the run is still flying."""
    from groundstation.web.recording import Recording
    from swarm.runs import recorded, rundir
    from swarm.runs.trajectory import TruthFileError
    from swarm.scenario.model import load

    ends_path = run_dir / "endpoints.json"
    if ends_path.exists():
        ends, scn = _read_run_dir(run_dir)
        if not recorded.is_finished(run_dir, ends):
            return None
    elif (run_dir / rundir.TRUTH_FILE).exists():
        scn = load(run_dir / rundir.SCENARIO_FILE)  # a run kept without its endpoints
    else:
        _read_run_dir(run_dir)  # says what is missing
        return None
    shown = _ReadingShown(run_dir)
    try:
        with _collector_paused():
            run = recorded.load(run_dir, scn, shown)
        face = Recording(run)
    except (TruthFileError, ValueError) as exc:
        shown.line.done()
        raise UsageError(f"{run_dir}: cannot play it back: {exc}") from None
    shown.done(float(run.time_s[-1] - run.time_s[0]), run.n)
    return face


def _serve_web(args: argparse.Namespace, run_dir: Path | None) -> int:
    import signal
    import threading

    from groundstation.web.server import WebServer

    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port {args.port}: must be 0..65535")
    face = _recorded_face(run_dir) if run_dir is not None else None
    station = None
    if face is None:
        from groundstation.web.live import LiveFace

        station = build_station(args, run_dir)
        title = f"swarm gcs {run_dir or ''}".rstrip()
        face = LiveFace(station, title=title, signed=station.command_link.codec.signed,
                        supervision_file=None if run_dir is None else run_dir / "events.json")
    server = WebServer(face)
    try:
        try:
            host, port = server.start(args.bind, args.port)
        except OSError as exc:
            raise UsageError(f"--bind {args.bind} --port {args.port}: cannot listen "
                             f"({exc.strerror or exc})") from None
        # SIGTERM stops the page as Ctrl-C does: the server and the links close in order.
        signal.signal(signal.SIGTERM, signal.default_int_handler)
        stop = threading.Event()
        try:
            if not _is_loopback(args.bind):
                print(f"swarm gcs: warning: listening on {args.bind}, not only on this "
                      "machine: anyone who reaches this port can change the swarm's gains",
                      file=sys.stderr, flush=True)
            kind = "live swarm" if station is not None else "recording"
            print(f"swarm gcs: {kind} at http://{host}:{port}/ (Ctrl-C to stop)", flush=True)
            if station is not None:
                face.server = server
                face.run(stop)
            else:
                while not stop.wait(3600):
                    pass
        except KeyboardInterrupt:
            print("swarm gcs: stopped", file=sys.stderr)
        return 0
    finally:
        server.stop()
        if station is not None:
            station.close()


def run(args: argparse.Namespace) -> int:
    run_dir, words = _split(args)
    if args.timeout is not None and args.timeout <= 0:
        raise UsageError(f"--timeout {args.timeout}: must be positive")
    if (args.action or "ui") == "ui" and args.web:
        return _serve_web(args, run_dir)
    if (args.action or "ui") != "ui" and getattr(args, "web", False):
        raise UsageError(f"gcs {args.action}: --web is for the interactive ground station")
    station = build_station(args, run_dir)
    try:
        if (args.action or "ui") == "ui":
            from groundstation.app import TerminalApp

            if args.refresh <= 0:
                raise UsageError(f"--refresh {args.refresh}: must be positive")
            title = f"swarm gcs {run_dir or ''}".rstrip()
            if station.command_link.codec.signed:
                title += " (signed)"
            return TerminalApp(station, refresh_s=args.refresh, title=title,
                               out=sys.stdout, inp=sys.stdin).run()
        return _one_shot(args, station, words)
    finally:
        station.close()
