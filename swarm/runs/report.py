"""What a run did: the measured formation against the paper's analytic equilibrium.

``summary.json`` (its key names are read by other tools; keep them; typed in
:mod:`swarm.runs.summarydoc`):

    {"scenario", "model", "n", "duration_s",
     "analytic": {"d", "separations_deg", "radius_m", "phi_eq_deg", ...},
     "measured": {"d", "separations_deg", "radius_m": [one per agent], "settled",
                  "settling_time_s", ..., "min_distance_m", "min_distance_3d_m", ...},
     "gains": {"rho", "k", "speed_mps"}}

The measured formation is that of the trailing window (the last 10 % of the run, at least
60 s): mean separations and mean radius per agent over the window, with their standard
deviations (sensor noise, turbulence and radio losses make a real formation breathe). The run
is *settled* when, over that window, the formation neither drifts (the means of the window's
two halves agree within ``DRIFT_RADIUS_FRAC`` and ``DRIFT_SEPARATION_DEG`` plus one standard
deviation) nor wanders (standard deviations below ``NOISE_RADIUS_FRAC`` and
``NOISE_SEPARATION_DEG``), the agents share one radius
(spread of the means below ``RADIUS_SHARED_FRAC``) and the polygon keeps one winding number
d >= 1. The settling time is the first sample after which every radius, smoothed over
``SMOOTH_S`` or one orbit if longer, stays within ``SETTLE_RADIUS_FRAC`` and every smoothed
separation within ``SETTLE_SEPARATION_DEG`` of its window mean. A run that does not settle
says so; the analytic block is computed for the final winding number when that equilibrium
exists, else it is null.

A run is settled *in the paper's formation* only if, besides, (1) that equilibrium exists and
the measured formation matches it (every separation within ``MATCH_SEPARATION_DEG``, every
radius within ``MATCH_RADIUS_FRAC``: the bounds the rig's tests hold the 6-DOF runs to), and
(2) no UAV spent any of the window in an unexpected fallback mode: a UAV that sees the target
must be in ``pursuit``; one blind by the scenario's design (not in ``agents.sees_target``, the
paper's limited-information formation, Fig. 5(b)) may be ``blind`` but not ``target-only`` or
``hold``. When it is refused, ``measured.unsettled_reason`` says why. ``measured.mode_share``
gives per UAV the share of the run in each mode and ``measured.fallback_share`` the share in
any mode but ``pursuit`` (:mod:`swarm.runs.modes`). ``measured.min_distance_m`` and
``measured.min_distance_3d_m`` (with their ``_time_s``) are the closest approach of two UAVs in
the plane and in 3-D (:mod:`swarm.runs.closest`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from obc import formation
from obc.laws.base import Prediction
from swarm.runs import modes as modesmod
from swarm.runs.closest import closest_of, trajectory_closest
from swarm.runs.summarydoc import (
    Analysis,
    Analytic,
    LawAnalytic,
    Measured,
    Summary,
    SummaryExtra,
)
from swarm.runs.trajectory import Trajectory
from wire.modes import BLIND, PURSUIT

WINDOW_FRAC = 0.10
WINDOW_MIN_S = 60.0
DRIFT_RADIUS_FRAC = 0.005
DRIFT_SEPARATION_DEG = 0.5
NOISE_RADIUS_FRAC = 0.02
NOISE_SEPARATION_DEG = 2.0
RADIUS_SHARED_FRAC = 0.01
SMOOTH_S = 10.0
SETTLE_RADIUS_FRAC = 0.01
SETTLE_SEPARATION_DEG = 1.0
MATCH_SEPARATION_DEG = 2.0
MATCH_RADIUS_FRAC = 0.02


def _wrap_deg(x: np.ndarray) -> np.ndarray:
    return (x + 180.0) % 360.0 - 180.0


def _circular_mean(seps_rad: np.ndarray, axis: int = 0) -> np.ndarray:
    mean = np.angle(np.exp(1j * seps_rad).mean(axis=axis))
    return np.mod(mean, 2.0 * math.pi)


def _sep_deviation_deg(seps_rad: np.ndarray, ref_rad: np.ndarray) -> np.ndarray:
    """|difference| of separations, aware of the wrap at 0/360 deg."""
    return np.abs(_wrap_deg(np.degrees(seps_rad - ref_rad)))


def _smooth(x: np.ndarray, samples: int) -> np.ndarray:
    """Trailing moving average along time (axis 0)."""
    if samples <= 1:
        return x
    c = np.cumsum(np.vstack([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    out = np.empty_like(x)
    k = np.arange(1, len(x) + 1)
    lo = np.maximum(0, k - samples)
    out[:] = (c[k] - c[lo]) / (k - lo)[:, None]
    return out


@dataclass(frozen=True)
class LawPrediction:
    """A control law other than the paper's, with its parameters (one mapping per UAV) and the
    formation it predicts (None: it offers none, and the summary reports what was measured)."""

    name: str
    params: list[dict[str, float]]
    prediction: Prediction | None

    def analytic(self) -> LawAnalytic | None:
        p = self.prediction
        if p is None:
            return None
        seps = None if p.separations_deg is None else list(p.separations_deg)
        d = None if seps is None else formation.winding_of([math.radians(x) for x in seps])
        return {"law": self.name, "d": d, "separations_deg": seps, "radius_m": p.radius_m}


def analyse(traj: Trajectory, target_en: tuple[float, float], rho: list[float], k: float,
            speed_mps: float, modes: list[modesmod.Timeline] | None = None,
            sees_target: tuple[bool, ...] | None = None,
            law: LawPrediction | None = None) -> Analysis:
    """The `analytic`, `measured` blocks of summary.json for a trajectory.

    `modes`: each UAV's pursuit-mode timeline (None: unknown, no mode shares and no mode
    check); `sees_target`: which UAVs see the target by design (None: all); `law`: a law other
    than the paper's and what it predicts (None: the paper's law, whose equilibrium for the
    measured winding d is the analytic column).
    """
    m = formation.measure(traj.east_m, traj.north_m, target_en)
    t = traj.time_s
    duration = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    window = max(WINDOW_MIN_S, WINDOW_FRAC * duration)
    in_window = t >= t[-1] - window
    d_t = np.asarray(m.d)  # (T,), of a time series
    d_final = int(d_t[-1])

    r_win = m.radii_m[in_window]
    s_win = m.separations_rad[in_window]
    r_mean = r_win.mean(axis=0)
    s_mean = _circular_mean(s_win)
    r_std = r_win.std(axis=0)
    s_std = np.sqrt((_wrap_deg(np.degrees(s_win - s_mean)) ** 2).mean(axis=0))
    half = len(r_win) // 2
    if half >= 1:
        r_drift = np.abs(r_win[half:].mean(axis=0) - r_win[:half].mean(axis=0)) / r_mean
        s_drift = _sep_deviation_deg(_circular_mean(s_win[half:]), _circular_mean(s_win[:half]))
    else:
        r_drift = np.full(traj.n, np.inf)
        s_drift = np.full(traj.n, np.inf)
    # A drift smaller than the breathing cannot be told from it (over a window of a few orbits
    # the halves' means of a noisy formation differ by about one standard deviation).
    steady = bool(np.all(r_drift < DRIFT_RADIUS_FRAC + r_std / r_mean)
                  and np.all(s_drift < DRIFT_SEPARATION_DEG + s_std))
    calm = bool(np.all(r_std < NOISE_RADIUS_FRAC * r_mean)
                and np.all(s_std < NOISE_SEPARATION_DEG))
    shared = bool(r_mean.max() - r_mean.min() < RADIUS_SHARED_FRAC * r_mean.mean())
    settled = (duration >= WINDOW_MIN_S and steady and calm and shared and d_final >= 1
               and bool(np.all(d_t[in_window] == d_final)))

    settling_time = None
    if settled:
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        # Over at least one orbit, so that a formation breathing once per turn (a GPS bias,
        # the wind) is judged by where it is, not by the phase of its breathing.
        orbit_s = 2.0 * math.pi * float(r_mean.mean()) / speed_mps
        samples = max(1, int(round(max(SMOOTH_S, orbit_s) / dt)))
        r_s = _smooth(m.radii_m, samples)
        dev = _wrap_deg(np.degrees(m.separations_rad - s_mean))
        s_s = _smooth(dev, samples)
        ok = (np.all(np.abs(r_s - r_mean) <= SETTLE_RADIUS_FRAC * r_mean, axis=1)
              & np.all(np.abs(s_s) <= SETTLE_SEPARATION_DEG, axis=1))
        bad = np.nonzero(~ok)[0]
        first = 0 if len(bad) == 0 else int(bad[-1]) + 1
        settling_time = float(t[min(first, len(t) - 1)] - t[0])

    analytic: Analytic | None = None
    if law is not None:
        analytic = law.analytic()
    elif 1 <= d_final <= len(rho) - 1:
        eq = formation.equilibrium(rho, d_final, speed_mps, k)
        if eq.feasible:
            analytic = {
                "d": d_final,
                "separations_deg": eq.separations_deg,
                "radius_m": eq.radius_m,
                "phi_eq_deg": math.degrees(eq.phi_eq_rad),
                "rho_eq": eq.rho_eq,
                "inter_agent_m": list(eq.inter_agent_m),
            }
    measured: Measured = {
        "d": d_final,
        "separations_deg": [float(x) for x in np.degrees(s_mean)],
        "radius_m": [float(x) for x in r_mean],
        "settled": settled,
        "settling_time_s": settling_time,
        "window_s": window,
        "radius_std_m": [float(x) for x in r_std],
        "separation_std_deg": [float(x) for x in s_std],
        "radius_drift_frac": [float(x) for x in r_drift],
        "separation_drift_deg": [float(x) for x in s_drift],
    }
    reasons: list[str] = []
    if not settled:
        if duration < WINDOW_MIN_S:
            reasons.append(f"the run ({duration:.0f} s) is shorter than the {WINDOW_MIN_S:.0f} s "
                           "window")
        elif d_final < 1 or not bool(np.all(d_t[in_window] == d_final)):
            reasons.append("the agents do not keep one winding number d >= 1")
        else:
            if not steady:
                reasons.append("the formation drifts over the window")
            if not calm:
                reasons.append("the formation wanders (radius or separation spread too large)")
            if not shared:
                reasons.append(f"the agents do not share one radius ({r_mean.min():.1f} to "
                               f"{r_mean.max():.1f} m)")
    if analytic is not None:
        measured["radius_error_m"] = [float(r - analytic["radius_m"]) for r in r_mean]
        r_err = np.abs(r_mean - analytic["radius_m"]) / analytic["radius_m"]
    if analytic is not None and analytic["separations_deg"] is not None:
        sep_err = _sep_deviation_deg(s_mean, np.radians(analytic["separations_deg"]))
        measured["separation_error_deg"] = [float(x) for x in sep_err]
        worst = int(np.argmax(sep_err))
        if sep_err[worst] > MATCH_SEPARATION_DEG:
            reasons.append(f"separation {worst + 1} is {sep_err[worst]:.1f} deg off the analytic "
                           f"{analytic['separations_deg'][worst]:.1f} deg")
    if analytic is not None:
        if r_err.max() > MATCH_RADIUS_FRAC:
            i = int(np.argmax(r_err))
            reasons.append(f"UAV {i + 1}'s radius {r_mean[i]:.1f} m is {100 * r_err[i]:.1f} % off "
                           f"the analytic {analytic['radius_m']:.2f} m")
    elif settled and law is None:
        reasons.append(f"the paper has no equilibrium for these gains with d = {d_final}")
    if modes is not None:
        t0, t1 = float(t[0]), float(t[-1])
        share = [modesmod.shares(tl, t0, t1) for tl in modes]
        measured["mode_share"] = share
        measured["fallback_share"] = [modesmod.fallback(x) for x in share]
        sees = sees_target or (True,) * traj.n
        w0 = float(t[in_window][0])
        for i, tl in enumerate(modes):
            w = modesmod.shares(tl, w0, t1)
            allowed = (PURSUIT,) if sees[i] else (PURSUIT, BLIND)
            off = {mode: v for mode, v in w.items() if mode not in allowed and v > 0}
            if off:
                what = ", ".join(f"{mode} {100 * v:.0f} %" for mode, v in off.items())
                reasons.append(f"UAV {i + 1} in {what} of the trailing window")
    if reasons:
        measured["settled"] = False
        measured["settling_time_s"] = None
        measured["unsettled_reason"] = "; ".join(reasons[:3]) + (
            f" (and {len(reasons) - 3} more)" if len(reasons) > 3 else "")
    return {"analytic": analytic, "measured": measured}


def summary(scenario_name: str, model: str, traj: Trajectory, target_en: tuple[float, float],
            rho: list[float], k: float, speed_mps: float, duration_s: float,
            extra: SummaryExtra | None = None, modes: list[modesmod.Timeline] | None = None,
            sees_target: tuple[bool, ...] | None = None,
            law: LawPrediction | None = None) -> Summary:
    result: Summary = {
        "scenario": scenario_name,
        "model": model,
        "n": traj.n,
        "duration_s": duration_s,
        **analyse(traj, target_en, rho, k, speed_mps, modes, sees_target, law),
    }
    result["measured"].update(closest_of(trajectory_closest(traj)))
    if law is None:
        result["gains"] = {"rho": list(rho), "k": k, "speed_mps": speed_mps}
    else:
        result["law"] = {"name": law.name, "params": law.params}
    if extra:
        result.update(extra)
    return result


def comparison_table(s: Summary) -> str:
    """A Table-I-style text table: analytic against simulated, with errors."""
    meas = s["measured"]
    ana = s["analytic"]
    n = s["n"]
    heads = [f"f{i + 1}{(i + 1) % n + 1}" for i in range(n)]
    width = 9
    lines = [f"{s['scenario']} ({s['model']}, n = {n}, {s['duration_s']:g} s): "
             f"d = {meas['d']}, settled: {'yes' if meas['settled'] else 'NO'}"
             + (f" after {meas['settling_time_s']:.0f} s" if meas["settling_time_s"] is not None
                else "")
             + (f" ({meas['unsettled_reason']})" if meas.get("unsettled_reason") else "")]
    lines.append(f"{'':12}" + "".join(f"{h:>{width}}" for h in heads) + f"{'R (m)':>{width + 2}}")
    r_mean = float(np.mean(meas["radius_m"]))

    def cells(values: list[float] | None, digits: int) -> str:
        if values is None:  # a law that predicts the radius only
            return " " * (width * n)
        return "".join(f"{x:{width}.{digits}f}" for x in values)

    if ana is not None:
        lines.append(f"{'analytic':12}" + cells(ana["separations_deg"], 2)
                     + f"{ana['radius_m']:{width + 2}.2f}")
    lines.append(f"{'simulated':12}" + cells(meas["separations_deg"], 2)
                 + f"{r_mean:{width + 2}.2f}")
    if ana is not None:
        lines.append(f"{'error':12}" + cells(meas.get("separation_error_deg"), 3)
                     + f"{r_mean - ana['radius_m']:{width + 2}.3f}")
    else:
        lines.append("(no analytic equilibrium for this winding number)")
    if meas.get("fallback_share") is not None:
        lines.append(f"{'fallback %':12}" + "".join(f"{100 * x:{width}.1f}" for x in
                                                    meas["fallback_share"]))
    return "\n".join(lines)


def plot_trajectories(traj: Trajectory, target_en: tuple[float, float], s: Summary,
                      path: str) -> None:
    """A picture like the paper's Fig. 5: paths, start (diamond) and end (star), the circle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    colors = plt.cm.tab10(np.arange(traj.n) % 10)
    for i in range(traj.n):
        ax.plot(traj.east_m[:, i], traj.north_m[:, i], lw=0.8, color=colors[i],
                label=f"UAV {i + 1}")
        ax.plot(traj.east_m[0, i], traj.north_m[0, i], "D", color=colors[i], ms=6)
        ax.plot(traj.east_m[-1, i], traj.north_m[-1, i], "*", color=colors[i], ms=12,
                mec="k", mew=0.5)
    ax.plot(*target_en, "kx", ms=10, mew=2, label="target")
    ana = s["analytic"]
    if ana:
        radius = ana["radius_m"]
        a = np.linspace(0, 2 * math.pi, 361)
        ax.plot(target_en[0] + radius * np.cos(a), target_en[1] + radius * np.sin(a), "k--",
                lw=1, label=f"predicted R = {radius:.2f} m (d = {ana['d']})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    settled = "settled" if s["measured"]["settled"] else "NOT settled"
    ax.set_title(f"{s['scenario']}: {s['model']}, n = {traj.n}, {settled}")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_radius(traj: Trajectory, target_en: tuple[float, float], s: Summary,
                path: str) -> None:
    """Distance of each agent to the target over time, with the predicted radius."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = formation.measure(traj.east_m, traj.north_m, target_en)
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in range(traj.n):
        ax.plot(traj.time_s, m.radii_m[:, i], lw=0.8, label=f"UAV {i + 1}")
    ana = s["analytic"]
    if ana:
        ax.axhline(ana["radius_m"], color="k", ls="--", lw=1, label="predicted R")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance to target (m)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
