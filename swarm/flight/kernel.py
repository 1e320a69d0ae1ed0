"""What every in-process flight shares: the step arithmetic and the paper law's turn rates.

`swarm simulate`, the sweeps' fast path (:mod:`swarm.flight.fast`) and the other laws' flights
(:mod:`swarm.flight.laws`) count steps, cut them into pieces between pursuit updates and
records, and turn by the OBC's own pursuit law, on arrays, here.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from obc import pursuit
from swarm.scenario.model import Scenario


def turn_rates(east_m: NDArray[np.float64], north_m: NDArray[np.float64],
               heading_rad: NDArray[np.float64], target_en_m: tuple[float, float],
               rho: NDArray[np.float64], k: float | NDArray[np.float64],
               sees_target: NDArray[np.bool_], vision_range_m: float | None,
               range_schedule_near_m: float | None, omega_max_radps: float | None
               ) -> NDArray[np.float64]:
    """Turn-rate commands (rad/s) from true positions and paper headings, last axis the agents.

    Works on (n,) arrays of one run and on (runs, n) arrays of many (`k` then (runs, 1)); the
    same arithmetic either way, so a batch of runs flies as each run alone does.
    """
    # the target's position and `k` as (0-d) arrays: obc.pursuit takes floats or arrays, not
    # both in one call, and a 0-d array broadcasts as the float would, to the same numbers
    tx, ty = np.asarray(target_en_m[0]), np.asarray(target_en_m[1])
    n = east_m.shape[-1]
    nxt = np.roll(np.arange(n), -1)
    phi_t = pursuit.bearing(pursuit.line_of_sight(east_m, north_m, tx, ty), heading_rad)
    phi_n = pursuit.bearing(pursuit.line_of_sight(east_m, north_m, east_m[..., nxt],
                                                  north_m[..., nxt]), heading_rad)
    ranged = vision_range_m is not None or range_schedule_near_m is not None
    range_m = np.hypot(east_m - tx, north_m - ty) if ranged else None
    sees = sees_target if range_m is None or vision_range_m is None \
        else sees_target & (range_m <= vision_range_m)
    rho_used = pursuit.effective_rho(rho, sees, range_m, range_schedule_near_m)
    phi_t = np.where(sees, phi_t, 0.0)
    return pursuit.pursuit_turn_rate(phi_t, phi_n, rho_used, np.asarray(k), omega_max_radps)


def pursuit_turn_rates(scn: Scenario, east_m: NDArray[np.float64], north_m: NDArray[np.float64],
                       heading_rad: NDArray[np.float64]) -> NDArray[np.float64]:
    """Turn-rate commands (rad/s) of every agent of `scn` from true positions."""
    a = scn.agents
    return turn_rates(east_m, north_m, heading_rad, scn.target_en_m, np.asarray(a.rho), a.k,
                      np.asarray(a.sees_target), scn.sim.vision_range_m,
                      a.range_schedule_near_m, a.omega_max_radps)


def chunks(total_steps: int, every_pursuit: int, every_record: int
           ) -> Iterator[tuple[int, int, bool]]:
    """The integration's pieces: (first step, number of steps, ends on a recorded sample).

    A piece starts where the pursuit law was just sampled or a sample was recorded, and the
    turn rate is held over it; the law is sampled at the start of a piece whose first step is
    a multiple of `every_pursuit`.
    """
    s = 0
    while s < total_steps:
        nxt = min((s // every_pursuit + 1) * every_pursuit,
                  (s // every_record + 1) * every_record, total_steps)
        yield s, nxt - s, nxt % every_record == 0 or nxt == total_steps
        s = nxt


def step_counts(scn: Scenario, duration_s: float) -> tuple[int, int, int]:
    """(total steps, steps per pursuit update, steps per recorded sample)."""
    step = scn.sim.step_s
    return (int(round(duration_s / step)),
            int(round(1.0 / (scn.control.pursuit_rate_hz * step))),
            int(round(1.0 / (scn.sim.record_rate_hz * step))))
