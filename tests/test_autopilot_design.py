"""Gain design from transfer functions, and the autopilot's parameter declarations."""

from __future__ import annotations

import math

import pytest

from obc.autopilot import (
    AUTOPILOT_PARAMS,
    ZAGI_15MPS_DEFAULTS,
    autopilot_params,
    bank_for_turn_rate,
)
from obc.autopilot_design import DesignChoices, PlantModel, SurfaceLimits, design_gains
from obc.params import PARAM_ID_MAX_LEN
from sim.airframe import load_airframe
from sim.atmosphere import isa_density
from swarm.scenario.autopilot import design_autopilot

# Beard & McLain chap5_check values (Aerosonde, 25 m/s)
AEROSONDE_TF = PlantModel(
    va_trim=25.0, alpha_trim=0.0500, theta_trim=0.0500, delta_e_trim=-0.124778,
    delta_t_trim=0.676752, a_phi1=22.629, a_phi2=130.884, a_beta1=0.7768, a_beta2=0.1506,
    a_theta1=5.2947, a_theta2=99.947, a_theta3=-36.112, a_V1=0.2817, a_V2=8.207, a_V3=9.81,
    a_r1=1.2277, a_r2=-24.881,
)
AEROSONDE_LIMITS = SurfaceLimits(math.radians(45), math.radians(45), math.radians(45))


def test_design_formulas_reproduce_the_common_aerosonde_gains():
    """reference/sixdof.md's "common choice" gains of the book's filled-in simulators (roll
    kp 3.056 kd .0432, pitch kp -13.18 kd -.793, altitude kp .0774 ki .0310, airspeed kp 1.428
    ki 1.097) follow from the published TF values with wn/zeta = roll 20/0.707, pitch
    24/0.707, altitude 0.8/1.0, airspeed 3/2 (and no roll integrator)."""
    choices = DesignChoices(roll_wn_rps=20.0, roll_zeta=0.707, roll_integrator_ratio=math.inf,
                            pitch_wn_rps=24.0, pitch_zeta=0.707, altitude_wn_rps=0.8,
                            altitude_zeta=1.0, airspeed_wn_rps=3.0, airspeed_zeta=2.0)
    g = design_gains(AEROSONDE_TF, AEROSONDE_LIMITS, choices)
    assert g.roll_kp == pytest.approx(3.056, abs=5e-4)
    assert g.roll_kd == pytest.approx(0.0432, abs=5e-5)
    assert g.roll_ki == 0.0
    assert g.pitch_kp == pytest.approx(-13.18, abs=5e-3)
    assert g.pitch_kd == pytest.approx(-0.793, abs=5e-4)
    assert g.altitude_kp == pytest.approx(0.0774, abs=5e-5)
    assert g.altitude_ki == pytest.approx(0.0310, abs=5e-5)
    assert g.airspeed_kp == pytest.approx(1.428, abs=5e-4)
    assert g.airspeed_ki == pytest.approx(1.097, abs=5e-4)


def test_saturation_rules_and_elevon_authority():
    """Default rules: the roll error e_max saturates the available aileron, the altitude zone
    is where the pitch command saturates; elevons lose the trim elevator from their throw."""
    g = design_gains(AEROSONDE_TF, AEROSONDE_LIMITS)
    assert g.roll_kp * math.radians(15) == pytest.approx(math.radians(45))
    assert g.roll_wn_rps == pytest.approx(math.sqrt(g.roll_kp * 130.884))
    assert g.altitude_kp * g.altitude_zone_m == pytest.approx(g.pitch_max_rad)
    assert 0.0 < g.pitch_dc_gain < 1.0
    assert g.yaw_damper_kr == pytest.approx(5.0 / 24.881)
    zagi_limits = SurfaceLimits(0.5236, 0.5236, 0.0, 0.5236)
    z = design_gains(AEROSONDE_TF, zagi_limits)
    assert z.roll_kp * math.radians(15) == pytest.approx(0.5236 - 0.124778)
    assert z.yaw_damper_kr == 0.0
    with pytest.raises(ValueError, match="authority"):
        design_gains(AEROSONDE_TF, SurfaceLimits(0.1, 0.1, 0.0, 0.1))


def test_zagi_defaults_are_the_design_of_the_scenario_airframe():
    """AUTOPILOT_PARAMS' defaults: the design for the Zagi at 15 m/s, ISA 100 m (4 digits)."""
    _, _, gains = design_autopilot(load_airframe("zagi"), 15.0, isa_density(100.0))
    designed = {s.name: s.default for s in autopilot_params(gains)}
    assert designed.keys() == ZAGI_15MPS_DEFAULTS.keys()
    for name, value in ZAGI_15MPS_DEFAULTS.items():
        assert designed[name] == pytest.approx(value, rel=6e-4, abs=1e-12), name


def test_param_specs_are_mavlink_ready():
    names = [s.name for s in AUTOPILOT_PARAMS]
    assert len(set(names)) == len(names)
    for s in AUTOPILOT_PARAMS:
        assert len(s.name) <= PARAM_ID_MAX_LEN and s.name.startswith("AP_")
        assert s.unit and s.doc and s.lo <= s.default <= s.hi
    # both airframes' designs fit the declared ranges
    _, _, aero = design_autopilot(load_airframe("aerosonde"), 25.0, isa_density(100.0))
    assert len(autopilot_params(aero)) == len(AUTOPILOT_PARAMS)


@pytest.mark.parametrize("theta", [0.0, 0.05, 0.12, -0.1])
@pytest.mark.parametrize("omega", [0.0, 0.05, 0.2, -0.3])
def test_bank_for_turn_rate_inverts_the_coordinated_turn(omega, theta):
    v = 15.0
    phi = bank_for_turn_rate(omega, v, theta)
    c, s = math.cos(theta), math.sin(theta)
    back = 9.81 * math.sin(phi) * c / (v * (math.cos(phi) * c * c + s * s))
    assert back == pytest.approx(omega, abs=1e-12)
    if theta == 0.0:
        assert phi == pytest.approx(math.atan(v * omega / 9.81))
