"""Scenario files: YAML read into typed, validated, frozen objects.

A scenario is checked completely before anything runs. Every problem raises
:class:`swarm.scenario.schema.ConfigError` naming the file, the field path, the bad value and
what is allowed; the CLI prints it on one line and exits with status 2.

Conventions: positions are local east/north metres around the target's frame origin, headings in
scenario files are compass headings in degrees (clockwise from north, as MAVLink and every
ground station show them), times are seconds of simulated time.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from link.config import LinkConfig
from obc.config import ObcConfig
from obc.laws import registry
from obc.paramdefs import OBC_PARAMS, param_specs
from sim.airframe import available_airframes
from sim.config import SimConfig, WindSettings, whole_steps
from sim.sensor_config import SensorConfig
from swarm.scenario.altitude_section import (
    DEFAULT_ALTITUDE_M,
    MAX_ALTITUDE_M,
    altitude_to_yaml,
    parse_altitude,
)
from swarm.scenario.law_section import parse_params
from swarm.scenario.link_section import parse_link_section
from swarm.scenario.ports import PortError, Ports, layout
from swarm.scenario.schema import (
    ConfigError,
    Section,
    check_elements,
    check_float_list,
    load_yaml,
)
from wire import address, hil
from wire.geo import DEFAULT_HOME, GeoOrigin
from wire.settings import (
    Declared,
    Rule,
    Setting,
    about,
    about_like,
    declared,
    like,
    setting,
)

# the scenario's word for the step of the rates sampled on the sensor frames (sim.config's rule)
_IMU_PERIOD = "the IMU period 1/sim.imu_rate_hz"


def _of_imu_period(name: str) -> Rule:
    """The rule of a rate of the ``sim:`` section sampled on the IMU's frames."""
    return Rule(name, "its period is a whole number of IMU periods (1 / `sim.imu_rate_hz`)",
                lambda v: whole_steps(v[name], 1.0 / v["imu_rate_hz"], _IMU_PERIOD))


def _broken_k(v: Mapping[str, Any]) -> tuple[object, str] | None:
    """The paper's Note 1: with a turn-rate bound, k * 2 pi <= omega_max."""
    k, omega_max = v["k"], v["omega_max_radps"]
    if omega_max is None or k <= omega_max / (2.0 * math.pi):
        return None
    return k, (f"a gain in (0, {omega_max / (2.0 * math.pi):.6g}] 1/s = "
               f"(0, omega_max / (2 pi)] with omega_max = {omega_max:g} rad/s")


@dataclass(frozen=True)
class Start:
    """The elements of one explicit start in ``agents.initial``: ``[east_m, north_m,
    heading_deg]`` (their declarations; the starts are kept as plain triples)."""

    east_m: float = field(metadata=about("east of the origin", unit="m"))
    north_m: float = field(metadata=about("north of the origin", unit="m"))
    heading_deg: float = field(metadata=about("compass heading", unit="deg", lo=-360.0,
                                              hi=360.0))


@dataclass(frozen=True)
class RandomStarts:
    """Uniform starts in a square centred on the target, uniform random headings
    (``agents.initial: {random: {seed: S, half_width: W}}``)."""

    seed: int = field(metadata=about("the starts' own seed", lo=0))
    half_width_m: float = field(metadata=about("half the side of the square", unit="m", lo=0.0,
                                               lo_open=True, key="half_width"))


# The OBC parameters a scenario key becomes (obc_param_sources): the paper's law's and the
# radio's, whose ranges and meanings are the scenario keys' too.
_OBC_SPECS = {spec.name: spec for spec in (*registry.load(registry.DEFAULT).params, *OBC_PARAMS)}


def _param(name: str, *, key: str | None = None, zero_is_null: bool = False) -> Any:
    """The declaration of a scenario key that becomes the OBC's parameter `name`: unit, range,
    meaning and default are the parameter's, so the scenario refuses what the OBC would.
    `zero_is_null`: the parameter's 0 means "off", which the scenario writes as null."""
    spec = _OBC_SPECS[name]
    default = None if zero_is_null else spec.default
    return setting(default, spec.doc, unit=spec.unit, lo=spec.lo, hi=spec.hi,
                   lo_open=zero_is_null, key=key, param=name,
                   default_doc="null (off)" if zero_is_null else "")


def _required_param(name: str) -> Mapping[str, Setting]:
    """As :func:`_param`, for a key every scenario gives: the metadata of a field without a
    default (``field(metadata=...)``, so that type checkers see no default either)."""
    spec = _OBC_SPECS[name]
    return about(spec.doc, unit=spec.unit, lo=spec.lo, hi=spec.hi, param=name)


@dataclass(frozen=True)
class Agents:
    """The scenario's ``agents:`` section. The meanings, units and ranges of its keys are
    declared here (:mod:`wire.settings`); :func:`_agents` reads them by these declarations."""

    RULES: ClassVar[tuple[Rule, ...]] = (
        Rule("k", "at most `agents.omega_max` / (2 pi) when `omega_max` is given (the paper's "
             "Note 1: the law's turn rate stays within the bound)", _broken_k),
    )

    speed_mps: float = field(metadata=about_like(SimConfig, "speed_mps", key="speed"))
    k: float = field(metadata=_required_param("PUR_K"))  # <= omega_max / (2 pi) if given
    rho: tuple[float, ...] = field(metadata=_required_param("PUR_RHO"))  # one per agent: n
    initial: tuple[tuple[float, float, float], ...] | RandomStarts = field(metadata=about(
        "one [east_m, north_m, heading_deg] per agent, or {random: {seed: S, half_width: W}}: "
        "uniform in a square around the target, uniform headings", elements=Start))
    sees_target: tuple[bool, ...] = field(metadata=about(
        "`all`, or a list of the agent numbers (1-based) that see the target",
        file_default="all"))
    altitude_m: tuple[float, ...] = field(metadata=about(  # swarm.scenario.altitude_section
        "above home: one for all, one per agent or layers {base: B, step: S} (agent i at "
        "B + (i - 1) S)", unit="m", lo=0.0, hi=MAX_ALTITUDE_M, key="altitude",
        file_default=DEFAULT_ALTITUDE_M))
    omega_max_radps: float | None = _param("PUR_OMEGA_MAX", key="omega_max", zero_is_null=True)
    range_schedule_near_m: float | None = _param(  # rho_i * min(1, near / range), Sec. III
        "PUR_NEAR_M", key="range_schedule.near", zero_is_null=True)
    airframe: str = setting(  # choices: the files sim/airframes/NAME.yaml
        "zagi", "sixdof: the 6-DOF airframe, zagi (15 m/s flying wing) or aerosonde (25 m/s)",
        choices_from=lambda: tuple(available_airframes()))

    @property
    def n(self) -> int:
        return len(self.rho)


@dataclass(frozen=True)
class SimSettings:
    """The ``sim:`` section: the sim process's settings (:class:`sim.config.SimConfig`, which
    declares them; the wiring copies them there), and the home point. Every rate's period is
    also a whole number of ``step`` (and of the IMU period, for the GPS, vision and record
    rates): :func:`_sim` checks that."""

    RULES: ClassVar[tuple[Rule, ...]] = (
        Rule("imu_rate_hz", "its period is a whole number of `sim.step`s (one sensor frame "
             "per so many physics steps)",
             lambda v: whole_steps(v["imu_rate_hz"], v["step_s"], "sim.step")),
        *(_of_imu_period(name) for name in ("record_rate_hz", "gps_rate_hz", "vision_rate_hz")),
    )

    step_s: float = like(SimConfig, "step_s", key="step")
    record_rate_hz: float = like(SimConfig, "truth_rate_hz")
    vision_range_m: float | None = like(SimConfig, "vision_range_m", key="vision_range")
    vision_ranging: bool = like(SimConfig, "vision_ranging")
    imu_rate_hz: float = like(SimConfig, "imu_rate_hz")
    gps_rate_hz: float = like(SimConfig, "gps_rate_hz")
    vision_rate_hz: float = like(SimConfig, "vision_rate_hz")
    lockstep_timeout_s: float = like(SimConfig, "lockstep_timeout_s", key="lockstep_timeout")
    home: tuple[float, float, float] = setting(  # its elements' bounds: the home point's
        (DEFAULT_HOME.lat_deg, DEFAULT_HOME.lon_deg, DEFAULT_HOME.alt_m),
        "lat, lon (deg), altitude MSL (m) of the local origin", elements=GeoOrigin)


@dataclass(frozen=True)
class ControlSettings:
    """The ``control:`` section; the rates and time-outs are OBC parameters (see
    :func:`obc_param_sources`), and their declarations are those parameters'."""

    pursuit_rate_hz: float = _param("PUR_RATE_HZ")
    broadcast_rate_hz: float = _param("RAD_BCAST_HZ")
    neighbour_timeout_s: float = _param("PUR_NBR_TMO", key="neighbour_timeout")
    target_timeout_s: float = _param("PUR_TGT_TMO", key="target_timeout")
    law: str = like(ObcConfig, "law")  # every OBC flies it
    # OBC parameters set by the scenario (swarm.scenario.law_section): name -> one value per UAV
    params: dict[str, tuple[float, ...]] = field(default_factory=dict, metadata=about(
        "OBC parameters of the law, radio or autopilot (docs/parameters.md): NAME: value for "
        "every UAV, or NAME: [one value per UAV]", default_doc="{}"))


@dataclass(frozen=True)
class Signing:
    """MAVLink 2 signing of ground-station traffic (parameter writes and commands)."""

    key_file: str | None = setting(  # never copied into any log
        None, "a file with 64 hex digits or a passphrase: MAVLink 2 signing",
        default_doc="null (no signing)")
    link_id: int = setting(1, "the signature's link id", lo=0, hi=255)


@dataclass(frozen=True)
class Supervision:
    """The ``supervision:`` section: what the launcher does about an OBC that stops."""

    restart: bool = setting(True, "restart an OBC (or the radio network) that exits or hangs")
    max_restarts: int = setting(3, "restarts per UAV", lo=0, hi=100)
    hang_timeout_s: float = setting(
        5.0, "wall time an absent OBC may stay silent before a restart", unit="s", lo=0.5,
        hi=600.0, key="hang_timeout")


_STEADY = next(d.setting for d in declared(WindSettings) if d.name == "steady_ned_mps")


def _broken_from(v: Mapping[str, Any]) -> tuple[object, str] | None:
    """A direction given (not None) without a speed."""
    if v["from_deg"] is None or v["speed_mps"] is not None:
        return None
    return v["from_deg"], "a direction together with wind.speed"


def _broken_speed(v: Mapping[str, Any]) -> tuple[object, str] | None:
    """A speed given with steady's north or east: two horizontal winds."""
    if v["speed_mps"] is None or not any(v["steady_ned_mps"][:2]):
        return None
    return v["speed_mps"], "wind.speed and wind.from, or wind.steady's north and east, not both"


@dataclass(frozen=True)
class HorizontalWind:
    """The ``wind:`` keys read beside :class:`sim.config.WindSettings`: the horizontal wind as
    a speed and a direction, so that a sweep can search the speed at which a formation breaks.
    They are not kept: :func:`_wind` turns them into ``steady``'s north and east. Its rules
    see ``steady_ned_mps`` too, and a ``from_deg`` of None when ``from`` is not given."""

    RULES: ClassVar[tuple[Rule, ...]] = (
        Rule("from", "only with `wind.speed`", _broken_from),
        Rule("speed", "not with a north or east `wind.steady`", _broken_speed),
    )

    speed_mps: float | None = setting(  # steady's bound and unit: the same air mass
        None, "the horizontal wind's speed, instead of `steady`'s north and east",
        unit=_STEADY.unit, lo=0.0, hi=_STEADY.hi, key="speed", default_doc="null")
    from_deg: float = setting(
        0.0, "the compass direction the wind blows from (0: from the north), with `speed`",
        unit="deg", lo=-360.0, hi=360.0, key="from")


@dataclass(frozen=True)
class Scenario:
    """A scenario file, read. Its top-level keys are declared here, each section's keys on the
    section's class (:mod:`wire.settings`)."""

    RULES: ClassVar[tuple[Rule, ...]] = (  # a rule between sections
        Rule("control.pursuit_rate_hz", "its period is a whole number of IMU periods "
             "(1 / `sim.imu_rate_hz`)",
             lambda v: whole_steps(v["control"].pursuit_rate_hz, 1.0 / v["sim"].imu_rate_hz,
                                   _IMU_PERIOD)),
    )

    name: str = field(metadata=about("the scenario's name (run directories and reports show it)"))
    duration_s: float = field(metadata=about("simulated time", unit="s", lo=0.0, lo_open=True,
                                             key="duration"))
    agents: Agents
    model: str = setting("unicycle", "the vehicle model: unicycle, or sixdof (6-DOF airframes "
                         "flown by the PID autopilot)", choices=hil.MODELS)
    seed: int = like(SimConfig, "seed")
    target_en_m: tuple[float, float] = setting((0.0, 0.0), "the target, local east/north",
                                               unit="m", key="target")
    sim: SimSettings = field(default_factory=SimSettings)
    control: ControlSettings = field(default_factory=ControlSettings)
    link: LinkConfig = field(default_factory=LinkConfig)
    ports: Ports = field(default_factory=Ports)
    supervision: Supervision = field(default_factory=Supervision)
    signing: Signing = field(default_factory=Signing)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    wind: WindSettings = field(default_factory=WindSettings)
    autopilot: dict[str, float] = field(default_factory=dict)  # 6-DOF gains (param name: value)
    # spread over hosts (swarm run --scheduler): Dask worker name: the UAVs pinned to it
    placement: dict[str, tuple[int, ...]] = field(default_factory=dict)
    source: str = "<memory>"

    def require_system_ids(self) -> None:
        """The rig gives UAV i MAVLink system id i: one MAVLink network holds 249 UAVs."""
        if self.n > hil.MAX_UAVS:
            raise ConfigError(self.source, "agents.rho", f"{self.n} agents",
                              f"at most {hil.MAX_UAVS} agents in the rig (UAV i is MAVLink "
                              f"system id i; {hil.SIM_SYSID} is the flight-dynamics process and "
                              "ids are one byte); `swarm simulate` takes any number")

    @property
    def n(self) -> int:
        return self.agents.n

    def initial_states(self) -> np.ndarray:
        """(n, 3): east_m, north_m, compass heading in rad, resolved from explicit or random."""
        init = self.agents.initial
        if isinstance(init, RandomStarts):
            rng = np.random.default_rng(init.seed)
            xy = rng.uniform(-init.half_width_m, init.half_width_m, size=(self.n, 2))
            hdg = rng.uniform(0.0, 2.0 * math.pi, size=self.n)
            xy += np.asarray(self.target_en_m)
            return np.column_stack([xy, hdg])
        arr = np.asarray(init, dtype=float)
        arr[:, 2] = np.radians(arr[:, 2]) % (2.0 * math.pi)
        return arr

    def to_dict(self) -> dict[str, object]:
        """The scenario as resolved (defaults filled in), in the file's own vocabulary."""
        a = self.agents
        init = self.agents.initial
        initial: object = (
            {"random": {"seed": init.seed, "half_width": init.half_width_m}}
            if isinstance(init, RandomStarts) else [list(s) for s in init]
        )
        sees = [i + 1 for i, s in enumerate(a.sees_target) if s]
        return {
            "name": self.name,
            "model": self.model,
            "duration": self.duration_s,
            "seed": self.seed,
            "target": list(self.target_en_m),
            "agents": {
                "speed": a.speed_mps, "k": a.k, "rho": list(a.rho), "initial": initial,
                "sees_target": "all" if all(a.sees_target) else sees,
                "omega_max": a.omega_max_radps,
                "range_schedule": (None if a.range_schedule_near_m is None
                                   else {"near": a.range_schedule_near_m}),
                "altitude": altitude_to_yaml(a.altitude_m),
                "airframe": a.airframe,
            },
            "sim": {"step": self.sim.step_s, "record_rate_hz": self.sim.record_rate_hz,
                    "imu_rate_hz": self.sim.imu_rate_hz, "gps_rate_hz": self.sim.gps_rate_hz,
                    "vision_rate_hz": self.sim.vision_rate_hz,
                    "vision_range": self.sim.vision_range_m,
                    "vision_ranging": self.sim.vision_ranging,
                    "lockstep_timeout": self.sim.lockstep_timeout_s,
                    "home": list(self.sim.home)},
            "control": {"pursuit_rate_hz": self.control.pursuit_rate_hz,
                        "broadcast_rate_hz": self.control.broadcast_rate_hz,
                        "neighbour_timeout": self.control.neighbour_timeout_s,
                        "target_timeout": self.control.target_timeout_s,
                        "law": self.control.law,
                        "params": {name: list(v) for name, v in self.control.params.items()}},
            "link": link_to_dict(self.link),
            "ports": {"host": self.ports.host, "sim": self.ports.sim,
                      "obc_hil_base": self.ports.obc_hil_base,
                      "obc_gcs_base": self.ports.obc_gcs_base,
                      "link_feed": self.ports.link_feed,
                      "gcs_out": (None if self.ports.gcs_out is None
                                  else f"{self.ports.gcs_out[0]}:{self.ports.gcs_out[1]}")},
            "supervision": {"restart": self.supervision.restart,
                            "max_restarts": self.supervision.max_restarts,
                            "hang_timeout": self.supervision.hang_timeout_s},
            "signing": {"key_file": self.signing.key_file, "link_id": self.signing.link_id},
            "sensors": _sensors_to_dict(self.sensors),
            "wind": {"steady": list(self.wind.steady_ned_mps),
                     "turbulence": self.wind.turbulence},
            "autopilot": dict(self.autopilot),
            "placement": {name: list(uavs) for name, uavs in self.placement.items()},
        }


# -- reading --------------------------------------------------------------------------------

def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    p = Path(path)
    source = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(source, "(file)", source, "an existing scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(source, "(file)", source, f"a readable UTF-8 file ({exc})") from None
    return loads(text, source)


def loads(text: str, source: str = "<string>") -> Scenario:
    return from_mapping(load_yaml(text, source), source)


def from_mapping(data: object, source: str = "<memory>") -> Scenario:
    top = Section(data, source)
    top_level = {d.name: d for d in declared(Scenario)}
    name, model, duration, seed, target = (
        top.take_declared(top_level[key])
        for key in ("name", "model", "duration_s", "seed", "target_en_m"))
    agents = _agents(top.take_section("agents", required=True))
    sim = _sim(top.take_section("sim"))
    control_sec = top.take_section("control")
    control = _control(control_sec, sim, top)
    link = parse_link_section(top.take_raw("link", None), source, "link", nodes=agents.n + 1)
    ports = _ports(top.take_section("ports"), agents.n)
    supervision = _supervision(top.take_section("supervision"))
    signing = _signing(top.take_section("signing"), source)
    sensors = _sensors(top.take_section("sensors"))
    wind = _wind(top.take_section("wind"))
    autopilot = _autopilot(top.take_section("autopilot"))
    placement = _placement(top.take_section("placement"), agents.n)
    specs = param_specs(model, law=control.law)
    control = dataclasses.replace(control, params=parse_params(
        control_sec.take_raw("params", None), source, control_sec.where("params"),
        specs, agents.n))
    control_sec.finish()
    top.finish()
    return Scenario(name, duration, agents, model, seed, target, sim, control, link, ports,
                    supervision, signing, sensors, wind, autopilot, placement, source)


def obc_param_sources(scn: Scenario, uav: int) -> dict[str, tuple[str, float]]:
    """The OBC parameters that scenario keys (not ``control.params``) set for UAV `uav`
    (1-based): name -> (the key, its value). Each such key declares its parameter
    (``param`` of its :mod:`wire.settings` declaration, whose range is the parameter's); the
    paper's law reads agents and control, every law the broadcast rate."""
    paper_law = scn.control.law == registry.DEFAULT
    every_law = {spec.name for spec in OBC_PARAMS}
    out: dict[str, tuple[str, float]] = {}
    for section, values in (("agents", scn.agents), ("control", scn.control)):
        for decl in declared(type(values)):
            name = decl.setting.param
            if not name or not (paper_law or name in every_law):
                continue
            value = getattr(values, decl.name)
            key = f"{section}.{decl.key}"
            if isinstance(value, tuple):  # one per agent
                key, value = f"{key}[{uav - 1}]", value[uav - 1]
            out[name] = (key, 0.0 if value is None else value)  # null: the parameter's "off"
    return out


def _agents(sec: Section) -> Agents:
    decl = {d.name: d for d in declared(Agents)}
    speed = sec.take_declared(decl["speed_mps"])
    omega_max = sec.take_declared(decl["omega_max_radps"])
    k_value = sec.take_declared(decl["k"])
    sec.check_rules(Agents, {"k": k_value, "omega_max_radps": omega_max})  # before the rest
    rho = sec.take_declared(decl["rho"], min_length=2)
    n = len(rho)
    initial = sec.take_with(decl["initial"].key, _MISSING_INITIAL,
                            lambda v, where: _initial(v, where, n, sec.source, decl["initial"]))
    sees = sec.take_with(decl["sees_target"].key, decl["sees_target"].default,
                         lambda v, where: _sees(v, where, n, sec.source))
    near = None
    section, _, near_key = decl["range_schedule_near_m"].key.partition(".")
    schedule_raw = sec.take_raw(section, None)
    if schedule_raw is not None:
        schedule = Section(schedule_raw, sec.source, sec.where(section))
        near_decl = dataclasses.replace(decl["range_schedule_near_m"], key=near_key,
                                        default=dataclasses.MISSING)
        near = schedule.take_declared(near_decl)
        schedule.finish()
    altitude = sec.take_with(decl["altitude_m"].key, decl["altitude_m"].default,
                             lambda v, where: parse_altitude(v, sec.source, where, n,
                                                             decl["altitude_m"]))
    airframe = sec.take_declared(decl["airframe"])
    sec.finish()
    return Agents(speed, k_value, rho, initial, sees, altitude, omega_max, near,
                  airframe)


_MISSING_INITIAL = object()


def _initial(value: object, where: str, n: int, source: str, decl: Declared
             ) -> tuple[tuple[float, float, float], ...] | RandomStarts:
    if value is _MISSING_INITIAL:
        raise ConfigError(source, where, "(missing)",
                          "a list of [east_m, north_m, heading_deg] per agent, or "
                          "{random: {seed: S, half_width: W}}")
    if isinstance(value, dict):
        sec = Section(value, source, where)
        rnd = sec.take_section("random", required=True)
        sec.finish()
        values = {d.name: rnd.take_declared(d) for d in declared(RandomStarts)}
        rnd.finish()
        return RandomStarts(**values)
    if not isinstance(value, list):
        raise ConfigError(source, where, value,
                          "a list of [east_m, north_m, heading_deg] per agent, or "
                          "{random: {seed: S, half_width: W}}")
    if len(value) != n:
        raise ConfigError(source, where, f"{len(value)} initial states",
                          f"exactly {n} initial states, one per agent (rho has {n} entries)")
    states = []
    for i, row in enumerate(value):
        e, nn, h = check_float_list(row, source, f"{where}[{i}]", length=len(decl.elements))
        check_elements((e, nn, h), decl, source, f"{where}[{i}]")
        states.append((e, nn, h))
    return tuple(states)


def _sees(value: object, where: str, n: int, source: str) -> tuple[bool, ...]:
    if value == "all":
        return (True,) * n
    allowed = f"'all' or a list of distinct agent numbers in 1..{n}, at least one"
    if not isinstance(value, list) or not value:
        raise ConfigError(source, where, value, allowed)
    seen: set[int] = set()
    for i, v in enumerate(value):
        if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= n or v in seen:
            raise ConfigError(source, f"{where}[{i}]", v, allowed)
        seen.add(v)
    return tuple(i + 1 in seen for i in range(n))


def _sim(sec: Section) -> SimSettings:
    values = {d.name: sec.take_declared(d) for d in declared(SimSettings)}
    sec.finish()
    sec.check_rules(SimSettings, values)
    return SimSettings(**values)


def _control(sec: Section, sim: SimSettings, top: Section) -> ControlSettings:
    values = {d.name: sec.take_declared(d) for d in declared(ControlSettings)
              if d.name not in ("law", "params")}
    control = ControlSettings(**values)  # its law: read below; its params: with the agents
    top.check_rules(Scenario, {"sim": sim, "control": control})  # before the law loads
    (law,) = (sec.take_declared(d) for d in declared(ControlSettings) if d.name == "law")
    return dataclasses.replace(control, law=law)  # params: once the agents are known


def _ports(sec: Section, n: int) -> Ports:
    """The ports given (a port not given is None: the layout places it, for `n` UAVs)."""
    given: dict[str, object] = {}
    for decl in declared(Ports):
        if decl.name == "host":
            given[decl.name] = sec.take_declared(decl)
        elif decl.name == "gcs_out":
            raw = sec.take_raw(decl.key, None)
            given[decl.name] = None if raw is None else _host_port(raw, sec.source,
                                                                   sec.where(decl.key))
        else:  # a base's UAV ports base + 1..n must fit too
            top = (decl.setting.hi - n if decl.name.endswith("_base") and decl.setting.hi
                   else None)
            given[decl.name] = sec.take_declared(decl, hi=top, default=None)
    sec.finish()
    host = given.pop("host")
    try:
        return layout(n, host, **given)  # type: ignore[arg-type]  # each read by its type
    except PortError as exc:
        raise sec.error(exc.field, exc.value, exc.allowed) from None


def _host_port(value: object, source: str, where: str) -> tuple[str, int]:
    try:
        return address.parse_host_port(value)
    except address.AddressError:
        raise ConfigError(source, where, value, address.ALLOWED) from None


def _placement(sec: Section, n: int) -> dict[str, tuple[int, ...]]:
    """``placement: {WORKER: [UAV, ...]}``: each worker's name (checked against the cluster
    when the run starts), the numbers of its UAVs in 1..n, no UAV on two workers."""
    allowed = f"a list of UAV numbers in 1..{n}, at least one, each UAV pinned to one worker"
    pins: dict[str, tuple[int, ...]] = {}
    taken: set[int] = set()
    for key in sec.remaining():
        name = str(key)  # a worker named 1 in YAML is the worker ``--name 1``
        value = sec.take_raw(key)  # type: ignore[arg-type]  # a YAML key as written (1, not '1')
        where = sec.where(name)
        if not isinstance(value, list) or not value:
            raise ConfigError(sec.source, where, value, allowed)
        for i, uav in enumerate(value):
            if not isinstance(uav, int) or isinstance(uav, bool) or not 1 <= uav <= n \
                    or uav in taken:
                raise ConfigError(sec.source, f"{where}[{i}]", uav, allowed)
            taken.add(uav)
        pins[name] = tuple(value)
    sec.finish()
    return pins


def _supervision(sec: Section) -> Supervision:
    values = {d.name: sec.take_declared(d) for d in declared(Supervision)}
    sec.finish()
    return Supervision(**values)


def _signing(sec: Section, source: str) -> Signing:
    key_file, link_id = (sec.take_declared(d) for d in declared(Signing))
    sec.finish()
    if key_file is not None:
        path = Path(key_file)
        if not path.is_absolute() and source not in ("<memory>", "<string>"):
            path = Path(source).resolve().parent / path
        from obc.signing import SigningKeyError, load_key

        try:
            load_key(path)
        except SigningKeyError as exc:
            raise sec.error("key_file", key_file,
                            f"a readable file holding the signing secret ({exc})") from None
        key_file = str(path)
    return Signing(key_file, link_id)


def _sensors(sec: Section) -> SensorConfig:
    """The `sensors:` section: `ideal` and, per sensor model, any of its declared fields."""
    defaults = SensorConfig()
    values: dict[str, object] = {d.name: sec.take_declared(d) for d in declared(SensorConfig)}
    for part in dataclasses.fields(SensorConfig):
        if part.name not in values:  # a sensor model, declared on its own class
            sub = sec.take_section(part.name)
            cls = type(getattr(defaults, part.name))
            values[part.name] = cls(**{d.name: sub.take_declared(d) for d in declared(cls)})
            sub.finish()
    sec.finish()
    return SensorConfig(**values)  # type: ignore[arg-type]  # each value read by its type


def _sensors_to_dict(cfg: SensorConfig) -> dict[str, object]:
    """The `sensors:` section of `cfg`: `ideal` and the sub-models' fields that are not their
    defaults (so that a run's scenario.yaml says what the scenario changed)."""
    import dataclasses

    out: dict[str, object] = {"ideal": cfg.ideal}
    defaults = SensorConfig()
    for f in dataclasses.fields(cfg):
        part = getattr(cfg, f.name)
        if not dataclasses.is_dataclass(part):
            continue
        default = getattr(defaults, f.name)
        changed = {g.name: getattr(part, g.name) for g in dataclasses.fields(part)
                   if getattr(part, g.name) != getattr(default, g.name)}
        if changed:
            out[f.name] = changed
    return out


def _autopilot(sec: Section) -> dict[str, float]:
    """The `autopilot:` section: values of the OBC's autopilot parameters (6-DOF).

    Missing ones are designed from the airframe's trim model when the run starts.
    """
    from obc.autopilot import AUTOPILOT_PARAMS

    out = {}
    for spec in AUTOPILOT_PARAMS:
        if sec.has(spec.name):
            out[spec.name] = sec.take_float(spec.name, lo=spec.lo, hi=spec.hi, unit=spec.unit)
    sec.finish()
    return out


def _wind(sec: Section) -> WindSettings:
    steady_decl, turbulence_decl = declared(WindSettings)
    speed_decl, from_decl = declared(HorizontalWind)
    steady = list(sec.take_declared(steady_decl))
    speed = sec.take_declared(speed_decl)
    given_from = sec.has(from_decl.key)
    from_deg = sec.take_declared(from_decl)
    sec.check_rules(HorizontalWind, {"steady_ned_mps": steady, "speed_mps": speed,
                                     "from_deg": from_deg if given_from else None})
    if speed is not None:
        towards = math.radians(from_deg + 180.0)  # the air moves away from where it blows from
        steady = [round(speed * math.cos(towards), 12), round(speed * math.sin(towards), 12),
                  steady[2]]
    turbulence = sec.take_declared(turbulence_decl)
    sec.finish()
    return WindSettings((steady[0], steady[1], steady[2]), turbulence)


def link_to_dict(cfg: LinkConfig) -> dict[str, object]:
    """A LinkConfig in the `link:` section's own vocabulary (it reads back to the same)."""
    import dataclasses

    out: dict[str, object] = {}
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if f.name == "positions_m":
            out["positions"] = {node: list(pos) for node, pos in value}
        else:
            out[f.name] = value
    return out
