"""The conformance checks every control law must pass (``swarm law check NAME``).

Each check takes a loaded law and either passes, saying what it verified, or fails with the
reason (the first offence found). They run the law in this process, on inputs drawn from a
seeded generator, so two runs of the checks see the same inputs:

``params``         parameters well declared: names of 1..16 characters ``[A-Z0-9_]`` (MAVProxy
                   upper-cases the names it sets), unique, not one of the OBC's
                   (:data:`obc.paramdefs.OBC_PARAMS`) or the autopilot's
                   (:data:`obc.autopilot.AUTOPILOT_PARAMS`), finite ranges that hold the
                   default, whole numbers for integer ones, a meaning for each.
``rate``           the rate parameter is in Hz, above 0 and at most the sensor frame rate the
                   OBC runs the law on (:data:`FRAME_RATE_HZ`); a broadcast rate of its own is
                   within ``RAD_BCAST_HZ``'s range.
``outputs``        every answer has a mode of :data:`wire.modes.CUSTOM_MODE`, a payload of at
                   most :data:`wire.lawpayload.MAX_VALUES` numbers, telemetry names of at most
                   10 characters (NAMED_VALUE_FLOAT); the optional hooks answer in kind.
``deterministic``  a chain of updates gives the same outputs again on the same instance and on
                   a fresh one, an update repeated with an old state gives its old answer, and
                   no state a call returned is changed by a later call.
``no-clock-io``    the updates call no clock, file, socket, process or global random generator
                   (:data:`FORBIDDEN`, patched to raise and record, also where the law's
                   modules imported them by name).
``degraded``       sane with nothing heard, no neighbour, no target, data older than any timeout
                   (:data:`STALE_S`) and standing still: finite outputs, and stale data answered
                   as no data.
``bounded``        finite commands, ``|course rate| <=`` :data:`COURSE_RATE_LIMIT_RADPS` over
                   :data:`GRID_STATES` random states of a swarm around the target.
``replay``         a short flight of three UAVs on a tiny integrator (Euler, radio-delayed
                   payloads), flown twice with fresh instances, gives the same outputs bit for
                   bit.

The law's parameters are at their defaults throughout, or at the values given (``swarm law
check NAME --param NAME=VALUE``: a neighbour table, say).
"""

from __future__ import annotations

import builtins
import contextlib
import dataclasses
import io
import math
import os
import random
import re
import socket
import subprocess
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from obc.autopilot import AUTOPILOT_PARAMS
from obc.laws.base import (
    Law,
    LawContext,
    LawInputs,
    LawOutput,
    Neighbour,
    OwnState,
    Prediction,
    TargetInfo,
)
from obc.paramdefs import OBC_PARAMS
from obc.params import PARAM_ID_MAX_LEN, ParamSpec, ParamTable
from swarm.scenario.model import SimSettings
from wire import lawpayload
from wire.modes import CUSTOM_MODE

COURSE_RATE_LIMIT_RADPS = 2.0  # 72 deg of bank at 15 m/s: no fixed wing here turns harder
FRAME_RATE_HZ = SimSettings().imu_rate_hz  # a scenario's HIL_SENSOR frames, the law's clock
STALE_S = 3600.0  # older than any timeout a law declares
TELEMETRY_NAME_MAX = 10  # NAMED_VALUE_FLOAT name is char[10]
GRID_STATES = 300
SEED = 25
MIN_RANGE_M, MAX_RANGE_M = 20.0, 1000.0  # from the target: inside 20 m no airframe here turns
SPEED_RANGE_MPS = (8.0, 30.0)
REPLAY_UAVS, REPLAY_S, REPLAY_SPEED_MPS = 3, 60.0, 15.0
_NAME = re.compile(rf"[A-Z0-9_]{{1,{PARAM_ID_MAX_LEN}}}")
FORBIDDEN: dict[Any, tuple[str, ...]] = {
    time: ("time", "time_ns", "monotonic", "monotonic_ns", "perf_counter", "perf_counter_ns",
           "process_time", "sleep"),
    builtins: ("open",),
    io: ("open",),
    os: ("open", "urandom", "system"),
    socket: ("socket", "create_connection"),
    subprocess: ("Popen", "run"),
    random: ("random", "uniform", "gauss", "randint", "randrange", "choice", "getrandbits",
             "seed"),
}


@dataclass(frozen=True)
class Result:
    check: str
    passed: bool
    detail: str  # what was verified, or why it failed


class Failed(Exception):
    """A check's verdict against the law; the message is the reason."""


def run(law: Law, values: Mapping[str, float] | None = None) -> list[Result]:
    """Every check of :data:`CHECKS` on `law`, in order, at its parameters' defaults or
    `values` (:func:`table`), read as the OBC passes them (:meth:`ParamTable.live`); a law that
    raises fails that check."""
    params = table(law, values).live()
    results = []
    for name, check in CHECKS:
        try:
            results.append(Result(name, True, check(law, params)))
        except Failed as exc:
            results.append(Result(name, False, str(exc)))
        except Exception as exc:  # noqa: BLE001 - the law's own bug is the verdict
            results.append(Result(name, False, f"raised {type(exc).__name__}: {exc}"))
    return results


# -- declarations ----------------------------------------------------------------------------

def check_params(law: Law, params: Mapping[str, float]) -> str:
    specs = list(law.params)
    if not specs:
        raise Failed("declares no parameters (it needs at least its rate parameter)")
    reserved = {s.name: "the OBC's" for s in OBC_PARAMS} | \
        {s.name: "the autopilot's" for s in AUTOPILOT_PARAMS}
    seen: set[str] = set()
    for s in specs:
        if not isinstance(s, ParamSpec):
            raise Failed(f"{s!r} is not an obc.params.ParamSpec")
        if not _NAME.fullmatch(s.name):
            raise Failed(f"{s.name!r}: a name is 1..{PARAM_ID_MAX_LEN} of A-Z, 0-9, _ (MAVProxy "
                         "upper-cases the names it sets)")
        if s.name in seen:
            raise Failed(f"{s.name} is declared twice")
        seen.add(s.name)
        if s.name in reserved:
            raise Failed(f"{s.name} is one of {reserved[s.name]} parameters")
        if not (math.isfinite(s.lo) and math.isfinite(s.hi) and s.lo <= s.default <= s.hi):
            raise Failed(f"{s.name}: default {s.default:g} outside [{s.lo:g}, {s.hi:g}]")
        if s.integer and any(v != round(v) for v in (s.lo, s.default, s.hi)):
            raise Failed(f"{s.name} is integer but its range or default is not")
        if not isinstance(s.unit, str) or not s.doc.strip():
            raise Failed(f"{s.name}: needs a unit (a string, '' if none) and a meaning")
    return (f"{len(specs)} parameters, names A-Z0-9_ of 1..{PARAM_ID_MAX_LEN}, unique, none of the "
            "OBC's or the autopilot's; defaults in range")


def check_rate(law: Law, params: Mapping[str, float]) -> str:
    spec = next((s for s in law.params if s.name == law.rate_param), None)
    if spec is None:
        raise Failed(f"rate_param {law.rate_param!r} is not one of its parameters")
    if spec.unit != "Hz" or not 0.0 < spec.lo <= spec.hi <= FRAME_RATE_HZ:
        raise Failed(f"{spec.name}: [{spec.lo:g}, {spec.hi:g}] {spec.unit or '-'}; an update "
                     f"rate is in Hz, above 0, at most the OBC's {FRAME_RATE_HZ:g} Hz sensor "
                     "frames")
    bcast = next(s for s in OBC_PARAMS if s.name == "RAD_BCAST_HZ")
    rate = law.broadcast_rate_hz(params)
    if rate is not None and not bcast.lo <= rate <= bcast.hi:
        raise Failed(f"broadcasts at {rate!r} Hz; the radio carries {bcast.lo:g}..{bcast.hi:g}"
                     f" Hz ({bcast.name}'s range)")
    says = f"{rate:g} Hz" if rate is not None else bcast.name
    return f"{spec.name} in [{spec.lo:g}, {spec.hi:g}] Hz (frames at {FRAME_RATE_HZ:g} Hz); " \
           f"broadcasts at {says}"


def check_outputs(law: Law, params: Mapping[str, float]) -> str:
    answers = [out for _, out in _grid(law, params)] + \
        [out for _, out, _ in _degraded_cases(law, params)]
    for out in answers:
        _check_output(out)
    _check_telemetry(law.idle_telemetry(params), "idle_telemetry")
    for n in (1, 3):
        heard = law.listens_to(LawContext(1, n), params)
        if heard is not None and not all(isinstance(i, int) for i in heard):
            raise Failed(f"listens_to gave {heard!r}: None or a set of sysids")
        predicted = law.predicted(n, params)
        if predicted is not None and not (isinstance(predicted, Prediction)
                                          and math.isfinite(predicted.radius_m)
                                          and predicted.radius_m > 0.0):
            raise Failed(f"predicted gave {predicted!r}: None or a Prediction, radius > 0")
    used = sorted({out.mode for out in answers})
    return f"{len(answers)} answers: modes {', '.join(used)}; payloads and telemetry well formed"


def _check_output(out: LawOutput) -> None:
    if not isinstance(out, LawOutput):
        raise Failed(f"update returned {out!r}, not a LawOutput")
    if out.mode not in CUSTOM_MODE:
        raise Failed(f"mode {out.mode!r} is not one of {', '.join(CUSTOM_MODE)}")
    if out.payload is not None and len(out.payload) > lawpayload.MAX_VALUES:
        raise Failed(f"payload of {len(out.payload)} values (at most {lawpayload.MAX_VALUES})")
    _check_telemetry(out.telemetry, "telemetry")


def _check_telemetry(pairs: tuple[tuple[str, float], ...], what: str) -> None:
    for name, _ in pairs:
        if not (isinstance(name, str) and name.isascii() and 0 < len(name) <= TELEMETRY_NAME_MAX):
            raise Failed(f"{what} name {name!r}: 1..{TELEMETRY_NAME_MAX} ASCII characters")


# -- purity ----------------------------------------------------------------------------------

def check_deterministic(law: Law, params: Mapping[str, float]) -> str:
    chain = _chain_inputs()
    first = _fly_chain(law, params, chain)
    again = _fly_chain(law, params, chain)
    fresh = _fly_chain(type(law)(), params, chain)
    for k in range(len(chain)):
        if _canon(first[k][0]) != _canon(again[k][0]):
            raise Failed(f"update {k} of the same inputs answered differently the second time: "
                         f"{first[k][0]} then {again[k][0]}")
        if _canon(first[k][0]) != _canon(fresh[k][0]):
            raise Failed(f"update {k} answered differently on a fresh instance: "
                         f"{first[k][0]} then {fresh[k][0]}")
    _unchanged(first)
    for k in range(1, len(chain)):
        out, _ = law.update(chain[k], params, first[k - 1][1])
        if _canon(out) != _canon(first[k][0]):
            raise Failed(f"update {k} repeated with its old state answered differently")
    _unchanged(first)
    return f"{len(chain)} chained updates: the same on repeat and on a fresh instance; " \
           "states unchanged"


def _unchanged(flown: list[tuple[LawOutput, Any, Any]]) -> None:
    for k, (_, state, frozen) in enumerate(flown):
        if _canon(state) != frozen:
            raise Failed(f"the state update {k} returned was changed by a later call")


def check_no_clock_io(law: Law, params: Mapping[str, float]) -> str:
    chain = _chain_inputs()
    # a call refused may make the law raise: what it called is the verdict
    with _forbidden(law) as calls, contextlib.suppress(Exception):
        _fly_chain(law, params, chain)
        _degraded_cases(law, params)
    if calls:
        raise Failed(f"calls {', '.join(sorted(set(calls)))} (a law is told the time: "
                     "inputs.time_s)")
    return f"{len(chain)} updates called no clock, file, socket, process or global random"


@contextlib.contextmanager
def _forbidden(law: Law) -> Iterator[list[str]]:
    calls: list[str] = []
    originals: dict[int, str] = {}  # io.open is builtins.open: the first name counts
    for mod, names in FORBIDDEN.items():
        for name in names:
            if hasattr(mod, name):
                originals.setdefault(id(getattr(mod, name)), f"{mod.__name__}.{name}")
    patched: list[tuple[Any, str, Any]] = []

    def refuse(label: str) -> Callable[..., Any]:
        def refused(*args: Any, **kwargs: Any) -> Any:
            calls.append(label)
            raise PermissionError(f"a control law may not call {label}")
        return refused

    targets = [(mod, name) for mod, names in FORBIDDEN.items() for name in names
               if hasattr(mod, name)]
    for cls in type(law).__mro__:  # names imported with `from time import monotonic`
        module = sys.modules.get(cls.__module__)
        if module is None or module in FORBIDDEN:
            continue
        targets += [(module, name) for name, value in vars(module).items()
                    if id(value) in originals and not name.startswith("__")]
    for mod, name in targets:
        original = getattr(mod, name)
        if id(original) not in originals:
            continue  # already replaced through another name
        patched.append((mod, name, original))
        setattr(mod, name, refuse(originals[id(original)]))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a warning's source line is read with open()
            yield calls
    finally:
        for mod, name, original in reversed(patched):
            setattr(mod, name, original)


# -- behaviour -------------------------------------------------------------------------------

def check_degraded(law: Law, params: Mapping[str, float]) -> str:
    cases = _degraded_cases(law, params)
    for what, out, _ in cases:
        bad = _not_finite(out)
        if bad:
            raise Failed(f"{what}: {bad} is not finite")
    by_case = {what: (out, state) for what, out, state in cases}
    for start in ("initial", "warm"):
        stale, absent = by_case[f"stale data ({start})"], by_case[f"no data ({start})"]
        if _canon(stale) != _canon(absent):
            raise Failed(f"data {STALE_S:g} s old ({start} state) answered {stale[0]}, not as "
                         f"no data: {absent[0]}")
    return f"{len(cases)} cases finite (nothing heard, no neighbour, no target, " \
           f"{STALE_S:g} s old data as none, standing still)"


def check_bounded(law: Law, params: Mapping[str, float]) -> str:
    answers = _grid(law, params)
    worst = 0.0
    for inputs, out in answers:
        bad = _not_finite(out)
        if bad:
            raise Failed(f"{bad} is not finite for {_where(inputs)}")
        if abs(out.course_rate_radps) > COURSE_RATE_LIMIT_RADPS:
            raise Failed(f"course rate {out.course_rate_radps:.3f} rad/s beyond "
                         f"{COURSE_RATE_LIMIT_RADPS:g} for {_where(inputs)}")
        worst = max(worst, abs(out.course_rate_radps))
    return f"|course rate| <= {worst:.3f} rad/s over {len(answers)} states " \
           f"(limit {COURSE_RATE_LIMIT_RADPS:g})"


def check_replay(law: Law, params: Mapping[str, float]) -> str:
    first = _fly(type(law), params)
    second = _fly(type(law), params)
    for k, (a, b) in enumerate(zip(first, second, strict=True)):
        if _canon(a) != _canon(b):
            raise Failed(f"flown twice, update {k // REPLAY_UAVS} of UAV {k % REPLAY_UAVS + 1} "
                         f"differs: {a} then {b}")
    return f"{len(first) // REPLAY_UAVS} updates of {REPLAY_UAVS} UAVs over {REPLAY_S:g} s " \
           "identical when flown again"


CHECKS: tuple[tuple[str, Callable[[Law, Mapping[str, float]], str]], ...] = (
    ("params", check_params), ("rate", check_rate), ("outputs", check_outputs),
    ("deterministic", check_deterministic), ("no-clock-io", check_no_clock_io),
    ("degraded", check_degraded), ("bounded", check_bounded), ("replay", check_replay),
)


# -- the inputs the checks feed ----------------------------------------------------------------

@dataclass(frozen=True)
class _Pose:
    east_m: float
    north_m: float
    course_rad: float
    speed_mps: float


def table(law: Law, values: Mapping[str, float] | None = None) -> ParamTable:
    """The table the OBC would pass the law (with its own parameters), at the defaults and
    then `values`; :class:`obc.params.ParamRejected` names a value the OBC would refuse."""
    try:
        params = ParamTable([*law.params, *OBC_PARAMS])
    except ValueError:  # a clash with the OBC's names (check_params says so)
        params = ParamTable(law.params)
    for name, value in (values or {}).items():
        params.set(name, value)
    return params


def _inputs(t_s: float, sysid: int, poses: list[_Pose], target_en_m: tuple[float, float],
            payloads: Sequence[tuple[float, ...] | None], age_s: float) -> LawInputs:
    """UAV `sysid`'s view: the target's bearing and position, every other UAV heard."""
    me = poses[sysid - 1]
    los = math.atan2(target_en_m[1] - me.north_m, target_en_m[0] - me.east_m)
    target = TargetInfo((los - me.course_rad) % (2.0 * math.pi), age_s,
                        math.hypot(target_en_m[0] - me.east_m, target_en_m[1] - me.north_m),
                        *target_en_m)
    heard = tuple(
        Neighbour(j, p.east_m, p.north_m, 100.0, p.speed_mps * math.cos(p.course_rad),
                  p.speed_mps * math.sin(p.course_rad), age_s, payloads[j - 1],
                  None if payloads[j - 1] is None else age_s)
        for j, p in enumerate(poses, start=1) if j != sysid)
    own = OwnState(me.east_m, me.north_m, 100.0, me.course_rad, me.speed_mps, 0.0,
                   me.course_rad, me.speed_mps)
    return LawInputs(t_s, sysid, len(poses), own, target, heard)


def _random_swarm(rng: random.Random, n: int) -> tuple[list[_Pose], tuple[float, float]]:
    target = (rng.uniform(-500.0, 500.0), rng.uniform(-500.0, 500.0))
    poses = []
    for _ in range(n):
        r, phase = rng.uniform(MIN_RANGE_M, MAX_RANGE_M), rng.uniform(-math.pi, math.pi)
        poses.append(_Pose(target[0] + r * math.cos(phase), target[1] + r * math.sin(phase),
                           rng.uniform(0.0, 2.0 * math.pi), rng.uniform(*SPEED_RANGE_MPS)))
    return poses, target


def _grid(law: Law, params: Mapping[str, float]) -> list[tuple[LawInputs, LawOutput]]:
    """Every UAV of random swarms, each hearing the payloads the others answer first."""
    rng = random.Random(SEED)
    answers: list[tuple[LawInputs, LawOutput]] = []
    while len(answers) < GRID_STATES:
        n = rng.choice((2, 3, 5))
        poses, target = _random_swarm(rng, n)
        t = rng.uniform(0.0, 1000.0)
        states = [law.initial_state(LawContext(i, n)) for i in range(1, n + 1)]
        silent: list[tuple[float, ...] | None] = [None] * n
        payloads = [law.update(_inputs(t, i, poses, target, silent, 0.1), params,
                               states[i - 1])[0].payload for i in range(1, n + 1)]
        for i in range(1, n + 1):
            inputs = _inputs(t, i, poses, target, payloads, rng.uniform(0.0, 1.0))
            answers.append((inputs, law.update(inputs, params, states[i - 1])[0]))
    return answers[:GRID_STATES]


def _chain_inputs() -> list[LawInputs]:
    """UAV 1's inputs at 40 updates of a swarm of three moving at random."""
    rng = random.Random(SEED + 1)
    poses, target = _random_swarm(rng, 3)
    chain = []
    for k in range(40):
        payloads = [tuple(rng.uniform(-math.pi, math.pi) for _ in range(2)) for _ in poses]
        chain.append(_inputs(0.1 * k, 1, poses, target, payloads, rng.uniform(0.0, 1.0)))
        poses = [dataclasses.replace(p, east_m=p.east_m + rng.uniform(-2.0, 2.0),
                                     course_rad=(p.course_rad + rng.uniform(-0.1, 0.1))
                                     % (2.0 * math.pi)) for p in poses]
    return chain


def _fly_chain(law: Law, params: Mapping[str, float], chain: list[LawInputs]
               ) -> list[tuple[LawOutput, Any, Any]]:
    """(output, state, the state's canonical form when returned) of each update."""
    state = law.initial_state(LawContext(1, chain[0].n_uavs))
    out = []
    for inputs in chain:
        answer, state = law.update(inputs, params, state)
        out.append((answer, state, _canon(state)))
    return out


def _degraded_cases(law: Law, params: Mapping[str, float]) -> list[tuple[str, LawOutput, Any]]:
    """(what, output, next state) of UAV 1 of 3 without the data a law would like."""
    rng = random.Random(SEED + 2)
    poses, target = _random_swarm(rng, 3)
    full = _inputs(10.0, 1, poses, target, [(0.5,), (1.0,), (-2.0,)], 0.2)
    initial = law.initial_state(LawContext(1, 3))
    warm = law.update(full, params, initial)[1]
    nothing = dataclasses.replace(full, target=TargetInfo(), neighbours=())
    stale = dataclasses.replace(
        full, target=dataclasses.replace(full.target, bearing_age_s=STALE_S),
        neighbours=tuple(dataclasses.replace(nb, age_s=STALE_S, payload_age_s=STALE_S)
                         for nb in full.neighbours))
    # what is left of the stale inputs once the stale parts are dropped (a position has no age)
    absent = dataclasses.replace(full, neighbours=(), target=TargetInfo(
        east_m=full.target.east_m, north_m=full.target.north_m))
    still = dataclasses.replace(full, own=dataclasses.replace(full.own, ground_speed_mps=0.0,
                                                              airspeed_mps=0.0))
    cases = {"nothing heard": nothing, "no neighbour": dataclasses.replace(full, neighbours=()),
             "no target": dataclasses.replace(full, target=TargetInfo()),
             "stale data": stale, "no data": absent, "standing still": still}
    out = []
    for start, state in (("initial", initial), ("warm", warm)):
        for what, inputs in cases.items():
            answer, after = law.update(inputs, params, state)
            out.append((f"{what} ({start})", answer, after))
    return out


def _fly(cls: type[Law], params: Mapping[str, float]) -> list[LawOutput]:
    """Three UAVs, each its own instance, flown on an Euler integrator; each hears the others'
    payloads of the previous update, one update old. Every output, update by update."""
    rng = random.Random(SEED + 3)
    poses, target = _random_swarm(rng, REPLAY_UAVS)
    poses = [dataclasses.replace(p, speed_mps=REPLAY_SPEED_MPS) for p in poses]
    dt = 1.0 / params[cls.rate_param]
    laws = [cls() for _ in poses]
    states = [law.initial_state(LawContext(i, len(poses))) for i, law in enumerate(laws, 1)]
    payloads: list[tuple[float, ...] | None] = [None] * len(poses)
    outputs: list[LawOutput] = []
    for k in range(int(REPLAY_S / dt)):
        step = []
        for i, law in enumerate(laws, start=1):
            answer, states[i - 1] = law.update(
                _inputs(k * dt, i, poses, target, payloads, dt), params, states[i - 1])
            step.append(answer)
        outputs += step
        payloads = [answer.payload for answer in step]
        poses = [_Pose(p.east_m + p.speed_mps * math.cos(p.course_rad) * dt,
                       p.north_m + p.speed_mps * math.sin(p.course_rad) * dt,
                       (p.course_rad + answer.course_rate_radps * dt) % (2.0 * math.pi),
                       p.speed_mps) for p, answer in zip(poses, step, strict=True)]
    return outputs


# -- comparing answers -------------------------------------------------------------------------

def _not_finite(out: LawOutput) -> str | None:
    """The first number of `out` that is NaN or infinite, named, or None."""
    named = [("course_rate_radps", out.course_rate_radps), ("bearing_rad", out.bearing_rad),
             ("airspeed_mps", out.airspeed_mps), ("altitude_m", out.altitude_m),
             *((f"payload[{i}]", v) for i, v in enumerate(out.payload or ())),
             *((f"telemetry {name}", v) for name, v in out.telemetry)]
    for name, value in named:
        if value is not None and not math.isfinite(value):
            return f"{name} = {value}"
    return None


def _where(inputs: LawInputs) -> str:
    own, target = inputs.own, inputs.target
    return (f"UAV {inputs.sysid} of {inputs.n_uavs} at ({own.east_m:.1f}, {own.north_m:.1f}) m, "
            f"course {math.degrees(own.course_rad):.1f} deg, {own.ground_speed_mps:.1f} m/s, "
            f"{target.range_m:.1f} m from the target")


def _canon(value: Any) -> Any:
    """A form of `value` that compares equal exactly when it is the same bit for bit."""
    if isinstance(value, float):
        return ("float", value.hex())
    if value is None or isinstance(value, bool | int | str | bytes):
        return value
    if isinstance(value, tuple | list):
        return (type(value).__name__, tuple(_canon(v) for v in value))
    if isinstance(value, dict):
        return ("dict", tuple(sorted((repr(k), _canon(v)) for k, v in value.items())))
    if isinstance(value, set | frozenset):
        return ("set", tuple(sorted(repr(_canon(v)) for v in value)))
    if dataclasses.is_dataclass(value):
        return (type(value).__name__, tuple((f.name, _canon(getattr(value, f.name)))
                                            for f in dataclasses.fields(value)))
    if hasattr(value, "tobytes") and hasattr(value, "dtype"):  # a numpy array
        return ("array", str(value.dtype), getattr(value, "shape", ()), value.tobytes())
    if hasattr(value, "__dict__"):
        return (type(value).__name__, _canon(vars(value)))
    return repr(value)
