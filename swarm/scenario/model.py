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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from link.config import LinkConfig
from obc.laws import registry
from obc.paramdefs import param_specs
from obc.params import ParamSpec
from sim.config import WindSettings
from sim.sensor_config import SensorConfig
from swarm.scenario.altitude_section import DEFAULT_ALTITUDE_M, altitude_to_yaml, parse_altitude
from swarm.scenario.law_section import parse_law, parse_params
from swarm.scenario.link_section import parse_link_section
from swarm.scenario.ports import PortError, Ports, layout
from swarm.scenario.schema import ConfigError, Section, check_float_list, load_yaml
from wire import address, hil
from wire.geo import DEFAULT_HOME


@dataclass(frozen=True)
class RandomStarts:
    """Uniform starts in a square centred on the target, uniform random headings."""

    seed: int
    half_width_m: float


@dataclass(frozen=True)
class Agents:
    speed_mps: float
    k: float  # 1/s, controller gain of omega = k * phi
    rho: tuple[float, ...]  # pursuit gains, one per agent
    initial: tuple[tuple[float, float, float], ...] | RandomStarts  # (east_m, north_m, hdg_deg)
    sees_target: tuple[bool, ...]
    altitude_m: tuple[float, ...]  # m above home, one per agent (swarm.scenario.altitude_section)
    omega_max_radps: float | None = None
    range_schedule_near_m: float | None = None  # rho schedule by range (paper Sec. III)
    airframe: str = "zagi"  # the 6-DOF airframe (sim/airframes/NAME.yaml)

    @property
    def n(self) -> int:
        return len(self.rho)


@dataclass(frozen=True)
class SimSettings:
    step_s: float = 0.002  # RK4 step of the flight dynamics
    record_rate_hz: float = 5.0  # ground-truth samples written to truth.csv
    vision_range_m: float | None = None  # the target sensor's range; None = unlimited
    vision_ranging: bool = False  # the target sensor also measures range
    imu_rate_hz: float = 50.0  # HIL_SENSOR frames (the lockstep frame rate)
    gps_rate_hz: float = 5.0  # HIL_GPS
    vision_rate_hz: float = 1.0  # LANDING_TARGET (the target bearing)
    lockstep_timeout_s: float = 2.0  # wall time an OBC may take to answer a lockstep frame
    home: tuple[float, float, float] = (DEFAULT_HOME.lat_deg, DEFAULT_HOME.lon_deg,
                                        DEFAULT_HOME.alt_m)  # lat, lon deg, alt m MSL


@dataclass(frozen=True)
class ControlSettings:
    pursuit_rate_hz: float = 1.0  # the pursuit law's update rate (the paper's 1 Hz)
    broadcast_rate_hz: float = 2.0  # each UAV's own-state broadcast on the radio
    neighbour_timeout_s: float = 5.0  # a neighbour silent longer is not used
    target_timeout_s: float = 2.5  # a target sighting older is "cannot see the target"
    law: str = "cyclic-pursuit"  # obc.laws.registry: a built-in, an entry point, module:Class
    # OBC parameters set by the scenario (swarm.scenario.law_section): name -> one value per UAV
    params: dict[str, tuple[float, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class Signing:
    """MAVLink 2 signing of ground-station traffic (parameter writes and commands)."""

    key_file: str | None = None  # a file holding the secret (never copied into any log)
    link_id: int = 1


@dataclass(frozen=True)
class Supervision:
    restart: bool = True  # restart an OBC that exits or hangs
    max_restarts: int = 3  # per UAV
    hang_timeout_s: float = 5.0  # wall time an absent OBC may stay silent before a restart


@dataclass(frozen=True)
class Scenario:
    name: str
    model: str
    duration_s: float
    seed: int
    target_en_m: tuple[float, float]
    agents: Agents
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
    name = top.take_str("name")
    model = top.take_str("model", "unicycle", choices=hil.MODELS)
    duration = top.take_float("duration", lo=0.0, lo_open=True, unit="s")
    seed = top.take_int("seed", 0, lo=0)
    target = top.take_float_list("target", [0.0, 0.0], length=2, unit="m")
    agents = _agents(top.take_section("agents", required=True))
    sim = _sim(top.take_section("sim"))
    control_sec = top.take_section("control")
    control = _control(control_sec, sim)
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
    scn = Scenario(name, model, duration, seed, (target[0], target[1]), agents, sim, control,
                   link, ports, supervision, signing, sensors, wind, autopilot, placement,
                   source)
    _check_obc_ranges(scn, specs)
    return scn


def obc_param_sources(scn: Scenario, uav: int) -> dict[str, tuple[str, float]]:
    """The OBC parameters that scenario keys (not ``control.params``) set for UAV `uav`
    (1-based): name -> (the key, its value). The paper's law reads agents and control; every
    law gets the broadcast rate."""
    a, c = scn.agents, scn.control
    out: dict[str, tuple[str, float]] = {}
    if c.law == registry.DEFAULT:
        out = {
            "PUR_RHO": (f"agents.rho[{uav - 1}]", a.rho[uav - 1]),
            "PUR_K": ("agents.k", a.k),
            "PUR_OMEGA_MAX": ("agents.omega_max", a.omega_max_radps or 0.0),
            "PUR_RATE_HZ": ("control.pursuit_rate_hz", c.pursuit_rate_hz),
            "PUR_NEAR_M": ("agents.range_schedule.near", a.range_schedule_near_m or 0.0),
            "PUR_TGT_TMO": ("control.target_timeout", c.target_timeout_s),
            "PUR_NBR_TMO": ("control.neighbour_timeout", c.neighbour_timeout_s),
        }
    out["RAD_BCAST_HZ"] = ("control.broadcast_rate_hz", c.broadcast_rate_hz)
    return out


def _check_obc_ranges(scn: Scenario, law_specs: list[ParamSpec]) -> None:
    """A value the OBC's parameter table would refuse is refused here, by its scenario key,
    rather than by an OBC that fails to start."""
    specs = {spec.name: spec for spec in law_specs}
    for uav in range(1, scn.n + 1):
        for name, (key, value) in obc_param_sources(scn, uav).items():
            spec = specs.get(name)
            if spec is not None and not spec.lo <= value <= spec.hi:
                unit = f" {spec.unit}" if spec.unit else ""
                raise ConfigError(scn.source, key, value,
                                  f"a value in [{spec.lo:g}, {spec.hi:g}]{unit} (the OBC's "
                                  f"{name}: {spec.doc})")


def _agents(sec: Section) -> Agents:
    speed = sec.take_float("speed", lo=0.0, hi=100.0, lo_open=True, unit="m/s")
    omega_max = sec.take_float("omega_max", None, lo=0.0, lo_open=True, unit="rad/s")
    k_hi = None if omega_max is None else omega_max / (2.0 * math.pi)
    if k_hi is not None and sec.has("k"):
        # The bound of the paper's Note 1 gets its own message: it is the one users hit.
        k_value = sec.take_float("k", lo=0.0, lo_open=True, unit="1/s")
        if k_value > k_hi:
            raise sec.error("k", k_value,
                            f"a gain in (0, {k_hi:.6g}] 1/s = (0, omega_max / (2 pi)] "
                            f"with omega_max = {omega_max:g} rad/s")
    else:
        k_value = sec.take_float("k", lo=0.0, lo_open=True, unit="1/s")
    rho = sec.take_float_list("rho", min_length=2, lo=0.0, hi=1.0, lo_open=True)
    n = len(rho)
    initial = sec.take_with("initial", _MISSING_INITIAL,
                            lambda v, where: _initial(v, where, n, sec.source))
    sees = sec.take_with("sees_target", "all", lambda v, where: _sees(v, where, n, sec.source))
    near = None
    schedule_raw = sec.take_raw("range_schedule", None)
    if schedule_raw is not None:
        schedule = Section(schedule_raw, sec.source, sec.where("range_schedule"))
        near = schedule.take_float("near", lo=0.0, lo_open=True, unit="m")
        schedule.finish()
    altitude = sec.take_with("altitude", DEFAULT_ALTITUDE_M,
                             lambda v, where: parse_altitude(v, sec.source, where, n))
    from sim.airframe import available_airframes

    airframe = sec.take_str("airframe", Agents.airframe, choices=tuple(available_airframes()))
    sec.finish()
    return Agents(speed, k_value, tuple(rho), initial, sees, altitude, omega_max, near,
                  airframe)


_MISSING_INITIAL = object()


def _initial(value: object, where: str, n: int, source: str
             ) -> tuple[tuple[float, float, float], ...] | RandomStarts:
    if value is _MISSING_INITIAL:
        raise ConfigError(source, where, "(missing)",
                          "a list of [east_m, north_m, heading_deg] per agent, or "
                          "{random: {seed: S, half_width: W}}")
    if isinstance(value, dict):
        sec = Section(value, source, where)
        rnd = sec.take_section("random", required=True)
        sec.finish()
        seed = rnd.take_int("seed", lo=0)
        half = rnd.take_float("half_width", lo=0.0, lo_open=True, unit="m")
        rnd.finish()
        return RandomStarts(seed, half)
    if not isinstance(value, list):
        raise ConfigError(source, where, value,
                          "a list of [east_m, north_m, heading_deg] per agent, or "
                          "{random: {seed: S, half_width: W}}")
    if len(value) != n:
        raise ConfigError(source, where, f"{len(value)} initial states",
                          f"exactly {n} initial states, one per agent (rho has {n} entries)")
    states = []
    for i, row in enumerate(value):
        e, nn, h = check_float_list(row, source, f"{where}[{i}]", length=3)
        if not -360.0 <= h <= 360.0:
            raise ConfigError(source, f"{where}[{i}][2]", h, "a heading in [-360, 360] deg")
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
    d = SimSettings()
    step = sec.take_float("step", d.step_s, lo=1e-4, hi=0.1, unit="s")
    imu = sec.take_float("imu_rate_hz", d.imu_rate_hz, lo=1.0, hi=1000.0, unit="Hz")
    _check_divides(sec, "imu_rate_hz", imu, step, "sim.step")
    frame = 1.0 / imu
    record = sec.take_float("record_rate_hz", d.record_rate_hz, lo=0.0, hi=imu, lo_open=True,
                            unit="Hz")
    _check_divides(sec, "record_rate_hz", record, frame, "the IMU period 1/sim.imu_rate_hz")
    gps = sec.take_float("gps_rate_hz", d.gps_rate_hz, lo=0.1, hi=imu, unit="Hz")
    _check_divides(sec, "gps_rate_hz", gps, frame, "the IMU period 1/sim.imu_rate_hz")
    vision = sec.take_float("vision_rate_hz", d.vision_rate_hz, lo=0.1, hi=imu, unit="Hz")
    _check_divides(sec, "vision_rate_hz", vision, frame, "the IMU period 1/sim.imu_rate_hz")
    vision_range = sec.take_float("vision_range", d.vision_range_m, lo=0.0, lo_open=True,
                                  unit="m")
    ranging = sec.take_bool("vision_ranging", d.vision_ranging)
    timeout = sec.take_float("lockstep_timeout", d.lockstep_timeout_s, lo=0.01, hi=60.0,
                             unit="s")
    home = sec.take_float_list("home", list(d.home), length=3)
    if not -89.0 <= home[0] <= 89.0:
        raise sec.error("home", home, "[lat_deg in [-89, 89], lon_deg, alt_m]")
    if not -180.0 <= home[1] <= 180.0:
        raise sec.error("home", home, "[lat_deg, lon_deg in [-180, 180], alt_m]")
    sec.finish()
    return SimSettings(step, record, vision_range, ranging, imu, gps, vision, timeout,
                       (home[0], home[1], home[2]))


def _control(sec: Section, sim: SimSettings) -> ControlSettings:
    d = ControlSettings()
    rate = sec.take_float("pursuit_rate_hz", d.pursuit_rate_hz, lo=0.0, hi=sim.imu_rate_hz,
                          lo_open=True, unit="Hz")
    _check_divides(sec, "pursuit_rate_hz", rate, 1.0 / sim.imu_rate_hz,
                   "the IMU period 1/sim.imu_rate_hz")
    bcast = sec.take_float("broadcast_rate_hz", d.broadcast_rate_hz, lo=0.1, hi=20.0, unit="Hz")
    nbr = sec.take_float("neighbour_timeout", d.neighbour_timeout_s, lo=0.1, hi=60.0, unit="s")
    tgt = sec.take_float("target_timeout", d.target_timeout_s, lo=0.1, hi=60.0, unit="s")
    law = parse_law(sec)
    return ControlSettings(rate, bcast, nbr, tgt, law)  # params: once the agents are known


def _port(sec: Section, key: str, default: int | None) -> int | None:
    return sec.take_int(key, default, lo=1, hi=65535)


def _ports(sec: Section, n: int) -> Ports:
    host = sec.take_str("host", hil.DEFAULT_HOST)
    sim = _port(sec, "sim", None)
    hil_base = sec.take_int("obc_hil_base", None, lo=1, hi=65535 - n)
    gcs_base = sec.take_int("obc_gcs_base", None, lo=1, hi=65535 - n)
    feed = _port(sec, "link_feed", None)
    gcs_out_raw = sec.take_raw("gcs_out", None)
    gcs_out = None
    if gcs_out_raw is not None:
        gcs_out = _host_port(gcs_out_raw, sec.source, sec.where("gcs_out"))
    sec.finish()
    try:
        return layout(n, host, sim=sim, link_feed=feed, obc_hil_base=hil_base,
                      obc_gcs_base=gcs_base, gcs_out=gcs_out)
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
        value = sec.take_raw(key)  # type: ignore[arg-type]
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
    d = Supervision()
    restart = sec.take_bool("restart", d.restart)
    max_restarts = sec.take_int("max_restarts", d.max_restarts, lo=0, hi=100)
    hang = sec.take_float("hang_timeout", d.hang_timeout_s, lo=0.5, hi=600.0, unit="s")
    sec.finish()
    return Supervision(restart, max_restarts, hang)


def _signing(sec: Section, source: str) -> Signing:
    d = Signing()
    key_file = sec.take_str("key_file", d.key_file)
    link_id = sec.take_int("link_id", d.link_id, lo=0, hi=255)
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
    """The `sensors:` section: `ideal` and, per model, any field of sim.sensor_config's."""
    import dataclasses

    from sim import sensor_config as models

    ideal = sec.take_bool("ideal", False)
    parts: dict[str, object] = {}
    for name, cls in (("imu", models.ImuConfig), ("mag", models.MagConfig),
                      ("baro", models.BaroConfig), ("pitot", models.PitotConfig),
                      ("gps", models.GpsConfig)):
        sub = sec.take_section(name)
        values = {}
        for f in dataclasses.fields(cls):
            if sub.has(f.name):
                lo = None if f.name in ("declination_deg", "inclination_deg") else 0.0
                values[f.name] = sub.take_float(f.name, lo=lo)
        sub.finish()
        parts[name] = cls(**values)
    sec.finish()
    return SensorConfig(**parts, ideal=ideal)  # type: ignore[arg-type]


def _sensors_to_dict(cfg: SensorConfig) -> dict[str, object]:
    """The `sensors:` section of `cfg`: `ideal` and the sub-models' fields that are not their
    defaults (so that a run's scenario.yaml says what the scenario changed)."""
    import dataclasses

    out: dict[str, object] = {"ideal": cfg.ideal}
    for f in dataclasses.fields(cfg):
        part = getattr(cfg, f.name)
        if not dataclasses.is_dataclass(part):
            continue
        default = type(part)()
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
    from sim.wind import DRYDEN_LEVELS

    d = WindSettings()
    steady = sec.take_float_list("steady", list(d.steady_ned_mps), length=3, lo=-50.0, hi=50.0,
                                 unit="m/s (north, east, down)")
    # `speed` and `from` (the compass direction it blows from): the horizontal wind as two
    # numbers, so that a sweep can search the speed at which a formation breaks.
    speed = sec.take_float("speed", None, lo=0.0, hi=50.0, unit="m/s")
    from_deg = sec.take_float("from", 0.0 if speed is not None else None, lo=-360.0, hi=360.0,
                              unit="deg, compass: where the wind blows from")
    if from_deg is not None and speed is None:
        raise sec.error("from", from_deg, "a direction together with wind.speed")
    if speed is not None:
        if any(steady[:2]):
            raise sec.error("speed", speed, "wind.speed and wind.from, or wind.steady's north "
                            "and east, not both")
        towards = math.radians(from_deg + 180.0)  # the air moves away from where it blows from
        steady = [round(speed * math.cos(towards), 12), round(speed * math.sin(towards), 12),
                  steady[2]]
    turbulence = sec.take_str("turbulence", d.turbulence, choices=tuple(DRYDEN_LEVELS))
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


def _check_divides(sec: Section, key: str, rate_hz: float, step_s: float, step_name: str) -> None:
    """A rate's period must be a whole number of physics steps."""
    steps = 1.0 / (rate_hz * step_s)
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps) or round(steps) < 1:
        raise sec.error(key, rate_hz,
                        f"a rate whose period is a whole multiple of {step_name} = {step_s:g} s")
