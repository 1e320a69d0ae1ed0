"""From a scenario to each process's configuration: resolved once, here.

``swarm run`` resolves its scenario with :func:`resolve` (defaults, every port with the
``--port-offset`` applied, the 6-DOF autopilot designed from the airframe's trim) and writes
one typed file per process into the run's ``config/`` (:func:`write_configs`); ``swarm
configs`` writes the same files for processes started by hand on other hosts. The processes
load their file and nothing else: no child parses a scenario, designs an autopilot or shifts
a port, so an OBC on a companion computer needs neither the simulator nor its libraries.
"""

from __future__ import annotations

import dataclasses
import random
from dataclasses import dataclass
from pathlib import Path
from typing import TypedDict

from link import capacity
from link.capacity import RadioPlan
from link.config import KIND as LINK_KIND
from link.config import LinkConfig, NetworkConfig
from obc.autopilot import AUTOPILOT_PARAMS, autopilot_params
from obc.config import KIND as OBC_KIND
from obc.config import ObcConfig, ObcEndpoints, ObcProcessConfig
from obc.laws import registry
from sim.config import KIND as SIM_KIND
from sim.config import SimConfig
from swarm.errors import UsageError
from swarm.runlayout import RunLayout, config_files
from swarm.scenario.altitude_section import layers_middle_m
from swarm.scenario.model import Scenario, obc_param_sources
from wire import configfile


@dataclass(frozen=True)
class RunOptions:
    """How a rig is run, besides its scenario (what ``swarm run`` and ``swarm configs`` take)."""

    lockstep: bool = True
    speed_factor: float = 1.0  # realtime: sim seconds per wall second
    duration_s: float | None = None  # None: the scenario's
    port_offset: int = 0  # every UDP port moved by this
    tlog: bool = False  # the sim also writes live tlogs
    sim_host: str | None = None  # where the OBCs find the sim (None: ports.host)
    obc_host: str | None = None  # where the sim finds the OBCs (None: ports.host)
    quiet: bool = False  # swarm run: no progress line
    plots: bool = True  # swarm run: trajectory.png and radius.png (swarm report draws them later)
    scheduler: str | None = None  # swarm run: the Dask scheduler whose workers run the rig
    # Where the sim and the OBCs send their HIL datagrams instead of to one another: a relay
    # or proxy at this address listening on the same ports (the sim's, each OBC's HIL port)
    # and forwarding to where each process binds (None: straight to one another).
    hil_via: str | None = None
    # Spread over hosts: where the OBCs (and endpoints.json) open the radios' TCP connections
    # instead of the radio network's host, a relay or proxy listening on the same ports.
    radio_via: str | None = None


@dataclass(frozen=True)
class HostAddresses:
    """Where the processes of a swarm spread over hosts run: each binds its own host's
    address, and the others reach it there."""

    rig: str  # the sim's and the radio network's host
    obcs: tuple[str, ...]  # UAV 1..N

    def obc(self, uav: int) -> str:
        return self.obcs[uav - 1]


@dataclass(frozen=True)
class Resolved:
    """Every process's configuration for one run."""

    scenario: Scenario  # with the designed autopilot and the shifted ports
    sim: SimConfig
    obcs: tuple[ObcProcessConfig, ...]  # UAV 1..N
    link: NetworkConfig
    hosts: HostAddresses | None = None  # spread over hosts; None: every process on ports.host
    radio_via: str | None = None  # spread over hosts: the radios' TCP ports opened here

    def radio_url(self, node: int) -> str:
        """Where radio `node` is opened: its serial port, or ``socket://`` from another host."""
        if self.hosts is None:
            return str(Path(self.link.radio_dir) / f"radio-{node}")
        host = self.radio_via or self.hosts.rig
        return f"socket://{host}:{radio_tcp_port(self.scenario, node)}"


def resolve(scn: Scenario, opts: RunOptions, run_dir: Path | None,
            hosts: HostAddresses | None = None) -> Resolved:
    """The configuration of every process of a run of `scn` that writes into `run_dir`
    (None: no run directory; the sim then writes no truth.csv and the OBCs no journal).

    With `hosts` the processes run on several hosts: each binds its host's address, the sim
    sends to each OBC at its host, and each OBC opens its radio over TCP from the radio
    network's host (radio n on TCP port :func:`radio_tcp_port`). With ``opts.hil_via`` the
    sim sends every OBC's frames, and every OBC its answers, to that address instead (the
    binds stay); with ``opts.radio_via`` (spread over hosts only) the radios' TCP connections
    go to that address. The feed between the sim and the radio network stays on their host.
    """
    scn.require_system_ids()
    scn = with_port_offset(with_designed_autopilot(scn), opts.port_offset)
    if hosts is not None and len(hosts.obcs) != scn.n:
        raise ValueError(f"{len(hosts.obcs)} OBC hosts for {scn.n} UAVs")
    layout = None if run_dir is None else RunLayout(run_dir)
    radio_dir = Path("radio") if layout is None else layout.radio_dir
    sim = sim_config(scn, lockstep=opts.lockstep, speed_factor=opts.speed_factor,
                     duration_s=opts.duration_s, run_dir=run_dir, radio=True,
                     obc_host=opts.hil_via or opts.obc_host, tlog=opts.tlog)
    link = NetworkConfig(link_config(scn), scn.n + 1, str(radio_dir),
                         None if layout is None else str(layout.link_stats),
                         lockstep=opts.lockstep)
    if hosts is not None:
        obc_hosts = hosts.obcs if opts.hil_via is None else (opts.hil_via,) * scn.n
        sim = dataclasses.replace(sim, host=hosts.rig, obc_hosts=obc_hosts,
                                  link_feed=(hosts.rig, scn.ports.link_feed))
        link = dataclasses.replace(link, link=dataclasses.replace(
            link.link, feed_host=hosts.rig, tcp_host=hosts.rig,
            tcp_base_port=radio_tcp_port(scn, 1)))
    if opts.radio_via is not None and hosts is None:
        raise ValueError("radio_via: the radios are serial ports on one host")
    unplaced = Resolved(scn, sim, (), link, hosts, opts.radio_via)
    obcs = tuple(
        ObcProcessConfig(
            config=obc_config(scn, uav, lockstep=opts.lockstep),
            endpoints=obc_endpoints(scn, uav, radio=unplaced.radio_url(uav),
                                    sim_host=opts.hil_via or (
                                        opts.sim_host if hosts is None else hosts.rig),
                                    host=None if hosts is None else hosts.obc(uav)),
            signing_key_file=scn.signing.key_file,
            run_dir=None if run_dir is None else str(run_dir),
            lockstep_frame_us=sim.frame_period_us if opts.lockstep else None)
        for uav in range(1, scn.n + 1))
    return dataclasses.replace(unplaced, obcs=obcs)


def radio_tcp_port(scn: Scenario, node: int) -> int:
    """TCP port of radio `node` on the radio network's host when the swarm is spread over
    hosts: the number of UAV `node`'s HIL port (UDP), so ``--port-offset`` moves both."""
    return scn.ports.obc_hil_base + node


def write_configs(resolved: Resolved, directory: Path) -> dict[str, Path]:
    """Each process's file in `directory` (``sim.json``, ``obc-N.json``, ``link.json``);
    OSError when one cannot be written."""
    files = config_files(directory, len(resolved.obcs))
    configfile.write(files["sim"], SIM_KIND, resolved.sim)
    configfile.write(files["link"], LINK_KIND, resolved.link)
    for uav, obc in enumerate(resolved.obcs, start=1):
        configfile.write(files[f"obc-{uav}"], OBC_KIND, obc)
    return files


def with_port_offset(scn: Scenario, offset: int) -> Scenario:
    """The scenario with every UDP port moved by `offset` (to run two swarms side by side)."""
    if offset == 0:
        return scn
    try:
        ports = scn.ports.shifted(offset, scn.n)
    except ValueError as exc:
        raise UsageError(f"--port-offset {offset}: {exc}") from None
    return dataclasses.replace(scn, ports=ports)


def gcs_node(scn: Scenario) -> int:
    """The ground station's radio: the one after the UAVs'."""
    return scn.n + 1


def sim_config(scn: Scenario, *, lockstep: bool, speed_factor: float = 1.0,
               duration_s: float | None = None, run_dir: Path | None = None,
               radio: bool = True, obc_host: str | None = None,
               tlog: bool = False) -> SimConfig:
    a = scn.agents
    s = scn.sim
    init = scn.initial_states()
    return SimConfig(
        n=scn.n, model=scn.model,
        duration_s=scn.duration_s if duration_s is None else duration_s,
        initial=[[float(x) for x in row] for row in init],
        speed_mps=a.speed_mps, altitude_m=a.altitude_m,
        target_en_m=list(scn.target_en_m), sees_target=list(a.sees_target),
        step_s=s.step_s, imu_rate_hz=s.imu_rate_hz, gps_rate_hz=s.gps_rate_hz,
        vision_rate_hz=s.vision_rate_hz, truth_rate_hz=s.record_rate_hz,
        vision_range_m=s.vision_range_m, vision_ranging=s.vision_ranging,
        home_lat_deg=s.home[0], home_lon_deg=s.home[1], home_alt_m=s.home[2],
        seed=scn.seed, lockstep=lockstep, speed_factor=speed_factor,
        lockstep_timeout_s=s.lockstep_timeout_s,
        host=scn.ports.host, sim_port=scn.ports.sim,
        obc_host=obc_host or scn.ports.host, obc_hil_base=scn.ports.obc_hil_base,
        link_feed=(scn.ports.host, scn.ports.link_feed) if radio else None,
        link_nodes=scn.n + 1 if radio else 0,
        run_dir=None if run_dir is None else str(run_dir), tlog=tlog,
        sensors=scn.sensors, airframe=a.airframe, wind=scn.wind,
    )


def with_designed_autopilot(scn: Scenario) -> Scenario:
    """A 6-DOF scenario whose `autopilot:` section holds every gain (designed where missing),
    so that the OBC processes read them instead of each trimming the airframe."""
    if scn.model != "sixdof" or _complete_autopilot(scn):
        return scn
    return dataclasses.replace(scn, autopilot=autopilot_defaults(scn) | scn.autopilot)


def _complete_autopilot(scn: Scenario) -> bool:
    return {spec.name for spec in AUTOPILOT_PARAMS} <= set(scn.autopilot)


def autopilot_defaults(scn: Scenario) -> dict[str, float]:
    """Autopilot gains designed from the trim model of the scenario's airframe and cruise, in
    the air half-way up the altitude layers (one design for every UAV: the density differs by
    0.1 % per 10 m, far less than the gains' margins)."""
    from sim.airframe import load_airframe
    from sim.atmosphere import isa_density
    from swarm.scenario.autopilot import design_autopilot

    a = scn.agents
    af = load_airframe(a.airframe)
    rho = isa_density(scn.sim.home[2] + layers_middle_m(a.altitude_m))
    _, _, gains = design_autopilot(af, a.speed_mps, rho)
    return {spec.name: spec.default for spec in autopilot_params(gains)}


def param_defaults(scn: Scenario, uav: int) -> dict[str, float]:
    """The scenario's values of the OBC parameters for UAV `uav` (1-based)."""
    c = scn.control
    extra: dict[str, float] = {}
    if scn.model == "sixdof":
        extra = scn.autopilot if _complete_autopilot(scn) else \
            autopilot_defaults(scn) | scn.autopilot
    from_keys = {name: value for name, (_, value) in obc_param_sources(scn, uav).items()}
    given = {name: values[uav - 1] for name, values in c.params.items()}
    return extra | from_keys | given


def obc_config(scn: Scenario, uav: int, *, lockstep: bool) -> ObcConfig:
    s = scn.sim
    return ObcConfig(
        sysid=uav, n_uavs=scn.n, model=scn.model,
        home_lat_deg=s.home[0], home_lon_deg=s.home[1], home_alt_m=s.home[2],
        cruise_speed_mps=scn.agents.speed_mps, cruise_alt_m=scn.agents.altitude_m[uav - 1],
        lockstep=lockstep, radio_firmware=scn.link.firmware, radio_api_mode=scn.link.api_mode,
        param_defaults=param_defaults(scn, uav),
        signing=scn.signing.key_file is not None,
        clock_drift_ppm=clock_drift_ppm(scn, uav),
        **law_config(scn),
    )


class LawConfig(TypedDict, total=False):
    """The control law's fields of :class:`obc.config.ObcConfig`."""

    law: str
    target_east_m: float
    target_north_m: float


def law_config(scn: Scenario) -> LawConfig:
    """The control law's part of an OBC configuration: its name and, where the law needs it,
    the target's position (as DCF's circle centre is a waypoint of the flight plan)."""
    out: LawConfig = {"law": scn.control.law}
    if registry.load(scn.control.law).needs_target_position:
        out["target_east_m"], out["target_north_m"] = scn.target_en_m
    return out


def clock_drift_ppm(scn: Scenario, uav: int) -> float:
    """UAV `uav`'s clock error: a draw within +-link.clock_drift_ppm, seeded by the scenario."""
    tol = scn.link.clock_drift_ppm
    if not tol:
        return 0.0
    return random.Random(f"{scn.seed}:clock:{uav}").uniform(-tol, tol)


def obc_endpoints(scn: Scenario, uav: int, *, radio: str | None,
                  sim_host: str | None = None, host: str | None = None) -> ObcEndpoints:
    """UAV `uav`'s addresses; `host`: the address it binds (None: ``ports.host``)."""
    p = scn.ports
    own = host or p.host
    return ObcEndpoints(
        sim=(sim_host or p.host, p.sim),
        hil_bind=(own, p.obc_hil_base + uav),
        gcs_bind=(own, p.obc_gcs_base + uav),
        gcs_out=[p.gcs_out] if p.gcs_out else [],
        radio=radio, radio_baud=scn.link.baud,
    )


def radio_plan(scn: Scenario) -> RadioPlan:
    """The scenario's broadcast schedule and whether its radio channel carries it."""
    from obc.paramdefs import OBC_PARAMS

    tel_hz = next(p.default for p in OBC_PARAMS if p.name == "TEL_RADIO_HZ")
    return capacity.plan(scn.n, scn.link, broadcast_rate_hz=scn.control.broadcast_rate_hz,
                         frame_rate_hz=scn.sim.imu_rate_hz, telemetry_rate_hz=tel_hz)


def link_config(scn: Scenario) -> LinkConfig:
    return dataclasses.replace(scn.link, feed_host=scn.ports.host, feed_port=scn.ports.link_feed)
