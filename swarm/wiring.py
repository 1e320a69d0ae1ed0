"""From a scenario to each process's settings: the one place ports and paths are derived.

``swarm run`` and the by-hand commands (``swarm sim``, ``swarm obc``, ``swarm link``) all call
these functions, so a process started by hand on another host gets exactly what the launcher
would have given it.
"""

from __future__ import annotations

import dataclasses
import random
from dataclasses import dataclass
from pathlib import Path

from link import capacity
from link.capacity import RadioPlan
from link.config import LinkConfig
from obc.autopilot import AUTOPILOT_PARAMS, autopilot_params
from obc.config import ObcConfig
from obc.process import ObcEndpoints
from sim.config import SimConfig
from swarm.errors import UsageError
from swarm.scenario import Scenario


@dataclass(frozen=True)
class RunLayout:
    """Where a run's files go."""

    root: Path

    @property
    def radio_dir(self) -> Path:
        return self.root / "radio"

    def radio_path(self, node: int) -> Path:
        return self.radio_dir / f"radio-{node}"

    def journal(self, uav: int, restart: int = 0) -> Path:
        suffix = "" if restart == 0 else f".r{restart}"
        return self.root / "journal" / f"uav-{uav}{suffix}.journal"

    def params(self, uav: int) -> Path:
        return self.root / "params" / f"uav-{uav}.json"

    def log(self, name: str) -> Path:
        return self.root / "logs" / f"{name}.log"

    @property
    def link_stats(self) -> Path:
        return self.root / "link-stats.json"

    @property
    def link_config(self) -> Path:
        return self.root / "link.yaml"

    def make(self) -> None:
        for d in ("journal", "params", "logs", "radio"):
            (self.root / d).mkdir(parents=True, exist_ok=True)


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
        link_feed=f"{scn.ports.host}:{scn.ports.link_feed}" if radio else None,
        link_nodes=scn.n + 1 if radio else 0,
        run_dir=None if run_dir is None else str(run_dir), tlog=tlog,
        sensors=dict(scn.sensors), airframe=a.airframe,
        wind={"steady_ned_mps": list(scn.wind.steady_ned_mps),
              "turbulence": scn.wind.turbulence},
    )


def with_designed_autopilot(scn: Scenario) -> Scenario:
    """A 6-DOF scenario whose `autopilot:` section holds every gain (designed where missing),
    so that the OBC processes read them instead of each trimming the airframe."""
    if scn.model != "sixdof":
        return scn
    return dataclasses.replace(scn, autopilot=autopilot_defaults(scn) | scn.autopilot)


def autopilot_defaults(scn: Scenario) -> dict[str, float]:
    """Autopilot gains designed from the trim model of the scenario's airframe and cruise."""
    from sim.airframe import load_airframe
    from sim.atmosphere import isa_density
    from swarm.closed_loop import design_autopilot

    a = scn.agents
    af = load_airframe(a.airframe)
    _, _, gains = design_autopilot(af, a.speed_mps, isa_density(scn.sim.home[2] + a.altitude_m))
    return {spec.name: spec.default for spec in autopilot_params(gains)}


def param_defaults(scn: Scenario, uav: int) -> dict[str, float]:
    """The scenario's values of the OBC parameters for UAV `uav` (1-based)."""
    a = scn.agents
    c = scn.control
    extra: dict[str, float] = {}
    if scn.model == "sixdof":
        complete = {spec.name for spec in AUTOPILOT_PARAMS} <= set(scn.autopilot)
        extra = scn.autopilot if complete else autopilot_defaults(scn) | scn.autopilot
    return extra | {
        "PUR_RHO": a.rho[uav - 1],
        "PUR_K": a.k,
        "PUR_OMEGA_MAX": a.omega_max_radps or 0.0,
        "PUR_RATE_HZ": c.pursuit_rate_hz,
        "PUR_NEAR_M": a.range_schedule_near_m or 0.0,
        "PUR_TGT_TMO": c.target_timeout_s,
        "PUR_NBR_TMO": c.neighbour_timeout_s,
        "RAD_BCAST_HZ": c.broadcast_rate_hz,
    }


def obc_config(scn: Scenario, uav: int, *, lockstep: bool) -> ObcConfig:
    s = scn.sim
    return ObcConfig(
        sysid=uav, n_uavs=scn.n, model=scn.model,
        home_lat_deg=s.home[0], home_lon_deg=s.home[1], home_alt_m=s.home[2],
        cruise_speed_mps=scn.agents.speed_mps, cruise_alt_m=scn.agents.altitude_m,
        lockstep=lockstep, radio_firmware=scn.link.firmware, radio_api_mode=scn.link.api_mode,
        param_defaults=param_defaults(scn, uav),
        signing=scn.signing.key_file is not None,
        clock_drift_ppm=clock_drift_ppm(scn, uav),
    )


def clock_drift_ppm(scn: Scenario, uav: int) -> float:
    """UAV `uav`'s clock error: a draw within +-link.clock_drift_ppm, seeded by the scenario."""
    tol = scn.link.clock_drift_ppm
    if not tol:
        return 0.0
    return random.Random(f"{scn.seed}:clock:{uav}").uniform(-tol, tol)


def obc_endpoints(scn: Scenario, uav: int, *, radio: str | None,
                  sim_host: str | None = None) -> ObcEndpoints:
    p = scn.ports
    return ObcEndpoints(
        sim=(sim_host or p.host, p.sim),
        hil_bind=(p.host, p.obc_hil_base + uav),
        gcs_bind=(p.host, p.obc_gcs_base + uav),
        gcs_out=[p.gcs_out] if p.gcs_out else [],
        radio=radio, radio_baud=scn.link.baud,
    )


def radio_plan(scn: Scenario) -> RadioPlan:
    """The scenario's broadcast schedule and whether its radio channel carries it."""
    from obc.paramdefs import PURSUIT_PARAMS

    tel_hz = next(p.default for p in PURSUIT_PARAMS if p.name == "TEL_RADIO_HZ")
    return capacity.plan(scn.n, scn.link, broadcast_rate_hz=scn.control.broadcast_rate_hz,
                         frame_rate_hz=scn.sim.imu_rate_hz, telemetry_rate_hz=tel_hz)


def link_config(scn: Scenario) -> LinkConfig:
    return dataclasses.replace(scn.link, feed_host=scn.ports.host, feed_port=scn.ports.link_feed)
