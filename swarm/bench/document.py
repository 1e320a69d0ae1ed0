"""The shape of `swarm bench`'s result document (``docs/bench.json``), as typed dictionaries.

The document is JSON that is kept and updated (``--update``), so it stays a plain dictionary,
written in the order it is filled; the types let mypy check the keys its writer
(:mod:`swarm.bench.suite`) and readers (:mod:`swarm.bench.report`, the command) use. Dicts keyed
by N use the decimal string of N. A section's own figures (a rig run's, the sweeps', the radio
network's) are the dictionaries their modules build.
"""

from __future__ import annotations

from typing import Any, Literal, TypedDict

RigSection = Literal["lockstep", "realtime"]  # the sections of whole-rig runs, keyed by N


class BenchError(TypedDict):
    section: str
    n: str | None  # the N (or sub-section) that failed; None for a section without
    error: str


class Target(TypedDict):
    target: str
    measured: float
    limit: float
    unit: str
    met: bool


class Update(TypedDict, total=False):
    machine: dict[str, Any]  # suite.machine()
    plan: dict[str, Any]  # the Plan of the update
    measured: dict[str, list[str]]  # by section, the N measured again


class Jsbsim(TypedDict):
    aircraft: str
    dt_s: float
    steps: int


class ObcMemory(TypedDict):
    n: int
    mode: str
    sim_s: float
    rss_mb_max: float
    rss_mb_mean: float
    hwm_mb_max: float
    sim_rss_mb: float
    link_rss_mb: float


class LockstepScaling(TypedDict):
    wall_ms_per_frame: dict[str, float]
    fit_fixed_ms_per_frame: float
    fit_ms_per_uav_per_frame: float
    fit_n_at_rtf_1: float | None  # None: the cost does not grow with N


class BenchDoc(TypedDict, total=False):
    """The whole document; a section not measured has no key."""

    machine: dict[str, Any]  # what it was measured on (suite.machine())
    quick: bool
    plan: dict[str, Any]
    notes: list[str]
    errors: list[BenchError]
    updates: list[Update]
    fdm_us_per_uav_step: dict[str, float]
    jsbsim_us_per_step: float | None  # None: jsbsim is not installed
    jsbsim: Jsbsim
    lockstep: dict[str, dict[str, Any]]  # suite.rig_entry() by N
    lockstep_rtf: dict[str, float]
    volume_kb_per_uav_s: dict[str, float]
    realtime: dict[str, dict[str, Any]]
    link_deliveries_per_s: float
    link: dict[str, Any]  # link.bench.bench_link()
    obc_rss_mb: float
    obc_memory: ObcMemory
    sweep: dict[str, Any]  # swarm.bench.sweep.unicycle()
    sweep_unicycle_runs_per_s: float
    simulate_runs_per_s: float
    sweep_law: dict[str, Any]
    sweep_law_runs_per_s: float
    sweep_boundary: dict[str, Any]
    rig_sweep: dict[str, Any]
    multihost: dict[str, Any]  # swarm.bench.multihost.measure(), or {"skipped": why}
    elapsed_s: float
    fdm_speedup_vs_jsbsim: dict[str, float]
    lockstep_scaling: LockstepScaling
    targets: list[Target]
