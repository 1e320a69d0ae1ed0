"""Compute the pursuit gains (rho_i, k) that give a requested formation.

Give the separations (deg, agent i -> i+1, counter-clockwise, summing to d x 360) and the
radius; rho_eq is then chosen so that the largest rho_i is --rho-max, unless --rho-eq or --k
fixes it. The paper's inverse of eq. (26): rho_i = pi (2d - n) rho_eq / (f_i - pi).
"""

from __future__ import annotations

import argparse
import json
import math

from obc import formation
from swarm.errors import UsageError


def _separations(text: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected comma-separated numbers of degrees, e.g. 60,60,120,120"
        ) from None
    if len(values) < 2:
        raise argparse.ArgumentTypeError(f"{text!r}: need at least 2 separations")
    return values


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--separations", type=_separations, required=True,
                   help="deg, comma-separated, one per agent (i -> i+1)")
    p.add_argument("--radius", type=float, help="m, radius of the circle")
    p.add_argument("--speed", type=float, default=15.0, help="m/s (default 15)")
    p.add_argument("--k", type=float, help="1/s, fix the controller gain instead of rho_eq")
    p.add_argument("--rho-eq", type=float, help="fix rho_eq = 1 / sum(1/rho_i)")
    p.add_argument("--rho-max", type=float, default=formation.DEFAULT_RHO_MAX,
                   help=f"largest rho_i when rho_eq is free (default "
                        f"{formation.DEFAULT_RHO_MAX:g})")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    seps = [math.radians(x) for x in args.separations]
    try:
        d = formation.design(seps, speed_mps=args.speed, radius_m=args.radius, k=args.k,
                             rho_eq_value=args.rho_eq, rho_max=args.rho_max)
    except formation.FormationError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(d.as_dict()))
        return 0
    eq = formation.equilibrium(d.rho, d.d, d.speed_mps, d.k)
    print(f"n = {len(d.rho)}, d = {d.d}, V = {d.speed_mps:g} m/s, R = {d.radius_m:.3f} m, "
          f"k = {d.k:.6g} 1/s, rho_eq = {d.rho_eq:.6g}")
    print("agent  rho        separation (deg, check)  chord to next (m)")
    for i, (r, f, c) in enumerate(zip(d.rho, eq.separations_deg, eq.inter_agent_m,
                                      strict=True), start=1):
        print(f"{i:5d}  {r:<9.6f}  {f:10.4f}               {c:10.2f}")
    return 0
