"""A run directory: what a run wrote, and the summary and plots made from it."""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from obc import provenance
from swarm.runs import modes
from swarm.runs import realtime
from swarm.runs import report
from swarm.runs.summarydoc import Journal, RunInfo, Summary, SummaryExtra, Tuned
from swarm.runs.trajectory import Trajectory
from swarm.scenario.model import Scenario, link_to_dict

SCENARIO_FILE = "scenario.yaml"
SUMMARY_FILE = "summary.json"
TRUTH_FILE = "truth.csv"
TRAJECTORY_PLOT = "trajectory.png"
RADIUS_PLOT = "radius.png"
RUN_FILE = "run.json"  # how the launcher ran it: mode, wall time, processes, restarts
SIM_RESULT_FILE = "sim-result.json"  # the sim's counters at exit
EVENTS_FILE = "events.json"  # supervision events
LINK_STATS_FILE = "link-stats.json"


def default_dir(scn: Scenario, kind: str) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{scn.name}-{kind}-{stamp}"


def prepare(out: Path, scn: Scenario) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    (out / SCENARIO_FILE).write_text(
        "# the scenario as resolved (defaults filled in) from " + scn.source + "\n"
        + yaml.safe_dump(scn.to_dict(), sort_keys=False), encoding="utf-8")
    return out


class RunDirError(ValueError):
    """A run directory that cannot be reported on; the message says what is missing."""


class RunDirWriteError(OSError):
    """A file of the run directory that cannot be written (a full disk); the message names it
    and says why. Files are replaced atomically, so the old one (if any) is still whole."""

    def __init__(self, path: Path, exc: OSError, summary: Summary) -> None:
        super().__init__(f"cannot write {path}: {exc.strerror or exc}")
        self.summary = summary  # what could not be written

    def __str__(self) -> str:
        return str(self.args[0])


def _atomically(path: Path, write: Callable[[str], object]) -> None:
    """`write(tmp)` then rename over `path`: readers see the old file or the new one."""
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")  # matplotlib goes by the suffix
    try:
        write(str(tmp))
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):  # never written, or as gone: the error is raised
            tmp.unlink()
        raise


def law_prediction(scn: Scenario) -> report.LawPrediction | None:
    """The scenario's law and its predicted formation, or None for the paper's law (whose
    analytic formation the report computes for the winding the swarm settles into)."""
    from obc.laws import registry
    from obc.paramdefs import param_specs
    from swarm.scenario.wiring import param_defaults

    name = scn.control.law
    if name == registry.DEFAULT:
        return None
    law = registry.load(name)
    own = {s.name for s in law.params}
    params = [{s.name: s.default for s in param_specs(scn.model, param_defaults(scn, uav), name)
               if s.name in own} for uav in range(1, scn.n + 1)]
    return report.LawPrediction(name, params, law.predicted(scn.n, list(params)))


def write_summary(out: Path, scn: Scenario, traj: Trajectory,
                  extra: SummaryExtra | None = None,
                  mode_timelines: list[modes.Timeline] | None = None, *,
                  modes_by_design: bool = True, plots: bool = True) -> Summary:
    """summary.json and the plots from a trajectory; returns the summary. RunDirWriteError
    (with the summary) when one of them cannot be written.

    `extra`: more blocks of the summary (``provenance`` defaults to this process's).
    `plots`: also draw trajectory.png and radius.png (a second or so: matplotlib).
    `mode_timelines`: each UAV's pursuit modes (from its journals); None: the in-process
    model's, by design (:func:`swarm.runs.modes.by_design`), or unknown with `modes_by_design`
    false (no mode shares, no mode check).
    """
    a = scn.agents
    # what made the run: this process, unless `extra` says (a run directory's run.json)
    extra = {"provenance": provenance.current().to_dict(), **(extra or SummaryExtra())}
    if mode_timelines is None and modes_by_design:
        mode_timelines = modes.by_design(scn, traj)
    s = report.summary(scn.name, scn.model, traj, scn.target_en_m, list(a.rho), a.k,
                       a.speed_mps, float(traj.time_s[-1]), extra, mode_timelines,
                       tuple(a.sees_target), law_prediction(scn))
    text = json.dumps(s, indent=2) + "\n"
    target = out / SUMMARY_FILE
    try:
        _atomically(target, lambda p: Path(p).write_text(text, encoding="utf-8"))
        if not plots:
            return s
        target = out / TRAJECTORY_PLOT
        _atomically(target, lambda p: report.plot_trajectories(traj, scn.target_en_m, s, p))
        target = out / RADIUS_PLOT
        _atomically(target, lambda p: report.plot_radius(traj, scn.target_en_m, s, p))
    except OSError as exc:
        raise RunDirWriteError(target, exc, s) from None
    return s


def _json_or_none(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _run_info(path: Path) -> RunInfo | None:
    """run.json, None when there is none that is a JSON object (the run was killed)."""
    info: RunInfo | None = _json_or_none(path)
    return info if isinstance(info, dict) else None


def summarize(out: Path, scn: Scenario, *, plots: bool = True) -> Summary:
    """summary.json and (with `plots`) the plots from a run directory's logs (also of a
    killed run)."""
    from swarm.runs.trajectory import TruthFileError, read_truth

    try:
        traj = read_truth(out / TRUTH_FILE, scn.n)
    except TruthFileError as exc:
        raise RunDirError(f"no usable ground truth: {exc}") from None
    if len(traj) < 2:
        raise RunDirError(f"{out / TRUTH_FILE}: fewer than two complete samples")
    extra: SummaryExtra = {}
    run_info = _run_info(out / RUN_FILE)
    if run_info is not None:
        extra.update(run_info)
    else:
        extra["interrupted"] = True  # the launcher never finished: the run was killed
    events = _json_or_none(out / EVENTS_FILE)
    if isinstance(events, list) and not any(e.get("event") == "law-error" for e in events
                                            if isinstance(e, dict)):
        errors = modes.law_errors(out, scn.n)
        if errors:  # what the OBCs journaled joins what the launcher saw, once
            events = events + errors
            _atomically(out / EVENTS_FILE, lambda p: Path(p).write_text(
                json.dumps(events, indent=1), encoding="utf-8"))
    extra["supervision"] = {
        "restarts": run_info.get("restarts", {}) if run_info is not None else {},
        "events": events if isinstance(events, list) else [],
    }
    extra.pop("restarts", None)
    sim_result = _json_or_none(out / SIM_RESULT_FILE)
    if sim_result is not None:
        extra["sim"] = sim_result
    extra.setdefault("provenance", None)  # the run's, not this process's: unknown before runs said
    counters = sim_result.get("counters") if isinstance(sim_result, dict) else None
    extra["realtime"] = realtime.judge(extra.get("mode") == "lockstep", counters, scn.n,
                                       extra.pop("steal_share", None)).to_dict()
    link_stats = _json_or_none(out / LINK_STATS_FILE)
    if link_stats is not None:
        extra["link"] = link_stats
    scn, tuned = tuned_gains(out, scn)
    if tuned:
        extra["tuned"] = tuned
    journals = journal_integrity(out)
    if journals:
        extra["journals"] = journals
    from swarm.scenario.wiring import radio_plan

    # the radios the run flew with: the scenario's `link:` section, defaults filled in
    extra["link_settings"] = link_to_dict(scn.link)
    extra["radio_plan"] = radio_plan(scn).to_dict()
    # without journals the shares are unknown (None), not "all pursuit"
    return write_summary(out, scn, traj, extra, modes.from_journals(out, scn.n),
                         modes_by_design=False, plots=plots)


def journal_integrity(out: Path) -> dict[str, Journal]:
    """Per journal of the run (``uav-2``, ``uav-2.r1``): ``status`` (intact, cut short,
    damaged, unreadable), ``records`` read and ``detail`` (one line). Checked by its CRCs, not
    replayed (swarm replay does that)."""
    from obc import journal

    found: dict[str, Journal] = {}
    folder = out / "journal"
    for path in sorted(folder.glob("uav-*.journal")) if folder.is_dir() else ():
        name = path.name.removesuffix(".journal")
        try:
            jr = journal.read(path, records=False)
        except journal.JournalError as exc:
            found[name] = {"status": "unreadable", "records": 0, "detail": str(exc)}
            continue
        found[name] = {"status": jr.status, "records": jr.count, "detail": jr.integrity()}
    return found


def tuned_gains(out: Path, scn: Scenario) -> tuple[Scenario, dict[str, dict[str, Tuned]]]:
    """The scenario with the pursuit gains in force at the end (tuned live, persisted by the
    OBCs in params/), and per UAV each parameter that differs from the scenario's value:
    ``{"3": {"PUR_RHO": {"scenario": 0.5, "final": 0.4}}}``. The analytic block is then the
    equilibrium of the final gains (when every UAV ends with the same k), or for another law
    its prediction from the final values of the parameters tuned."""
    import dataclasses
    import math

    from obc.laws import registry
    from obc.paramdefs import param_specs
    from obc.params import read_values
    from swarm.runlayout import RunLayout
    from swarm.scenario.wiring import param_defaults

    layout = RunLayout(out)
    rho = list(scn.agents.rho)
    ks = [scn.agents.k] * scn.n
    tuned: dict[str, dict[str, Tuned]] = {}
    finals: list[dict[str, float]] = []  # per UAV, every parameter's value at the end
    for uav in range(1, scn.n + 1):
        values, _ = read_values(layout.params(uav))
        defaults = {s.name: s.default for s in param_specs(scn.model, param_defaults(scn, uav),
                                                                 scn.control.law)}
        finals.append(defaults | {n: float(v) for n, v in values.items() if n in defaults})
        if not values:
            continue
        changed: dict[str, Tuned] = {name: {"scenario": defaults[name], "final": float(v)}
                   for name, v in values.items() if name in defaults
                   and not math.isclose(float(v), defaults[name], rel_tol=1e-6, abs_tol=1e-9)}
        if changed:
            tuned[str(uav)] = changed
        rho[uav - 1] = float(values.get("PUR_RHO", rho[uav - 1]))
        ks[uav - 1] = float(values.get("PUR_K", ks[uav - 1]))
    if not tuned:
        return scn, {}
    k = ks[0] if all(math.isclose(x, ks[0], rel_tol=1e-6) for x in ks) else scn.agents.k
    agents = dataclasses.replace(scn.agents, rho=tuple(rho), k=k)
    control = scn.control
    if control.law != registry.DEFAULT:  # another law predicts from its control.params
        names = {name for changed in tuned.values() for name in changed}
        control = dataclasses.replace(control, params=control.params | {
            name: tuple(f[name] for f in finals) for name in sorted(names)})
    return dataclasses.replace(scn, agents=agents, control=control), tuned
