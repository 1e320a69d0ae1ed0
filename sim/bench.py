"""Speed of the 6-DOF kernel, and of JSBSim on the same step, for the benchmark report.

Wall-clock timing lives here (and only here): the models themselves never read a clock.
"""

from __future__ import annotations

import time

import numpy as np

from sim import sixdof as sd
from sim.airframe import load_airframe
from sim.atmosphere import isa_density
from sim.trim import trim

DT_S = 0.002


def fdm_us_per_uav_step(n: int, steps: int, airframe: str = "zagi") -> float:
    """Microseconds per UAV per RK4 step (dt 2 ms) of `n` trimmed UAVs, kernel warm."""
    if n < 1 or steps < 1:
        raise ValueError("need n >= 1 and steps >= 1")
    af = load_airframe(airframe)
    rho = isa_density(100.0)
    t = trim(af, af.nominal_airspeed_mps, rho)
    params = sd.pack_params(af, rho, n)
    state = np.tile(t.state, (n, 1))
    state[:, sd.X_PD] = -100.0
    controls = np.tile(t.controls, (n, 1))
    wind = np.zeros((n, 6))
    sd.step(state, controls, wind, params, DT_S, 1)  # compile / load the cache
    start = time.perf_counter()
    sd.step(state, controls, wind, params, DT_S, steps)
    return (time.perf_counter() - start) / (steps * n) * 1e6


def jsbsim_us_per_step(aircraft: str = "c172x", steps: int = 20000) -> float:
    """Microseconds per JSBSim step at dt 2 ms, `aircraft` trimmed in level flight at 3000 ft."""
    import jsbsim  # the benchmark extra; not needed to fly

    # no banner on stdout
    jsbsim.FGJSBBase().debug_lvl = 0  # type: ignore[no-untyped-call]  # jsbsim's stub: untyped
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    if not fdm.load_model(aircraft):
        raise ValueError(f"JSBSim has no aircraft {aircraft!r}")
    fdm.set_dt(DT_S)
    fdm["ic/h-sl-ft"] = 3000.0
    fdm["ic/vc-kts"] = 100.0
    fdm["ic/gamma-deg"] = 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["fcs/throttle-cmd-norm"] = 0.8
    fdm["fcs/mixture-cmd-norm"] = 0.9
    fdm["simulation/do_simple_trim"] = 1
    for _ in range(100):
        fdm.run()
    start = time.perf_counter()
    for _ in range(steps):
        fdm.run()
    return (time.perf_counter() - start) / steps * 1e6
