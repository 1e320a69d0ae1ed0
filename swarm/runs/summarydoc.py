"""The shape of ``summary.json`` and ``run.json``, as typed dictionaries.

They are JSON documents that other tools read by their key names, so they stay plain
dictionaries (written with ``json.dumps`` in the order they are built); the types let mypy
check every key their writers (:mod:`swarm.runs.report`, :mod:`swarm.runs.rundir`, the
launcher) and readers (reports, sweeps, benchmarks, the commands) use. Light (standard library
only) so that any room above ``swarm/runs/`` may import it.
"""

from __future__ import annotations

from typing import Any, NotRequired, TypedDict


class PaperAnalytic(TypedDict):
    """The paper's equilibrium for the measured winding number d."""

    d: int
    separations_deg: list[float]
    radius_m: float
    phi_eq_deg: float
    rho_eq: float
    inter_agent_m: list[float]


class LawAnalytic(TypedDict):
    """What another control law predicts (``Law.predicted``)."""

    law: str
    d: int | None
    separations_deg: list[float] | None  # None: the law predicts the radius only
    radius_m: float


Analytic = PaperAnalytic | LawAnalytic


class Measured(TypedDict):
    """The formation over the trailing window (:func:`swarm.runs.report.analyse`), and the
    closest approach of two UAVs over the run (:mod:`swarm.runs.closest`)."""

    d: int
    separations_deg: list[float]
    radius_m: list[float]  # one per agent
    settled: bool
    settling_time_s: float | None
    window_s: float
    radius_std_m: list[float]
    separation_std_deg: list[float]
    radius_drift_frac: list[float]
    separation_drift_deg: list[float]
    radius_error_m: NotRequired[list[float]]  # with an analytic radius
    separation_error_deg: NotRequired[list[float]]  # with analytic separations
    mode_share: NotRequired[list[dict[str, float]]]  # per UAV, with the modes known
    fallback_share: NotRequired[list[float]]
    unsettled_reason: NotRequired[str]
    min_distance_m: NotRequired[float]  # the closest approach: added by report.summary
    min_distance_time_s: NotRequired[float]
    min_distance_3d_m: NotRequired[float]
    min_distance_3d_time_s: NotRequired[float]


class Analysis(TypedDict):
    """The `analytic` and `measured` blocks: what a sweep's row is computed from."""

    analytic: Analytic | None  # None: no equilibrium (or prediction) for this run
    measured: Measured


class Gains(TypedDict):
    rho: list[float]
    k: float
    speed_mps: float


class LawBlock(TypedDict):
    name: str
    params: list[dict[str, float]]  # per UAV, the law's own parameters


class Supervision(TypedDict):
    restarts: dict[str, int]  # by process name
    events: list[dict[str, Any]]  # the launcher's supervision events (events.json)


class Journal(TypedDict):
    status: str  # intact, cut short, damaged, unreadable
    records: int
    detail: str


class Tuned(TypedDict):
    scenario: float
    final: float


class Realtime(TypedDict):
    """Whether a realtime run held real time (:class:`swarm.runs.realtime.Verdict`)."""

    held: bool | None  # None: the question does not arise (lockstep) or has no answer
    missed_frames: int | None
    late_answer_share: float | None
    steal_share: float | None
    reason: str


class SweepOrigin(TypedDict):
    dir: str
    run_id: str


class RunInfo(TypedDict, total=False):
    """``run.json``: how the launcher ran a run. :func:`swarm.runs.rundir.summarize` copies it
    into the summary, moving `restarts` into `supervision` and `steal_share` into `realtime`."""

    mode: str  # lockstep, or realtime xF
    provenance: dict[str, Any] | None  # obc.provenance.Provenance.to_dict(); None: unknown
    steal_share: float | None
    wall_time_s: float
    processes: dict[str, dict[str, Any]]  # by name: pid, exit_code, where it ran
    restarts: dict[str, int]
    interrupted: bool
    write_failed: str  # the file the run could not write, when one stopped it


class SummaryExtra(RunInfo, total=False):
    """The blocks a summary has beyond the analysis: run.json's, and what the run directory
    holds (a rig run's), or what the command that made it says (`wall_time_s`, `sweep`)."""

    supervision: Supervision
    sim: dict[str, Any]  # sim-result.json as the sim wrote it
    realtime: Realtime
    link: dict[str, Any]  # link-stats.json as the radio network wrote it
    tuned: dict[str, dict[str, Tuned]]  # by UAV, then parameter
    journals: dict[str, Journal]  # by journal name (uav-2, uav-2.r1)
    link_settings: dict[str, object]  # the scenario's link: section, defaults filled in
    radio_plan: dict[str, Any]
    sweep: SweepOrigin  # the sweep run this is a rerun of


class Summary(SummaryExtra):
    """``summary.json``: these keys first (as :func:`swarm.runs.report.summary` builds it),
    then the extra blocks."""

    scenario: str
    model: str
    n: int
    duration_s: float
    analytic: Analytic | None
    measured: Measured
    gains: NotRequired[Gains]  # the paper's law
    law: NotRequired[LawBlock]  # another law
