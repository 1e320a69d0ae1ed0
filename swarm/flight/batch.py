"""Runs flown in batches in one process: which runs fly together, and the row each one gives.

The paper's law in calm air takes the closed-form fast path (:mod:`swarm.flight.fast`); any
other law, or wind, :mod:`swarm.flight.laws`. The sweeps group their unicycle runs by
:func:`batch_key` and take :func:`rows`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarm.flight import fast
from swarm.flight import laws as lawflight
from swarm.flight.metrics import Metrics, unicycle_metrics
from swarm.runs import modes, report
from swarm.runs.closest import closest_columns
from swarm.runs.rundir import law_prediction
from swarm.scenario.model import Scenario


def batch_key(scn: Scenario) -> tuple[object, ...]:
    """What every run of one batch must share."""
    common = fast.batch_key(scn)
    if lawflight.calm_paper_law(scn):
        return common
    return (*common, scn.sim.vision_ranging, *lawflight.batch_key(scn))


def rows(scns: Sequence[Scenario]) -> list[Metrics]:
    """The formation columns of every run: what `swarm simulate` would report for each (the
    same analysis, with the modes the in-process model flies by design)."""
    flown = fast.fly(scns) if lawflight.calm_paper_law(scns[0]) else lawflight.fly(scns)
    altitude_m = np.array([s.agents.altitude_m for s in scns])  # (runs, n): constant in flight
    closest = closest_columns(flown.time_s, flown.east_m, flown.north_m, altitude_m)
    out = []
    for r, scn in enumerate(scns):
        traj = fast.trajectory(flown, r, scn)
        a = scn.agents
        analysis = report.analyse(traj, scn.target_en_m, list(a.rho), a.k, a.speed_mps,
                                  modes.by_design(scn, traj), tuple(a.sees_target),
                                  law_prediction(scn))
        out.append(unicycle_metrics(traj, analysis, {k: v[r] for k, v in closest.items()}))
    return out
