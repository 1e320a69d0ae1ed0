"""What the flight-dynamics process is told at start: ``config/sim.json`` of a run.

The launcher (or ``swarm configs``) resolves the scenario into a :class:`SimConfig` and writes
it with :mod:`wire.configfile`; ``swarm sim --config FILE`` reads it back with
:meth:`SimConfig.load`. Every field is final: ports with the offset applied, addresses as
(host, port), the sensor and wind models as their own dataclasses.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from sim.sensor_config import SensorConfig
from sim.wind import DRYDEN_LEVELS
from wire import address, configfile, hil
from wire.geo import DEFAULT_HOME, GeoOrigin
from wire.settings import Rule, about, like, setting

KIND = "sim"  # the `process` of its configuration file


@dataclass(frozen=True)
class WindSettings:
    """The scenario's `wind:` section: a steady air-mass velocity and a Dryden level."""

    steady_ned_mps: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0), "north, east, down: the air mass's velocity", unit="m/s", lo=-50.0,
        hi=50.0, key="steady")
    turbulence: str | None = setting(None, "Dryden gusts (null: none)",
                                     choices=tuple(DRYDEN_LEVELS), default_doc="null")


def whole_steps(rate_hz: float, step_s: float, step_name: str) -> tuple[object, str] | None:
    """A rate whose period is not a whole number of steps of `step_s` (at most one must fall
    in a step: the sim samples on its steps and frames), as the value and what is allowed;
    None: it is. `step_name`: the step in the words of the file (``sim.step``)."""
    steps = 1.0 / (rate_hz * step_s)
    if round(steps) < 1:
        return rate_hz, (f"a rate at most 1/{step_name} = {1.0 / step_s:g} Hz, whose period is "
                         "a whole multiple of it")
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        return rate_hz, f"a rate whose period is a whole multiple of {step_name} = {step_s:g} s"
    return None


def _of_frames(name: str) -> Rule:
    return Rule(name, "its period is a whole number of frames (1 / `imu_rate_hz`)",
                lambda v: whole_steps(v[name], 1.0 / v["imu_rate_hz"], "the frame 1/imu_rate_hz"))


def _per_uav(name: str) -> Rule:
    return Rule(name, "one entry per UAV (`n`)", lambda v: None if len(v[name]) == v["n"]
                else (v[name], f"one entry per UAV ({v['n']})"))


def _broken_hosts(v: Mapping[str, Any]) -> tuple[object, str] | None:
    if not v["obc_hosts"] or len(v["obc_hosts"]) == v["n"]:
        return None
    return list(v["obc_hosts"]), f"one host per UAV ({v['n']}), or none"


def _shape(name: str, ok: Callable[[Any], bool], shape: str) -> Rule:
    return Rule(name, shape, lambda v: None if ok(v[name]) else (v[name], shape))


@dataclass(frozen=True)
class SimConfig:
    RULES: ClassVar[tuple[Rule, ...]] = (
        Rule("obc_hosts", "one host per UAV (`n`), or none", _broken_hosts),
        *(_per_uav(name) for name in ("initial", "sees_target", "altitude_m")),
        _shape("target_en_m", lambda xy: len(xy) == 2, "[east_m, north_m]"),
        _shape("initial", lambda rows: all(len(row) == 3 for row in rows),
               "[east_m, north_m, heading_rad] per UAV"),
        Rule("imu_rate_hz", "its period is a whole number of `step_s`",
             lambda v: whole_steps(v["imu_rate_hz"], v["step_s"], "step_s")),
        *(_of_frames(name) for name in ("gps_rate_hz", "vision_rate_hz", "truth_rate_hz")),
    )

    n: int = field(metadata=about("UAVs", lo=1, hi=hil.MAX_UAVS,
                                  reason="the rig's MAVLink system ids"))
    model: str = field(metadata=about("the vehicle model", choices=hil.MODELS))
    duration_s: float = field(metadata=about("simulated time", unit="s", lo=0.0,
                                             lo_open=True))
    initial: list[list[float]]  # per UAV: east_m, north_m, compass heading rad
    # the scenario's agents.speed declares itself by reference (swarm.scenario.model.Agents)
    speed_mps: float = field(metadata=about(
        "cruise speed (the 6-DOF autopilot holds it as airspeed)", unit="m/s", lo=0.0,
        hi=100.0, lo_open=True))
    altitude_m: tuple[float, ...]  # m above home, per UAV (a file's single number: every UAV)
    target_en_m: list[float]
    sees_target: list[bool]
    # the scenario's sim: section declares these by reference (swarm.scenario.model.SimSettings)
    step_s: float = setting(0.002, "RK4 step of the flight dynamics", unit="s", lo=1e-4, hi=0.1)
    imu_rate_hz: float = setting(50.0, "HIL_SENSOR rate = the lockstep frame rate", unit="Hz",
                                 lo=1.0, hi=1000.0)
    gps_rate_hz: float = setting(5.0, "HIL_GPS rate", unit="Hz", lo=0.1, hi=1000.0)
    vision_rate_hz: float = setting(
        1.0, "LANDING_TARGET rate: the target bearing (the paper's 1 Hz sensor data)",
        unit="Hz", lo=0.1, hi=1000.0)
    truth_rate_hz: float = setting(5.0, "ground-truth samples in truth.csv", unit="Hz", lo=0.0,
                                   hi=1000.0, lo_open=True)
    vision_range_m: float | None = setting(None, "the target sensor's range", unit="m", lo=0.0,
                                           lo_open=True, default_doc="null (unlimited)")
    vision_ranging: bool = setting(False, "the target sensor also measures the range")
    home_lat_deg: float = like(GeoOrigin, "lat_deg", default=DEFAULT_HOME.lat_deg)
    home_lon_deg: float = like(GeoOrigin, "lon_deg", default=DEFAULT_HOME.lon_deg)
    home_alt_m: float = like(GeoOrigin, "alt_m", default=DEFAULT_HOME.alt_m)
    seed: int = setting(0, "noise seed (sensors, turbulence)", lo=0)  # the scenario's seed
    lockstep: bool = True
    speed_factor: float = setting(1.0, "realtime pacing: sim seconds per wall second", lo=0.0,
                                  lo_open=True)
    lockstep_timeout_s: float = setting(
        2.0, "wall time an OBC may take to answer a lockstep frame", unit="s", lo=0.01, hi=60.0)
    first_frame_timeout_s: float = setting(
        20.0, "wall time the OBCs may take to answer the first frame (they may still be "
        "starting)", unit="s", lo=0.0, lo_open=True)
    host: str = hil.DEFAULT_HOST
    # the scenario's ports.sim and ports.obc_hil_base declare themselves by reference
    sim_port: int = setting(hil.DEFAULT_SIM_PORT, "the sim's UDP port", lo=1,
                            hi=address.MAX_PORT)
    obc_host: str = hil.DEFAULT_HOST
    obc_hil_base: int = setting(hil.DEFAULT_OBC_HIL_BASE, "UAV i listens for the sim on "
                                "base + i (base <= 65535 - N)", lo=1, hi=address.MAX_PORT)
    # per UAV, where its OBC runs (a swarm spread over hosts); empty: every OBC at obc_host
    obc_hosts: tuple[str, ...] = ()
    link_feed: tuple[str, int] | None = setting(
        None, "the radio network's feed; None: no radio", elements=address.Address)
    link_nodes: int = setting(0, "radios in the network (UAVs first, then the ground "
                              "station); 0: no radio", lo=0)
    run_dir: str | None = None  # truth.csv (and live tlogs) go here
    tlog: bool = False  # live tlogs of the sim <-> OBC traffic (swarm tlog writes them later)
    status_rate_hz: float = setting(2.0, "status lines on stdout per second of wall time",
                                    unit="Hz", lo=0.0, lo_open=True)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    airframe: str | None = None
    wind: WindSettings = field(default_factory=WindSettings)

    @property
    def frame_period_us(self) -> int:
        return int(round(1e6 / self.imu_rate_hz))

    @property
    def steps_per_frame(self) -> int:
        return int(round(1.0 / (self.imu_rate_hz * self.step_s)))

    def obc_address(self, uav: int) -> tuple[str, int]:
        """Where UAV `uav` (1-based) receives its sensor frames."""
        host = self.obc_hosts[uav - 1] if self.obc_hosts else self.obc_host
        return host, self.obc_hil_base + uav

    def frames_per(self, rate_hz: float) -> int:
        return max(1, int(round(self.imu_rate_hz / rate_hz)))

    @classmethod
    def from_dict(cls, data: Any, source: str = "<sim config>", where: str = "") -> SimConfig:
        """The configuration in `data` (JSON values); ConfigFileError naming the bad field.

        A file written when every UAV flew at one altitude says it as one number: it still
        reads, as that altitude for each UAV.
        """
        # the fields' declarations and RULES, checked by decode
        return configfile.decode(cls, _altitude_per_uav(data), source, where)

    @classmethod
    def load(cls, path: str | Path) -> SimConfig:
        """Read a sim configuration file (ConfigFileError naming file, field and value)."""
        return configfile.read(path, KIND, cls)


def _altitude_per_uav(data: Any) -> Any:
    """`data` with a single-number ``altitude_m`` repeated for each of its ``n`` UAVs."""
    if not isinstance(data, dict):
        return data
    alt, n = data.get("altitude_m"), data.get("n")
    if not isinstance(alt, int | float) or isinstance(alt, bool):
        return data
    # A bad n keeps one entry, so that the check of n names n, not the altitudes.
    count = n if isinstance(n, int) and 1 <= n <= hil.MAX_UAVS else 1
    return {**data, "altitude_m": [alt] * count}
