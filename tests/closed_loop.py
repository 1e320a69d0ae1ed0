"""In-process closed loop: 6-DOF airframes, sensors, wind, per-UAV estimator and autopilot.

The same pieces the SITL processes use, composed in one process without sockets: physics at
``physics_dt_s`` (RK4, all UAVs at once), sensors and the autopilot at the IMU rate, GPS at its
own rate with its latency, Dryden gusts advanced every frame. A guidance hook supplies each UAV's
:class:`~obc.autopilot.Command` (virtual-leader bearing phi_i, course, or roll/pitch overrides),
optionally at a slower period (the paper's 1 Hz pursuit law). Returns the recorded trajectory.

Frame order (as in lockstep SITL): sensors sample the state at t, the OBC side computes the
controls, the controls are held while the physics advances to t + 1/imu_rate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from obc.autopilot import Autopilot, Command, autopilot_params
from obc.autopilot_design import DesignChoices
from obc.estimator import Estimate, Estimator, EstimatorConfig, GpsFix
from obc.paramdefs import new_table
from obc.params import ParamTable
from sim import sixdof as sd
from sim.airframe import Airframe
from sim.atmosphere import isa_density
from sim.sensors import SensorConfig, SensorSuite
from sim.wind import DRYDEN_LEVELS, DrydenGusts, Wind
from swarm.scenario.autopilot import design_autopilot
from wire.fastmav import HilSensor
from wire.geo import GeoOrigin

Guidance = Callable[[float, list[Estimate], np.ndarray], Sequence[Command]]


@dataclass(frozen=True)
class ClosedLoopConfig:
    airframe: Airframe
    n: int = 1
    airspeed_mps: float = 15.0
    altitude_m: float = 100.0  # above home
    home: GeoOrigin = field(default_factory=lambda: GeoOrigin(12.99, 80.23, 0.0))
    physics_dt_s: float = 0.002
    imu_rate_hz: float = 50.0
    gps_rate_hz: float = 5.0
    sensors: SensorConfig = field(default_factory=SensorConfig)
    use_estimator: bool = True  # False: the autopilot is fed the true state
    steady_wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    turbulence: str | None = None  # a key of sim.wind.DRYDEN_LEVELS
    seed: int = 0
    pursuit_k: float = 0.1
    design: DesignChoices | None = None

    def frame_steps(self) -> int:
        steps = 1.0 / (self.imu_rate_hz * self.physics_dt_s)
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ValueError(
                f"physics step {self.physics_dt_s} s does not divide the IMU period "
                f"{1.0 / self.imu_rate_hz} s"
            )
        return round(steps)

    def gps_frames(self) -> int:
        frames = self.imu_rate_hz / self.gps_rate_hz
        if abs(frames - round(frames)) > 1e-9 or round(frames) < 1:
            raise ValueError(
                f"GPS rate {self.gps_rate_hz} Hz does not divide the IMU rate {self.imu_rate_hz} Hz"
            )
        return round(frames)


@dataclass
class Trajectory:
    t_s: np.ndarray  # (M,)
    state: np.ndarray  # (M, N, 13)
    controls: np.ndarray  # (M, N, 4) normalised: elevator aileron rudder throttle
    obs: np.ndarray  # (M, N, NOBS) from sim.sixdof.observe
    est: np.ndarray  # (M, N, 6): phi theta chi h va chi_dot (estimated)
    phi_c: np.ndarray  # (M, N) roll command
    theta_c: np.ndarray  # (M, N) pitch command

    @property
    def altitude_m(self) -> np.ndarray:
        return -self.state[:, :, sd.X_PD]

    @property
    def airspeed_mps(self) -> np.ndarray:
        return self.obs[:, :, sd.OBS_VA]

    @property
    def euler(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return sd.euler_from_quaternion(self.state[:, :, sd.X_E0 : sd.X_E3 + 1])

    @property
    def course_rad(self) -> np.ndarray:
        return np.arctan2(self.obs[:, :, sd.OBS_VE], self.obs[:, :, sd.OBS_VN])


def _truth_estimate(t_s: float, x: np.ndarray, o: np.ndarray) -> Estimate:
    phi, theta, psi = (float(a) for a in sd.euler_from_quaternion(x[sd.X_E0 : sd.X_E3 + 1]))
    p, q, r = float(x[sd.X_P]), float(x[sd.X_Q]), float(x[sd.X_R])
    vn, ve = float(o[sd.OBS_VN]), float(o[sd.OBS_VE])
    return Estimate(
        t_s=t_s, phi=phi, theta=theta, psi=psi, p=p, q=q, r=r, va=float(o[sd.OBS_VA]),
        h=-float(x[sd.X_PD]), chi=math.atan2(ve, vn),
        chi_dot=(q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta),
        vg=math.hypot(vn, ve), pn=float(x[sd.X_PN]), pe=float(x[sd.X_PE]), gps_ok=True,
    )


class ClosedLoop:
    """N UAVs of one airframe, started in trimmed wings-level flight."""

    def __init__(
        self,
        config: ClosedLoopConfig,
        north_m: Sequence[float] | None = None,
        east_m: Sequence[float] | None = None,
        heading_rad: Sequence[float] | None = None,
        tables: Sequence[ParamTable] | None = None,
    ) -> None:
        c = config
        self.config = c
        self._steps = c.frame_steps()
        self._gps_every = c.gps_frames()
        n = c.n
        af = c.airframe
        rho = isa_density(c.home.alt_m + c.altitude_m)
        self.trim, self.tf, self.gains = design_autopilot(af, c.airspeed_mps, rho, c.design)
        self.params = sd.pack_params(af, rho, n)
        zeros = np.zeros(n)
        self.state = sd.initial_state(
            n, c.airspeed_mps, self.trim.alpha_rad,
            north_m=zeros if north_m is None else np.asarray(north_m, float),
            east_m=zeros if east_m is None else np.asarray(east_m, float),
            altitude_m=c.altitude_m,
            psi_rad=zeros if heading_rad is None else np.asarray(heading_rad, float),
        )
        self.controls = np.tile(self.trim.controls, (n, 1))
        rng = np.random.default_rng(c.seed)
        self.sensors = SensorSuite(c.sensors, n, c.home, rng)
        gusts = None
        if c.turbulence is not None:
            if c.turbulence not in DRYDEN_LEVELS:
                known = ", ".join(DRYDEN_LEVELS)
                raise ValueError(f"unknown turbulence {c.turbulence!r}; known: {known}")
            gusts = DrydenGusts(DRYDEN_LEVELS[c.turbulence], n, rng)
        self.wind = Wind(n, c.steady_wind_ned_mps, gusts)
        if tables is None:
            defaults = {s.name: s.default for s in autopilot_params(self.gains)}
            defaults["PUR_K"] = c.pursuit_k
            tables = [new_table("sixdof", defaults) for _ in range(n)]
        self.tables = list(tables)
        self.autopilots = [Autopilot(tab) for tab in self.tables]
        est_cfg = EstimatorConfig(
            home=c.home, mag_declination_rad=math.radians(c.sensors.mag.declination_deg)
        )
        self.estimators = [Estimator(est_cfg) for _ in range(n)]
        self.t_s = 0.0
        self._frame = 0

    def run(
        self,
        duration_s: float,
        guidance: Guidance | None = None,
        guidance_period_s: float | None = None,
        record_every: int = 1,
    ) -> Trajectory:
        """Fly `duration_s`; `guidance(t, estimates, true_state)` gives the commands (default:
        straight and level at the configured airspeed and altitude), called every frame or
        every `guidance_period_s`, commands held in between."""
        c = self.config
        n = c.n
        frame_dt = self._steps * c.physics_dt_s
        nframes = int(round(duration_s / frame_dt))
        default = [Command(c.airspeed_mps, c.altitude_m) for _ in range(n)]
        commands: Sequence[Command] = default
        next_guidance = self.t_s
        rec_t, rec_x, rec_u, rec_o, rec_e, rec_pc, rec_tc = ([] for _ in range(7))
        obs = np.empty((n, sd.NOBS))
        ests: list[Estimate] = []
        for k in range(nframes):
            t = self.t_s
            sd.observe(self.state, self.controls, self.wind.array, self.params, out=obs)
            ests = self._estimate(t, obs)
            if guidance is not None and t >= next_guidance - 1e-9:
                commands = guidance(t, ests, self.state)
                next_guidance = t + (guidance_period_s or 0.0)
            normalised = np.empty((n, 4))
            for i in range(n):
                u = self.autopilots[i].update(t, ests[i], commands[i])
                normalised[i] = (u.elevator, u.aileron, u.rudder, u.throttle)
            self.controls = sd.deflections(c.airframe, normalised)
            if k % record_every == 0:
                rec_t.append(t)
                rec_x.append(self.state.copy())
                rec_u.append(normalised)
                rec_o.append(obs.copy())
                rec_e.append([(e.phi, e.theta, e.chi, e.h, e.va, e.chi_dot) for e in ests])
                rec_pc.append([ap.phi_c for ap in self.autopilots])
                rec_tc.append([ap.theta_c for ap in self.autopilots])
            self.wind.step(frame_dt, obs[:, sd.OBS_VA])
            sd.step(self.state, self.controls, self.wind.array, self.params, c.physics_dt_s,
                    self._steps)
            self._frame += 1
            self.t_s = self._frame * frame_dt
        return Trajectory(
            t_s=np.array(rec_t), state=np.array(rec_x), controls=np.array(rec_u),
            obs=np.array(rec_o), est=np.array(rec_e), phi_c=np.array(rec_pc),
            theta_c=np.array(rec_tc),
        )

    def _estimate(self, t: float, obs: np.ndarray) -> list[Estimate]:
        c = self.config
        if not c.use_estimator:
            return [_truth_estimate(t, self.state[i], obs[i]) for i in range(c.n)]
        s = self.sensors
        imu = s.imu.sample(self.state, obs, 1.0 / c.imu_rate_hz)
        mag = s.mag.sample(self.state).tolist()
        baro = s.baro.sample(self.state)
        dp = s.pitot.sample(obs, self.params).tolist()
        if self._frame % self._gps_every == 0:
            s.gps.measure(t, self.state, obs)
        for fix in s.gps.due(t):
            for i, est in enumerate(self.estimators):
                est.update_gps(GpsFix(
                    fix.t_s, float(fix.lat_deg[i]), float(fix.lon_deg[i]), float(fix.alt_m[i]),
                    float(fix.vn_mps[i]), float(fix.ve_mps[i]), float(fix.vd_mps[i]),
                ))
        acc = imu.accel_mps2.tolist()
        gyr = imu.gyro_rps.tolist()
        pa = baro.abs_pressure_hpa.tolist()
        palt = baro.pressure_alt_m.tolist()
        temp = baro.temperature_degc.tolist()
        return [
            est.update(t, HilSensor(
                round(t * 1e6), *acc[i], *gyr[i], *mag[i], pa[i], dp[i], palt[i], temp[i], 0, 0
            ))
            for i, est in enumerate(self.estimators)
        ]
