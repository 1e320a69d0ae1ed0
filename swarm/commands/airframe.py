"""List the 6-DOF airframes, or trim one: its linear model and autopilot gains.

    swarm airframe list
    swarm airframe trim zagi --airspeed 15 [--altitude 100 | --rho 1.2682] [--json]

The trim is wings-level constant-altitude flight of the 6-DOF model (sim.trim) in ISA air at
--altitude (or at the density --rho); the transfer-function coefficients are Beard & McLain's
(ch. 5) at that trim; the gains are the successive-loop-closure design (obc.autopilot_design)
under the autopilot's MAVLink parameter names.
"""

from __future__ import annotations

import argparse
import json
import math

from obc.autopilot import autopilot_params
from sim.airframe import AirframeError, available_airframes, load_airframe
from sim.atmosphere import isa_density
from sim.trim import TrimError
from swarm.errors import UsageError, UserError
from swarm.scenario.autopilot import design_autopilot


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    sub.add_parser("list", help="the shipped airframes")
    t = sub.add_parser("trim", help="trim, linear model and autopilot gains of one airframe")
    t.add_argument("name", help="airframe name (see `swarm airframe list`) or YAML file")
    t.add_argument("--airspeed", type=float, required=True, help="m/s")
    t.add_argument("--altitude", type=float, default=100.0,
                   help="m, ISA altitude for the air density (default 100)")
    t.add_argument("--rho", type=float, help="kg/m^3, air density instead of ISA at --altitude")
    t.add_argument("--json", action="store_true", help="print one JSON object")


def _list() -> int:
    for name in available_airframes():
        af = load_airframe(name)
        print(f"{name:12s} {af.nominal_airspeed_mps:5.1f} m/s  {af.description}")
    return 0


def _trim(args: argparse.Namespace) -> int:
    if not (args.airspeed > 0.0 and math.isfinite(args.airspeed)):
        raise UsageError(f"--airspeed {args.airspeed}: must be a positive number of m/s")
    try:
        af = load_airframe(args.name)
        rho = args.rho if args.rho is not None else isa_density(args.altitude)
        if not (0.1 < rho < 2.0):
            raise UsageError(f"--rho {rho}: not a plausible air density (0.1..2 kg/m^3)")
        trim, tf, gains = design_autopilot(af, args.airspeed, rho)
    except (AirframeError, ValueError) as exc:
        raise UsageError(str(exc)) from exc
    except TrimError as exc:
        raise UserError(str(exc)) from exc
    params = {s.name: (s.default, s.unit) for s in autopilot_params(gains)}
    trim_out = {
        "alpha_rad": trim.alpha_rad, "beta_rad": trim.beta_rad, "phi_rad": trim.phi_rad,
        "theta_rad": trim.theta_rad, "delta_e_rad": trim.delta_e_rad,
        "delta_a_rad": trim.delta_a_rad, "delta_r_rad": trim.delta_r_rad,
        "delta_t": trim.delta_t,
    }
    design = {
        "roll_wn_rps": gains.roll_wn_rps, "pitch_wn_rps": gains.pitch_wn_rps,
        "pitch_dc_gain": gains.pitch_dc_gain, "altitude_wn_rps": gains.altitude_wn_rps,
        "airspeed_wn_rps": gains.airspeed_wn_rps,
    }
    if args.json:
        print(json.dumps({
            "airframe": af.name, "airspeed_mps": args.airspeed, "rho_kgm3": rho,
            "trim": trim_out,
            "transfer_functions": {k: float(v) for k, v in vars(tf).items()},
            "design": design,
            "params": {name: value for name, (value, _) in params.items()},
        }, indent=2))
        return 0
    print(f"{af.name} at {args.airspeed:g} m/s, rho {rho:.4f} kg/m^3 "
          f"(trim residual {trim.residual:.1e})")
    print("trim:")
    for key, value in trim_out.items():
        deg = f"  ({math.degrees(value):8.3f} deg)" if key.endswith("_rad") else ""
        print(f"  {key:12s} {value:11.6f}{deg}")
    print("transfer functions (Beard & McLain ch. 5):")
    for key, value in vars(tf).items():
        print(f"  {key:12s} {float(value):11.5f}")
    print("design:")
    for key, value in design.items():
        print(f"  {key:16s} {value:9.4f}")
    print("autopilot parameters:")
    for name, (value, unit) in params.items():
        print(f"  {name:12s} {value:11.5g}  {unit}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.action == "list":
        return _list()
    return _trim(args)
