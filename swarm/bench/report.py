"""How `swarm bench` shows its results: table rows as they come, Markdown tables for
docs/performance.md, and a plot of cost against N. Reads the document built by
:mod:`swarm.bench.suite`; measures nothing.
"""

from __future__ import annotations

from typing import Any

from swarm.bench.document import BenchDoc, RigSection

HEADER = f"{'section':<10} {'N':>4}  result"
PLOT_FILE = "bench-scaling.png"


def _by_n(d: dict[str, Any]) -> list[tuple[int, Any]]:
    return sorted((int(k), v) for k, v in d.items())


def _cpu(e: dict[str, Any], nproc: int) -> str:
    c = e["cpu_cores_by_process"]
    return (f"CPU {e['cpu_cores']:.2f}/{nproc} cores: sim {c['sim']:.2f}, link {c['link']:.2f}, "
            f"OBCs {c['obcs']:.2f} ({c['obc_mean']:.3f} each), launcher {c['launcher']:.2f}"
            + (f"; OTHER LOAD {e['other_cores']:.2f} cores" if e["other_cores"] >= 0.1 else ""))


def _volume(e: dict[str, Any]) -> str:
    v = e.get("volume")
    if not v:
        return ""
    return (f"; disk {v['total_kb_per_uav_s']:.2f} KB per UAV-second (journals "
            f"{v['journal_kb_per_uav_s']:.2f}, growing {v['growing_kb_per_uav_s']:.2f})")


def _answer(e: dict[str, Any]) -> str:
    a = e.get("obc_answer_cpu")
    if not a:
        return ""
    return (f"; OBC CPU per answer {a['mean_us']:.0f} us (p99 {a['p99_us']:.0f}), "
            f"{100 * a['outside_core_share']:.0f} % outside the core")


def _pct(part: float, whole: float) -> str:
    return f"{100 * part / whole:.0f} %" if whole > 0 else "-"


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def row(section: str, key: str | None, entry: Any, doc: BenchDoc) -> str:
    """One line of the running table."""
    return f"{section:<10} {key or '-':>4}  {row_text(section, key, entry, doc)}"


def row_text(section: str, key: str | None, entry: Any, doc: BenchDoc) -> str:
    """What one line of the running table says about one result."""
    nproc = doc["machine"]["nproc"]
    if isinstance(entry, dict) and "error" in entry:
        text = f"ERROR: {entry['error']}"
    elif isinstance(entry, dict) and "skipped" in entry:
        text = f"skipped: {entry['skipped']}"
    elif section == "fdm":
        text = f"{entry:.3f} us per UAV-step (6-DOF RK4, 2 ms)"
    elif section == "jsbsim":
        text = f"{entry:.2f} us per step (JSBSim {doc['jsbsim']['aircraft']}, 2 ms)"
    elif section == "lockstep":
        e = entry
        f = e["cpu_ms_per_frame"]
        text = (f"RTF {e['rtf']:.2f}x ({e['sim_s']:g} s in {e['sim_wall_s']:.1f} s, "
                f"{e['wall_ms_per_frame']:.2f} ms/frame, timeouts {e['timeouts']}); "
                + _cpu(e, nproc) + f"; CPU ms per frame: sim {f['sim']:.2f}, link "
                f"{f['link']:.2f}, each OBC {f['obc_mean']:.3f}" + _volume(e) + _answer(e))
    elif section == "realtime":
        e = entry
        text = (f"lateness p50 {e['p50_ms']:.2f} ms, p99 {e['p99_ms']:.2f} ms, max "
                f"{e['max_ms']:.1f} ms; missed {e['missed_frames']}/{e['frames']} frames "
                f"over {e['sim_s']:g} s; " + _cpu(e, nproc) + _answer(e))
    elif section == "link":
        e = entry
        text = (f"{e['frames_delivered_per_s']:.0f} deliveries/s ({e['tx_requests_per_s']:.0f} "
                f"broadcasts/s, air time {100 * e['air_time_fraction']:.0f} %, delivered "
                f"{100 * e['delivery_ratio']:.0f} %, emulator CPU "
                f"{100 * e['emulator_cpu_fraction']:.0f} % of a core)")
    elif section == "obc_rss":
        e = entry
        text = (f"{e['rss_mb_max']:.1f} MB resident (largest of {e['n']} OBCs in flight; mean "
                f"{e['rss_mb_mean']:.1f}, peak {e['hwm_mb_max']:.1f}); sim "
                f"{e['sim_rss_mb']:.0f} MB, link {e['link_rss_mb']:.0f} MB")
    elif section == "sweep" and key is None:
        e = entry
        text = (f"{e['runs']} Table I runs in {e['dask_wall_s']:.1f} s on {e['workers']} Dask "
                f"workers ({e['sweep_unicycle_runs_per_s']:.1f} runs/s; process pool "
                f"{e['process_pool_wall_s']:.1f} s); swarm simulate once per run "
                f"{e['simulate_runs_per_s']:.2f} runs/s (x{e['speedup_vs_simulate']:.0f}), "
                f"simulate() {e['simulate_fn_runs_per_s']:.2f} runs/s "
                f"(x{e['speedup_vs_simulate_fn']:.0f})")
    elif section == "sweep" and key == "law":
        e = entry
        text = (f"{e['runs']} DCF runs of {e['duration_s']:g} s ({e['scenario']}, the generic "
                f"law path) in {e['wall_s']:.1f} s on {e['workers']} Dask workers "
                f"({e['sweep_law_runs_per_s']:.1f} runs/s)")
    elif section == "sweep" and key == "boundary":
        e = entry
        text = (f"{e['path']} boundary ({e['sweep']}, {e['steps']} steps, {e['runs_per_cell']} "
                f"runs per cell): bisection {e['search_runs']} runs in {e['search_cells']} "
                f"cells, crossing {_num(e['search_crossing'])} +- "
                f"{_num(e['search_halfwidth'])}; uniform grid {e['grid_runs']} runs in "
                f"{e['grid_cells']} cells, crossing {_num(e['grid_crossing'])} +- "
                f"{_num(e['grid_halfwidth'])}; at the search's precision a grid flies "
                f"{_num(e['grid_runs_equal_precision'])} runs")
    elif section == "sweep":
        e = entry
        text = (f"{e['runs']} rig runs of {e['sim_s']:g} s ({e['scenario']}) in "
                f"{e['wall_s']:.1f} s, CPU {100 * e['cpu_share']:.0f} % of the machine; a "
                f"{e['alone_sim_s']:g} s run alone {e['alone_wall_s']:.1f} s, as a sweep task "
                f"{e['as_sweep_task_wall_s']:.1f} s (engine overhead "
                f"{e['engine_overhead_per_run_s']:+.1f} s per run, "
                f"{e['engine_overhead_with_startup_s']:+.1f} s with the cluster's start)")
    elif section == "multihost" and key == "fit":
        s, li = entry["sim"], entry["link"]
        text = (f"one sim process serves {s['uavs_at_1x']} UAVs at 1x, {s['uavs_at_10x']} at "
                f"10x ({s['ms_per_frame_fixed']:.2f} ms + {s['ms_per_frame_per_uav']:.4f} ms "
                f"per UAV per frame); one radio network {li['uavs_at_1x']} at 1x, "
                f"{li['uavs_at_10x']} at 10x ({li['ms_per_frame_fixed']:.2f} ms + "
                f"{li['ms_per_frame_per_uav']:.4f} ms per UAV)")
    elif section == "multihost":
        e = entry
        per_host = "; ".join(
            f"{name} {h['uavs']} UAVs, {h['cores']:.2f} cores"
            + ("" if h["obc_cpu_s_per_uav_s"] is None else
               f", {1e3 * h['obc_cpu_s_per_uav_s']:.1f} ms CPU per UAV-second")
            for name, h in e["hosts"].items())
        text = (f"RTF {e['rtf']:.2f}x over two hosts; CPU per frame: sim "
                f"{e['sim_cpu_ms_per_frame']:.2f} ms, radio network "
                f"{e['link_cpu_ms_per_frame']:.2f} ms; {per_host}")
    else:
        text = str(entry)
    return text


def target_rows(doc: BenchDoc) -> list[str]:
    return [f"{'target':<10} {'':>4}  {'met   ' if t['met'] else 'MISSED'} {t['target']}: "
            f"{t['measured']:.3g} {t['unit']} (limit {t['limit']:g})"
            for t in doc.get("targets", [])]


def markdown(doc: BenchDoc) -> str:
    """The performance tables of docs/performance.md from a result document."""
    m = doc["machine"]
    nproc = m["nproc"]
    where = f"commit {m.get('commit') or '?'}" + (" with local changes" if m.get(
        "modified_files") else "")
    out = [f"Measured {m['date'][:10]} on {nproc} x {m['cpu_model']} (Python {m['python']}, "
           f"{where}, load average {m.get('load_avg_1m', 0.0):.2f} at the start)"
           + (" — QUICK MODE, not the full figures" if doc.get("quick") else "") + "."]
    for u in doc.get("updates", []):
        um = u["machine"]
        what = "; ".join(f"{s}" + (f" N = {', '.join(ns)}" if ns else "")
                         for s, ns in u.get("measured", {}).items())
        out.append(f"Measured again {um['date'][:10]} (commit {um.get('commit') or '?'}): "
                   f"{what}.")
    out.append("")
    fdm = doc.get("fdm_us_per_uav_step")
    if fdm:
        ns = _by_n(fdm)
        jsb = doc.get("jsbsim_us_per_step")
        out += ["| 6-DOF RK4, us per UAV-step (2 ms) | " + " | ".join(f"N = {n}" for n, _ in ns)
                + " | JSBSim c172x, us per step |",
                "|---" * (len(ns) + 2) + "|",
                "| | " + " | ".join(f"{v:.2f}" for _, v in ns)
                + f" | {'not installed' if jsb is None else f'{jsb:.1f}'} |", ""]
    lock = doc.get("lockstep")
    if lock:
        out += ["| lockstep N | RTF | wall ms/frame | CPU cores (of "
                f"{nproc}) | sim | link | OBCs (each) | launcher | other load | start-up s |",
                "|---:" * 10 + "|"]
        for n, e in _by_n(lock):
            c = e["cpu_cores_by_process"]
            out.append(f"| {n} | {e['rtf']:.2f}x | {e['wall_ms_per_frame']:.2f} | "
                       f"{e['cpu_cores']:.2f} | {c['sim']:.2f} | {c['link']:.2f} | "
                       f"{c['obcs']:.2f} ({c['obc_mean']:.3f}) | {c['launcher']:.2f} | "
                       f"{e['other_cores']:.2f} | {e['startup_s']:.1f} |")
        out.append("")
    if lock:
        out += ["| lockstep N | CPU ms per frame: sim | link | each OBC | kernel share: sim | "
                "each OBC | context switches per frame: sim | each OBC |", "|---:" * 8 + "|"]
        for n, e in _by_n(lock):
            f, sc, sw = e["cpu_ms_per_frame"], e["system_cores"], e["switches_per_frame"]
            c = e["cpu_cores_by_process"]
            out.append(f"| {n} | {f['sim']:.2f} | {f['link']:.2f} | {f['obc_mean']:.3f} | "
                       f"{_pct(sc['sim'], c['sim'])} | {_pct(sc['obc_mean'], c['obc_mean'])} | "
                       f"{sw['sim']:.1f} | {sw['obc_mean']:.1f} |")
        out.append("")
    answers = [(mode, n, e["obc_answer_cpu"]) for mode, sec in (("lockstep", lock),
                                                                 ("realtime", doc.get("realtime")))
               for n, e in _by_n(sec or {}) if e.get("obc_answer_cpu")]
    if answers:
        out += ["| OBC CPU per answer | N | mean us | p99 us (worst OBC) | the core's mean us | "
                "outside the core |", "|---|---:|---:|---:|---:|---:|"]
        for mode, n, a in answers:
            out.append(f"| {mode} | {n} | {a['mean_us']:.0f} | {a['p99_us']:.0f} | "
                       f"{a['core_mean_us']:.0f} | {100 * a['outside_core_share']:.0f} % |")
        out.append("")
    if lock and all("volume" in e for e in lock.values()):
        out += ["| lockstep N | run directory, KB per UAV-second | journals | journals + truth "
                "| the rest (plots, JSON, logs), KB |", "|---:" * 5 + "|"]
        for n, e in _by_n(lock):
            v = e["volume"]
            out.append(f"| {n} | {v['total_kb_per_uav_s']:.2f} | {v['journal_kb_per_uav_s']:.2f}"
                       f" | {v['growing_kb_per_uav_s']:.2f} | {v['other_bytes'] / 1e3:.0f} |")
        out.append("")
    real = doc.get("realtime")
    if real:
        out += ["| realtime N | flown s | lateness p50 ms | p99 ms | max ms | missed frames | "
                f"CPU cores (of {nproc}) | sim | OBCs | other load |", "|---:" * 10 + "|"]
        for n, e in _by_n(real):
            c = e["cpu_cores_by_process"]
            out.append(f"| {n} | {e['sim_s']:g} | {e['p50_ms']:.2f} | {e['p99_ms']:.2f} | "
                       f"{e['max_ms']:.1f} | {e['missed_frames']} / {e['frames']} | "
                       f"{e['cpu_cores']:.2f} | {c['sim']:.2f} | {c['obcs']:.2f} | "
                       f"{e['other_cores']:.2f} |")
        out.append("")
    rows = []
    if "link" in doc:
        lk = doc["link"]
        rows.append(f"| radio network, {lk['n_radios']} radios at {lk['rate_hz']:g} Hz x "
                    f"{lk['payload_bytes']} B | {lk['frames_delivered_per_s']:.0f} deliveries/s "
                    f"(air time {100 * lk['air_time_fraction']:.0f} %, emulator "
                    f"{100 * lk['emulator_cpu_fraction']:.0f} % of a core) |")
    if "obc_memory" in doc:
        om = doc["obc_memory"]
        rows.append(f"| OBC process, resident | {om['rss_mb_max']:.1f} MB (peak "
                    f"{om['hwm_mb_max']:.1f} MB) |")
    if "sweep" in doc:
        rows.append(f"| sweep, unicycle fast path | {row_text('sweep', None, doc['sweep'], doc)} |")
    if "sweep_law" in doc:
        rows.append(f"| sweep, another law (DCF) | "
                    f"{row_text('sweep', 'law', doc['sweep_law'], doc)} |")
    if "sweep_boundary" in doc:
        rows.append(f"| sweep, boundary search | "
                    f"{row_text('sweep', 'boundary', doc['sweep_boundary'], doc)} |")
    if "rig_sweep" in doc:
        rows.append(f"| sweep, rig runs | {row_text('sweep', 'rig', doc['rig_sweep'], doc)} |")
    if rows:
        out += ["| other | |", "|---|---|", *rows, ""]
    out += _multihost_tables(doc.get("multihost"))
    tg = doc.get("targets")
    if tg:
        out += ["| target | measured | met |", "|---|---:|:---:|"]
        out += [f"| {t['target']} | {t['measured']:.3g} {t['unit']} | "
                f"{'yes' if t['met'] else '**no**'} |" for t in tg]
        out.append("")
    return "\n".join(out)


def _multihost_tables(mh: dict[str, Any] | None) -> list[str]:
    """The swarm spread over two namespace hosts (section multihost), and the fit."""
    if not mh or "runs" not in mh:
        return []
    out = [f"| N over two hosts (lockstep, {mh['sim_s']:g} s) | RTF | sim, CPU ms per frame | "
           "radio network, CPU ms per frame | an OBC, CPU ms per UAV-second (hostA / hostB) |",
           "|---:|---:|---:|---:|---:|"]
    for n, r in sorted(mh["runs"].items(), key=lambda kv: int(kv[0])):
        if "error" in r:
            out.append(f"| {n} | not measured: {r['error'].split(': ', 1)[-1][:120]} | | | |")
            continue
        per = " / ".join("-" if h["obc_cpu_s_per_uav_s"] is None
                         else f"{1e3 * h['obc_cpu_s_per_uav_s']:.1f}"
                         for h in r["hosts"].values())
        out.append(f"| {n} | {r['rtf']:.2f} x | {r['sim_cpu_ms_per_frame']:.2f} | "
                   f"{r['link_cpu_ms_per_frame']:.2f} | {per} |")
    out.append("")
    fit = mh.get("capacity") or {}
    if fit:
        out += ["| one process on a core of its own serves | at 1x | at 10x | cost per frame |",
                "|---|---:|---:|---|"]
        for name, key in (("sim", "sim"), ("radio network", "link")):
            f = fit[key]
            out.append(f"| {name} | {f['uavs_at_1x']} UAVs | {f['uavs_at_10x']} UAVs | "
                       f"{f['ms_per_frame_fixed']:.2f} ms + {f['ms_per_frame_per_uav']:.4f} ms "
                       "per UAV |")
        out.append("")
    return out


def _legend(ax: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend()


def plot(doc: BenchDoc, path: str) -> None:
    """Cost against N: the kernel, lockstep wall time per frame and its CPU split, lateness."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    ax = axes[0][0]
    fdm = _by_n(doc.get("fdm_us_per_uav_step", {}))
    if fdm:
        ax.plot([n for n, _ in fdm], [v for _, v in fdm], "o-", label="6-DOF RK4 (numba)")
    if doc.get("jsbsim_us_per_step"):
        ax.axhline(doc["jsbsim_us_per_step"], color="C3", ls="--", label="JSBSim c172x")
    ax.set(xscale="log", yscale="log", xlabel="N (UAVs)", ylabel="us per UAV per 2 ms step",
           title="Flight dynamics kernel")
    _legend(ax)
    lock = _by_n(doc.get("lockstep", {}))
    ax = axes[0][1]
    if lock:
        ns = [n for n, _ in lock]
        ax.plot(ns, [e["wall_ms_per_frame"] for _, e in lock], "o-", label="measured")
        ax.axhline(1e3 / 50.0, color="C3", ls="--", label="real time (20 ms frame)")
        ax.axhline(1e3 / 50.0 / 20.0, color="C2", ls=":", label="20x real time")
    ax.set(xscale="log", yscale="log", xlabel="N (UAVs)", ylabel="wall ms per 20 ms frame",
           title="Lockstep, whole rig (radios on)")
    _legend(ax)
    ax = axes[1][0]
    if lock:
        labels = [str(n) for n, _ in lock]
        bottom = [0.0] * len(lock)
        parts = [(p, [e["cpu_cores_by_process"][p] for _, e in lock])
                 for p in ("sim", "link", "obcs", "launcher")]
        parts.append(("other load", [e["other_cores"] for _, e in lock]))
        for part, vals in parts:
            ax.bar(labels, vals, bottom=bottom, label=part,
                   **({"color": "0.8", "hatch": "//"} if part == "other load" else {}))
            bottom = [b + v for b, v in zip(bottom, vals, strict=True)]
        ax.axhline(doc["machine"]["nproc"], color="k", ls="--", lw=0.8)
    ax.set(xlabel="N (UAVs)", ylabel="cores busy", title="Lockstep: where the CPU goes")
    _legend(ax)
    ax = axes[1][1]
    real = _by_n(doc.get("realtime", {}))
    if real:
        ns = [n for n, _ in real]
        ax.plot(ns, [e["p50_ms"] for _, e in real], "o-", label="p50")
        ax.plot(ns, [e["p99_ms"] for _, e in real], "s-", label="p99")
        ax.axhline(2.0, color="C3", ls="--", label="2 ms target")
    ax.set(xscale="log", yscale="log", xlabel="N (UAVs)", ylabel="sensor frame lateness (ms)",
           title="Realtime")
    _legend(ax)
    m = doc["machine"]
    fig.suptitle(f"swarm bench{' --quick' if doc.get('quick') else ''}: {m['nproc']} x "
                 f"{m['cpu_model']}, {m['date'][:10]}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def rows(doc: BenchDoc) -> list[str]:
    """Every row of a finished document, in the order the suite measures them."""
    out = [row("fdm", n, v, doc) for n, v in _by_n_str(doc.get("fdm_us_per_uav_step", {}))]
    if "jsbsim" in doc:
        out.append(row("jsbsim", None, doc["jsbsim_us_per_step"], doc))
    rig_sections: tuple[RigSection, ...] = ("lockstep", "realtime")
    for section in rig_sections:
        out += [row(section, n, e, doc) for n, e in _by_n_str(doc.get(section, {}))]
    if "link" in doc:
        out.append(row("link", str(doc["link"]["n_radios"]), doc["link"], doc))
    if "obc_memory" in doc:
        out.append(row("obc_rss", str(doc["obc_memory"]["n"]), doc["obc_memory"], doc))
    if "sweep" in doc:
        out.append(row("sweep", None, doc["sweep"], doc))
    if "sweep_law" in doc:
        out.append(row("sweep", "law", doc["sweep_law"], doc))
    if "sweep_boundary" in doc:
        out.append(row("sweep", "boundary", doc["sweep_boundary"], doc))
    if "rig_sweep" in doc:
        out.append(row("sweep", "rig", doc["rig_sweep"], doc))
    out += [row(e["section"], e["n"], {"error": e["error"]}, doc) for e in doc.get("errors", [])]
    return out


def _by_n_str(d: dict[str, Any]) -> list[tuple[str, Any]]:
    return [(str(n), v) for n, v in _by_n(d)]
