"""Airframe files: loading and validation, the Zagi's directional data, gliding flight."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from sim import sixdof as sd
from sim.airframe import (
    AIRFRAME_DIR,
    AirframeError,
    airframe_from_mapping,
    available_airframes,
    load_airframe,
)
from sim.atmosphere import isa_density
from sim.trim import trim

RHO = isa_density(100.0)


def test_shipped_airframes_load_and_cite_sources():
    assert {"zagi", "aerosonde"} <= set(available_airframes())
    for name in available_airframes():
        af = load_airframe(name)
        assert af.name == name
        assert set(af.sources) == {"mass", "geometry", "longitudinal", "lateral", "propulsion",
                                   "controls"}
        assert all(len(text) > 20 for text in af.sources.values())
    zagi = load_airframe("zagi")
    assert zagi.has_elevons and not zagi.has_rudder
    aero = load_airframe(AIRFRAME_DIR / "aerosonde.yaml")
    assert aero.has_rudder and not aero.has_elevons
    assert aero.propulsion.KV_Vs_per_rad == pytest.approx(60 / (2 * math.pi * 145))


def _raw(name="zagi") -> dict:
    return yaml.safe_load((AIRFRAME_DIR / f"{name}.yaml").read_text())


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["mass"].pop("Jy_kgm2"), "mass.Jy_kgm2: missing"),
        (lambda d: d["lateral"].update(C_n_bta=0.1), "unknown field"),
        (lambda d: d["geometry"].update(S_wing_m2="big"), "not a finite number"),
        (lambda d: d["geometry"].update(S_wing_m2=-1.0), "must be > 0"),
        (lambda d: d["controls"].pop("source"), "controls.source"),
        (lambda d: d["propulsion"].update(model="jet"), "propulsion.model"),
        (lambda d: d.update(colour="red"), "unknown top-level"),
        (lambda d: d["mass"].update(Jxz_kgm2=1.0), "Jx\\*Jz - Jxz\\^2"),
    ],
)
def test_invalid_airframe_data_names_the_field(edit, message):
    data = _raw()
    edit(data)
    with pytest.raises(AirframeError, match=message):
        airframe_from_mapping(data, "zagi.yaml")


def test_missing_and_unknown_airframes(tmp_path):
    with pytest.raises(AirframeError, match="unknown airframe 'cessna'; known: aerosonde"):
        load_airframe("cessna")
    with pytest.raises(AirframeError, match="not found"):
        load_airframe(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(AirframeError, match="not valid YAML"):
        load_airframe(bad)


def _lateral_closed_loop_poles(af) -> np.ndarray:
    """Lateral states (v, p, r, phi) linearised about the wings-level 15 m/s trim, closed with
    the designed roll PD (delta_a = -kp phi - kd p)."""
    from swarm.scenario.autopilot import design_autopilot

    t, _, gains = design_autopilot(af, 15.0, RHO)
    prm = sd.pack_params(af, RHO)[0]

    def f(z, da):
        v, p, r, phi = z
        x = t.state.copy()
        x[sd.X_V], x[sd.X_P], x[sd.X_R] = v, p, r
        x[sd.X_E0 : sd.X_E3 + 1] = sd.quaternion_from_euler(phi, t.theta_rad, 0.0)
        u = t.controls.copy()
        u[sd.U_DA] += da
        d = sd.derivative(x, u, np.zeros(6), prm)
        q = x[sd.X_Q]
        phidot = p + (q * math.sin(phi) + r * math.cos(phi)) * math.tan(t.theta_rad)
        return np.array([d[sd.X_V], d[sd.X_P], d[sd.X_R], phidot])

    h = 1e-6
    a = np.column_stack([(f(h * e, 0.0) - f(-h * e, 0.0)) / (2 * h) for e in np.eye(4)])
    b = (f(np.zeros(4), h) - f(np.zeros(4), -h)) / (2 * h)
    k = np.array([0.0, gains.roll_kd, 0.0, gains.roll_kp])
    return np.linalg.eigvals(a - np.outer(b, k))


def test_zagi_directional_derivatives_make_the_roll_loop_stable():
    """Why zagi.yaml departs from Table E.1 for C_n_beta and C_n_r (see its lateral.source):
    with the table's values the roll-loop closure has an unstable real root (the sideslip
    divergence), with the Skywalker X8's directional derivatives it has none."""
    zagi = load_airframe("zagi")
    table_e1 = dataclasses.replace(zagi, C_n_beta=0.00040, C_n_r=-0.00434)
    unstable = _lateral_closed_loop_poles(table_e1)
    assert max(unstable.real) > 0.05
    stable = _lateral_closed_loop_poles(zagi)
    assert max(stable.real) < -0.1


@pytest.mark.parametrize(("name", "va"), [("zagi", 15.0), ("aerosonde", 25.0)])
def test_throttle_cut_glides_at_the_glide_trim_ratio(name, va):
    """Level cruise, then throttle to 0 with the elevator of the 0-throttle glide trim: after
    the phugoid dies out the MAV descends along the glide trim's path, whose ratio equals
    lift over (drag - thrust) of the force model at that trim. The book's propulsion models
    make a cut throttle a windmilling brake (negative thrust), so both glide at 4-6 (the
    airframes alone are not plausible: the Zagi's C_D is negative at its trim, C_D_delta_e
    delta_e = -0.086 at delta_e = -16 deg; the Aerosonde's C_L/C_D is ~ 110 with C_D_p = 0)."""
    af = load_airframe(name)
    cruise = trim(af, va, RHO)
    glide = trim(af, va, RHO, throttle=0.0)
    assert glide.gamma_rad < 0.0 and glide.delta_t == 0.0
    prm = sd.pack_params(af, RHO)
    # lift and effective drag at the glide trim (wind axes, gravity removed)
    obs = sd.observe(glide.state[None].copy(), glide.controls[None].copy(), np.zeros((1, 6)), prm)
    f = obs[0, sd.OBS_FX : sd.OBS_FZ + 1] * af.mass_kg
    a = glide.alpha_rad
    lift = -(f[2] * math.cos(a) - f[0] * math.sin(a))
    drag_minus_thrust = -(f[0] * math.cos(a) + f[2] * math.sin(a))
    trim_ratio = lift / drag_minus_thrust
    assert trim_ratio == pytest.approx(1.0 / math.tan(-glide.gamma_rad), rel=1e-6)
    assert 3.0 < trim_ratio < 15.0

    x = cruise.state[None].copy()
    x[0, sd.X_PD] = -1000.0
    u = glide.controls[None].copy()
    sd.step(x, u, np.zeros((1, 6)), prm, 0.002, 50_000)  # 100 s: phugoid gone
    x0 = x.copy()
    sd.step(x, u, np.zeros((1, 6)), prm, 0.002, 15_000)  # measure over 30 s
    horizontal = math.hypot(x[0, sd.X_PN] - x0[0, sd.X_PN], x[0, sd.X_PE] - x0[0, sd.X_PE])
    height_lost = x[0, sd.X_PD] - x0[0, sd.X_PD]
    assert horizontal / height_lost == pytest.approx(trim_ratio, rel=0.02)
    airspeed = sd.observe(x, u, np.zeros((1, 6)), prm)[0, sd.OBS_VA]
    assert airspeed == pytest.approx(va, rel=0.02)
