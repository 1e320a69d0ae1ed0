"""The fleet seam (:mod:`sim.fleet`): both airframe models stand behind one Protocol, and
`build_fleet` gives the scenario's model at its starts, in ISA air at its flight altitude."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_core_util import sim_config

from sim import sixdof as sd
from sim.fleet import Fleet, build_fleet
from sim.kinematic_fleet import KinematicFleet
from sim.sixdof_fleet import SixdofFleet


def isa_density_kgm3(alt_m: float) -> float:
    """ISA troposphere (ICAO Doc 7488): T = 288.15 - 0.0065 h, rho = p / (R T)."""
    temp_k = 288.15 - 0.0065 * alt_m
    pressure_pa = 101_325.0 * (temp_k / 288.15) ** (9.80665 / (0.0065 * 287.05287))
    return pressure_pa / (287.05287 * temp_k)


@pytest.mark.parametrize(("model", "cls"), [("unicycle", KinematicFleet),
                                            ("sixdof", SixdofFleet)])
def test_build_fleet_gives_the_model_at_its_starts_in_isa_air(model: str, cls: type) -> None:
    cfg = sim_config(lockstep=True, model=model)
    fleet = build_fleet(cfg, np.random.default_rng(0))
    assert isinstance(fleet, cls) and isinstance(fleet, Fleet)
    assert fleet.n == cfg.n
    init = np.asarray(cfg.initial)
    np.testing.assert_allclose(fleet.state[:, sd.X_PE], init[:, 0])
    np.testing.assert_allclose(fleet.state[:, sd.X_PN], init[:, 1])
    np.testing.assert_allclose(fleet.state[:, sd.X_PD], -np.asarray(cfg.altitude_m))
    # 488 m home + 100 m: about 1.159 kg/m^3
    want = isa_density_kgm3(cfg.home_alt_m + np.asarray(cfg.altitude_m))
    np.testing.assert_allclose(fleet.params[:, sd.P_RHO], want, rtol=1e-4)
    assert np.all((want > 1.15) & (want < 1.17))


def test_both_fleets_fly_the_protocol() -> None:
    """Each model refuses a NaN command and keeps the one it had, as the Protocol says."""
    for model in ("unicycle", "sixdof"):
        fleet: Fleet = build_fleet(sim_config(lockstep=True, model=model),
                                   np.random.default_rng(0))
        before = fleet.state.copy()
        assert not fleet.apply_controls(0, [math.nan] * 16)
        assert fleet.apply_controls(1, [0.1] + [0.0] * 15)
        fleet.advance(0.002, 10)
        obs = fleet.observe()
        assert obs.shape == (fleet.n, sd.NOBS) and np.isfinite(fleet.state).all()
        assert not np.array_equal(fleet.state[:, :3], before[:, :3])  # they flew
