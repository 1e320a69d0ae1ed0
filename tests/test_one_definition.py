"""One definition per fact: what two places need is written once and imported
(docs/CONVENTIONS.md, "One definition per fact").

Each test checks one fact two ways: the places that use it agree (behaviour), and the source
holds it once (a second copy would be free to drift). The source checks read the packages'
own files, so a copy that comes back fails here with the file that holds it.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import json
import re
import shutil
import typing
from pathlib import Path

import pytest
from test_gcs_view import Uav

from groundstation import swarmstate, view
from groundstation.swarmstate import Geometry, SwarmState
from groundstation.web import snapshot
from link import channel as radio_channel
from link.config import LinkConfig
from link.network import Network
from obc import formation
from obc.config import ObcConfig
from obc.core import ObcCore
from obc.journal import Channel, JournalWriter, Kind
from obc.laws.base import LawInputs, OwnState, TargetInfo
from obc.laws.cyclic_pursuit import CyclicPursuit
from obc.paramdefs import OBC_PARAMS
from sim.config import SimConfig, WindSettings
from swarm.commands import design as design_cmd
from swarm.commands import gcs as gcs_cmd
from swarm.runs import modes as swarm_modes
from swarm.runs import recorded
from swarm.scenario import model as scenario
from swarm.scenario.altitude_section import DEFAULT_ALTITUDE_M
from wire import geo, modes
from wire.settings import declared

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("wire", "sim", "obc", "link", "swarm", "groundstation")
GOLDEN = ROOT / "tests" / "golden" / "sixdof-3"


def _sources() -> dict[str, str]:
    return {str(p.relative_to(ROOT)): p.read_text(encoding="utf-8")
            for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _holding(pattern: str) -> list[str]:
    rx = re.compile(pattern)
    return [name for name, text in _sources().items() if rx.search(text)]


# -- pursuit modes ---------------------------------------------------------------------------------

def test_the_ground_station_names_each_mode_as_the_obc_does() -> None:
    for name, number in modes.CUSTOM_MODE.items():
        assert swarmstate.mode_name(number) == name
    assert swarmstate.mode_name(None) == "-"
    state = SwarmState(Geometry(geo.GeoOrigin(47.0, 8.0, 400.0), (0.0, 0.0), 15.0))
    state.update(Uav(1).heartbeat(modes.CUSTOM_MODE["target-only"]), "udp", 0.0)
    (row,) = view.table(state, 0.0)[1:]
    assert row.split()[1] == "target-only"  # the whole name fits its column
    assert set(snapshot.FALLBACK_MODES.values()) == set(modes.FALLBACK_MODES)
    assert swarm_modes.FALLBACK_MODES is modes.FALLBACK_MODES


def test_every_mode_the_law_reports_is_on_the_wire_table() -> None:
    law = CyclicPursuit()
    params = {s.name: s.default for s in law.params}
    own = OwnState(0.0, 0.0, 100.0, 0.0, 15.0, 0.0)
    seen = {law.update(LawInputs(10.0, 1, 3, own, target, ()), params, None)[0].mode
            for target in (TargetInfo(1.0, 0.0), TargetInfo())}
    assert seen == {"target-only", "hold"}
    assert seen <= set(modes.CUSTOM_MODE)
    assert _holding(r'"target-only"') == ["wire/modes.py"]
    assert _holding(r'(?<![\w-])"target"\s*(if|else)') == []  # no renamed copy


def test_mode_events_are_read_from_journals_by_one_reader(tmp_path: Path) -> None:
    """swarm.runs.modes (reports) and swarm.runs.recorded (the web page's playback) read the
    same mode changes, and an event record that decodes to something else than an object (or a mode
    event without its fields) is skipped by both, not a crash of either."""
    run = tmp_path / "run"
    shutil.copytree(GOLDEN, run)
    path = run / "journal" / "uav-1.journal"
    from obc import journal

    kept = journal.read(path)
    w = JournalWriter(path, kept.header)
    for r in kept.records:
        w.add(r.kind, r.channel, r.time_us, r.payload)
    t_us = kept.records[-1].time_us
    w.add(Kind.EVENT, Channel.NONE, t_us, b"[1, 2]")  # JSON, but no event object
    w.event(t_us, {"event": "mode", "mode": "hold"})  # no "t", no "previous"
    w.flush()
    w.close()
    scn = scenario.load(run / "scenario.yaml")
    timelines = swarm_modes.from_journals(run, scn.n)
    assert timelines is not None
    assert timelines[0][-1] == (pytest.approx(t_us * 1e-6), "hold")
    rec = recorded.load(run, scn)
    by_number = [[(t, modes.MODE_BY_CUSTOM[m]) for t, m in uav] for uav in rec.modes]
    assert by_number == timelines  # init from each journal's first record included
    assert any(e["text"] == "mode None -> hold" for e in rec.events)


# -- the default home point ------------------------------------------------------------------------

def test_the_default_home_point_is_written_once() -> None:
    home = geo.DEFAULT_HOME
    s = SimConfig(1, "unicycle", 1.0, [[0, 0, 0]], 15.0, (100.0,), [0, 0], [True])
    assert (s.home_lat_deg, s.home_lon_deg, s.home_alt_m) == (home.lat_deg, home.lon_deg,
                                                             home.alt_m)
    o = ObcConfig(1, 1)
    assert (o.home_lat_deg, o.home_lon_deg, o.home_alt_m) == (home.lat_deg, home.lon_deg,
                                                             home.alt_m)
    assert scenario.SimSettings().home == (home.lat_deg, home.lon_deg, home.alt_m)
    assert _holding(r"47\.397742") == ["wire/geo.py"]



def test_the_airframe_models_are_named_once() -> None:
    """The scenario reader and both process configurations accept the models wire.hil names."""
    from wire import hil

    assert _holding(r'\("unicycle", "sixdof"\)') == ["wire/hil.py"]
    for model in hil.MODELS:
        assert scenario.from_mapping({"name": "m", "duration": 1.0, "model": model, "agents": {
            "speed": 15.0, "k": 0.1, "rho": [0.5, 0.5],
            "initial": [[0, 0, 0], [10, 0, 0]]}}).model == model

# -- host:port -------------------------------------------------------------------------------------

@pytest.mark.parametrize(("text", "default", "expected"), [
    ("10.0.0.2:14550", None, ("10.0.0.2", 14550)),
    ("gcs.local:1", None, ("gcs.local", 1)),
    ("::1:65535", None, ("::1", 65535)),  # the port is what follows the last colon
    (":14550", "127.0.0.1", ("127.0.0.1", 14550)),
])
def test_host_port_parses(text: str, default: str | None, expected: tuple[str, int]) -> None:
    from wire import address

    assert address.parse_host_port(text, default) == expected


@pytest.mark.parametrize("text", ["14550", "host:", "host:0", "host:65536", "host:14x", ":14550",
                                  14550, None])
def test_host_port_refuses_naming_the_text(text: object) -> None:
    from wire import address

    with pytest.raises(address.AddressError, match=re.escape(repr(text))):
        address.parse_host_port(text)


def test_host_port_is_parsed_in_one_place() -> None:
    """The scenario's ports.gcs_out and `swarm gcs --udp` take the same text the same way;
    sim/process.py keeps its own reader only until its configuration is typed (issue 17)."""
    from wire import address

    with pytest.raises(scenario.ConfigError, match=re.escape(address.ALLOWED)):
        scenario._host_port("host:0", "f.yaml", "ports.gcs_out")
    assert scenario._host_port("gcs.local:14550", "f.yaml", "ports.gcs_out") == \
        ("gcs.local", 14550)
    holding = _holding(r'rpartition\(":"\)')
    assert "wire/address.py" in holding
    assert set(holding) <= {"wire/address.py", "sim/process.py"}


# -- wrap-safe byte counts -------------------------------------------------------------------------

def test_byte_counts_compare_across_the_wrap() -> None:
    from wire import bytecount

    top = bytecount.MODULUS - 1
    assert bytecount.add(top, 1) == 0 and bytecount.add(top, 5) == 4
    assert bytecount.reached(4, top)  # 5 bytes past the target, across the wrap
    assert not bytecount.reached(top, 4)
    assert bytecount.remaining(top, 4) == 5 and bytecount.remaining(4, 4) == 0
    assert bytecount.reached(10, 10)
    # half the range ahead is "not yet", one less is "already past"
    assert not bytecount.reached(0, bytecount.MODULUS // 2)
    assert bytecount.reached(bytecount.MODULUS // 2 - 1, 0)
    # NAMED_VALUE_INT carries the count as an int32 of the same bits
    for count in (0, 1, 2**31 - 1, 2**31, top):
        value = bytecount.to_int32(count)
        assert -2**31 <= value < 2**31 and bytecount.from_int32(value) == count
    assert bytecount.to_int32(2**31) == -2**31 and bytecount.to_int32(top) == -1


def test_the_wrap_safe_comparison_is_written_once() -> None:
    assert _holding(r"1 << 31|1 << 32|0x1_0000_0000|U32 // 2") == ["wire/bytecount.py"]


# -- journal channel -> core entry point -----------------------------------------------------------

def test_inputs_reach_the_core_by_one_routing() -> None:
    core = ObcCore(ObcConfig(1, 2))
    assert core.on_input(Channel.GCS, b"") == []
    with pytest.raises(ValueError, match="NONE"):
        core.on_input(Channel.NONE, b"")
    # the OBC process and `swarm replay` feed the core through it, not each by its own switch
    assert _holding(r"\.on_(sim|radio|gcs)\(") == ["obc/core.py"]


# -- parser defaults -------------------------------------------------------------------------------

_DEFAULTED = {"_sim": None, "_supervision": None, "_signing": None, "_wind": None,
              "_control": None, "_agents": {"altitude", "airframe"}}


def test_the_scenario_reader_takes_its_defaults_from_the_dataclasses() -> None:
    tree = ast.parse((ROOT / "swarm" / "scenario" / "model.py").read_text(encoding="utf-8"))
    literal: list[str] = []
    for fn in tree.body:
        if not isinstance(fn, ast.FunctionDef) or fn.name not in _DEFAULTED:
            continue
        keys = _DEFAULTED[fn.name]
        for call in ast.walk(fn):
            if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)
                    and call.func.attr.startswith("take_") and len(call.args) >= 2):
                continue
            key, default = call.args[0], call.args[1]
            if not isinstance(key, ast.Constant) or (keys is not None and key.value not in keys):
                continue
            if isinstance(default, ast.List | ast.Tuple) or (
                    isinstance(default, ast.Constant) and default.value is not None):
                literal.append(f"{fn.name}: {key.value} = {ast.unparse(default)}")
    assert literal == []
    minimal = scenario.from_mapping({"name": "m", "duration": 1.0, "agents": {
        "speed": 15.0, "k": 0.1, "rho": [0.5, 0.5], "initial": [[0, 0, 0], [10, 0, 0]]}})
    assert minimal.sim == scenario.SimSettings()
    assert minimal.supervision == scenario.Supervision()
    assert minimal.signing == scenario.Signing() and minimal.wind == WindSettings()
    assert (minimal.agents.altitude_m, minimal.agents.airframe) == (
        (DEFAULT_ALTITUDE_M,) * 2, scenario.Agents.airframe)


# the readers of declared keys: module -> its functions that read them (None: every one)
_READERS = {"swarm/scenario/model.py": {*_DEFAULTED, "_initial", "from_mapping"},
            "swarm/scenario/altitude_section.py": None, "swarm/sweep/spec.py": None,
            "swarm/sweep/schedule.py": None, "swarm/sweep/boundary.py": None,
            "swarm/sweep/sensitivity.py": None}


def test_the_scenario_readers_write_no_bounds_of_their_own() -> None:
    """A declared section's reader takes every bound and choice from the declarations
    (wire.settings); a tighter bound that depends on the file goes to take_declared."""
    written: list[str] = []
    calls = 0
    for module, names in _READERS.items():
        tree = ast.parse((ROOT / module).read_text(encoding="utf-8"))
        for fn in tree.body:
            if not isinstance(fn, ast.FunctionDef) or (names is not None and fn.name not in names):
                continue
            for call in ast.walk(fn):
                if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)
                        and call.func.attr.startswith("take_")):
                    continue
                calls += 1
                bounds = [k.arg for k in call.keywords
                          if k.arg in ("lo", "hi", "unit", "choices", "lo_open", "hi_open")]
                if bounds and call.func.attr != "take_declared":
                    written.append(f"{module}: {fn.name}: {ast.unparse(call)}")
    assert calls > 30
    assert written == []


def test_a_key_that_becomes_an_obc_parameter_is_declared_by_the_parameter() -> None:
    """One source for a gain's range: the OBC's ParamSpec, which the scenario key's
    declaration is made from (so the scenario refuses what the OBC would)."""
    specs = {s.name: s for s in (*CyclicPursuit.params, *OBC_PARAMS)}
    minimal = scenario.from_mapping({"name": "m", "duration": 1.0, "agents": {
        "speed": 15.0, "k": 0.1, "rho": [0.5, 0.5], "initial": [[0, 0, 0], [10, 0, 0]]}})
    # every parameter of the paper's law, and the radio's broadcast rate, comes from a key
    assert set(scenario.obc_param_sources(minimal, 2)) == {
        *(s.name for s in CyclicPursuit.params), "RAD_BCAST_HZ"}
    checked = 0
    for cls in (scenario.Agents, scenario.ControlSettings):
        for d in declared(cls):
            if not d.setting.param:
                continue
            spec = specs[d.setting.param]
            assert (d.setting.lo, d.setting.hi, d.setting.unit, d.setting.doc) == (
                spec.lo, spec.hi, spec.unit, spec.doc), d.name
            assert d.default in (dataclasses.MISSING, None, spec.default), d.name
            checked += 1
    assert checked == 8


def test_command_defaults_are_the_library_defaults() -> None:
    p = argparse.ArgumentParser()
    design_cmd.add_arguments(p)
    assert p.get_default("rho_max") is formation.DEFAULT_RHO_MAX
    assert inspect.signature(formation.design).parameters["rho_max"].default \
        is formation.DEFAULT_RHO_MAX
    g = argparse.ArgumentParser()
    gcs_cmd.add_arguments(g)
    assert g.get_default("refresh") is gcs_cmd.DEFAULT_REFRESH_S


# -- names and dead code ---------------------------------------------------------------------------

def test_rho_is_the_pursuit_gain_only() -> None:
    """In the OBC, rho is the paper's pursuit gain; the estimator's air density is named so."""
    tree = ast.parse((ROOT / "obc" / "estimator.py").read_text(encoding="utf-8"))
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert "rho" not in names and "density_kgpm3" in names


# -- the radio channel's parameters ----------------------------------------------------------------

def test_the_channel_takes_one_frozen_parameter_object() -> None:
    assert len(inspect.signature(radio_channel.Channel.__init__).parameters) <= 8  # self + 7
    cfg = LinkConfig(serial_buffer_bytes=300, flow_control=False, mac_retries=2, range_m=700.0)
    net = Network(cfg, 3)
    p = net.channel.params
    assert isinstance(p, radio_channel.ChannelParams)
    assert (p.queue_limit_bytes, p.mac_retries, p.range_m) == (300, 2, 700.0)
    assert p.air_overhead_bytes == net.personality.air_overhead_bytes
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.range_m = 1.0  # type: ignore[misc]
    assert json.dumps(dataclasses.asdict(p))  # plain numbers, nothing hidden


def test_the_channel_takes_the_radio_settings_by_their_declarations() -> None:
    """ChannelParams copies no setting by hand: what it shares with LinkConfig is the declared
    field of the same name and type; the rest is the firmware's."""
    own = typing.get_type_hints(radio_channel.ChannelParams)
    link = {d.name: d.hint for d in declared(LinkConfig)}
    shared = set(own) & set(link)
    assert set(own) - shared == {"air_overhead_bytes", "queue_limit_bytes", "processing_s"}
    assert all(own[name] == link[name] for name in shared) and len(shared) == 10
    cfg = LinkConfig(range_m=700.0, loss_probability=0.25, cca_threshold_dbm=-50.0)
    p = radio_channel.ChannelParams.of(cfg, air_overhead_bytes=1, queue_limit_bytes=2,
                                       processing_s=0.0)
    assert all(getattr(p, name) == getattr(cfg, name) for name in shared)
