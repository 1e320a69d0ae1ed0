"""wire.settings: one declaration per setting, read by the dataclass, the readers and the files.

The declarations of the real classes are compared with the documents in test_docs and with the
OBC's parameters in test_one_definition; here, the declaration's own rules on a small class.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import ClassVar

import pytest

from swarm.scenario.schema import ConfigError, Section
from wire import configfile, settings
from wire.settings import about, declared, like, setting


@dataclass(frozen=True)
class _Radio:
    gain_db: float = setting(3.0, "antenna gain", unit="dB", lo=0.0, hi=10.0, hi_open=True)
    channel: int = setting(11, "radio channel", lo=11, hi=26, key="ch")
    mode: str = setting("fast", "how it sends", choices=("fast", "slow"))
    offset_m: tuple[float, float] = setting((0.0, 0.0), "east, north", unit="m", lo=-5.0,
                                            hi=5.0)
    name: str = field(default="r", metadata=about("its name"))
    note: str = "not a setting"  # no declaration: readers leave it alone

    def __post_init__(self) -> None:
        settings.check(self)


@dataclass(frozen=True)
class _Fix:
    lat_deg: float = field(metadata=about("latitude", unit="deg", lo=-90.0, hi=90.0))
    alt_m: float = field(metadata=about("altitude", unit="m"))


@dataclass(frozen=True)
class _Beacon:
    at: tuple[float, float] = setting((1.0, 2.0), "where", elements=_Fix)


@dataclass(frozen=True)
class _Copy:
    gain: float = like(_Radio, "gain_db", key="g")


def test_the_declarations_are_the_declared_fields_in_order() -> None:
    decls = declared(_Radio)
    assert [d.name for d in decls] == ["gain_db", "channel", "mode", "offset_m", "name"]
    assert [d.key for d in decls] == ["gain_db", "ch", "mode", "offset_m", "name"]
    assert decls[0].default == 3.0 and decls[0].setting.interval() == "[0, 10)"
    assert decls[1].allowed() == "an integer in [11, 26]"
    assert decls[3].allowed() == "a list of numbers, each in [-5, 5] m"


@pytest.mark.parametrize(("changes", "words"), [
    ({"gain_db": 10.0}, "gain_db: 10.0 is not allowed; expected a number in [0, 10) dB"),
    ({"gain_db": float("nan")}, "gain_db: nan"),
    ({"channel": 27}, "channel: 27 is not allowed; expected an integer in [11, 26]"),
    ({"mode": "slower"}, "mode: 'slower' is not allowed; expected one of 'fast', 'slow'"),
    ({"offset_m": (0.0, 6.0)}, "offset_m: (0.0, 6.0) is not allowed"),
    ({"gain_db": "loud"}, "gain_db: 'loud'"),
])
def test_a_dataclass_checks_its_fields_by_their_declarations(changes: dict[str, object],
                                                             words: str) -> None:
    with pytest.raises(ValueError, match="is not allowed") as info:
        _Radio(**changes)  # type: ignore[arg-type]
    assert words in str(info.value)


def test_the_scenario_reader_takes_key_default_and_range_from_the_declaration() -> None:
    sec = Section({"ch": 12, "offset_m": [1, -1]}, "r.yaml", "radio")
    values = {d.name: sec.take_declared(d) for d in declared(_Radio)}
    sec.finish()
    assert _Radio(**values) == _Radio(channel=12, offset_m=(1.0, -1.0))
    with pytest.raises(ConfigError) as info:
        Section({"gain_db": 10}, "r.yaml", "radio").take_declared(declared(_Radio)[0])
    assert str(info.value) == ("r.yaml: radio.gain_db: 10 is not allowed; expected a number in "
                               "[0, 10) dB")


def test_a_tighter_bound_and_another_default_apply_to_one_read() -> None:
    channel = declared(_Radio)[1]
    with pytest.raises(ConfigError, match=r"\[11, 20\]"):
        Section({"ch": 21}, "r.yaml").take_declared(channel, hi=20)
    assert Section({}, "r.yaml").take_declared(channel, default=None) is None
    assert Section({"ch": 26}, "r.yaml").take_declared(channel, hi=40) == 26  # never looser


def test_a_configuration_file_is_held_to_the_declared_ranges() -> None:
    good = configfile.to_data(_Radio())
    assert configfile.decode(_Radio, json.loads(json.dumps(good)), "r.json") == _Radio()
    with pytest.raises(configfile.ConfigFileError) as info:
        configfile.decode(_Radio, {**good, "offset_m": [0, 9]}, "r.json", "radio")
    assert str(info.value) == ("r.json: radio.offset_m: [0, 9] is not allowed; expected a list "
                               "of numbers, each in [-5, 5] m")


def test_a_setting_held_by_two_classes_is_declared_once() -> None:
    (copy,) = declared(_Copy)
    original = declared(_Radio)[0]
    assert copy.key == "g" and copy.default == original.default
    assert dataclasses.replace(copy.setting, key=None) == original.setting
    with pytest.raises(KeyError):
        like(_Radio, "note")


def test_a_list_whose_elements_differ_holds_each_to_its_own_declaration() -> None:
    (at,) = declared(_Beacon)
    assert [e.name for e in at.elements] == ["lat_deg", "alt_m"]
    assert at.shape() == "[lat_deg in [-90, 90], alt_m]" and at.allowed() == at.shape()
    assert Section({"at": [-90, 5000]}, "b.yaml").take_declared(at) == (-90.0, 5000.0)
    with pytest.raises(ConfigError) as info:
        Section({"at": [91, 0]}, "b.yaml", "beacon").take_declared(at)
    assert str(info.value) == ("b.yaml: beacon.at[0]: 91.0 is not allowed; expected a number "
                               "in [-90, 90] deg (latitude)")
    assert at.refuses((91.0, 0.0)) and at.refuses((0.0,)) and not at.refuses((90.0, -1e9))
    with pytest.raises(configfile.ConfigFileError, match=r"at: \[91, 0\] is not allowed; "
                       r"expected \[lat_deg in \[-90, 90\], alt_m\]"):
        configfile.decode(_Beacon, {"at": [91, 0]}, "b.json")


_SHIPPED = ["a", "b"]  # what a computed list of choices finds when a file is read


def _why_not(value: str) -> str | None:
    return None if value in _SHIPPED or value.startswith("x:") else f"no {value!r} here"


@dataclass(frozen=True)
class _Pick:
    layered: tuple[float, ...] = field(metadata=about("resolved", file_default=100.0))
    shipped: str = setting("a", "one shipped", choices_from=lambda: tuple(_SHIPPED))
    named: str = setting("a", "a name or x:path", choices_from=lambda: tuple(_SHIPPED),
                         others="x:path", accepts=_why_not)
    every: tuple[bool, ...] = field(default=(), metadata=about("resolved", file_default="all"))


def test_computed_choices_are_the_ones_found_when_the_file_is_read() -> None:
    shipped = declared(_Pick)[1]
    assert Section({"shipped": "b"}, "p.yaml").take_declared(shipped) == "b"
    _SHIPPED.append("c")
    try:
        assert shipped.allowed() == "one of 'a', 'b', 'c'"
        assert Section({"shipped": "c"}, "p.yaml").take_declared(shipped) == "c"
    finally:
        _SHIPPED.remove("c")
    with pytest.raises(ConfigError) as info:
        Section({"shipped": "c"}, "p.yaml").take_declared(shipped)
    assert str(info.value) == "p.yaml: shipped: 'c' is not allowed; expected one of 'a', 'b'"
    assert shipped.refuses("c") and not shipped.refuses("a")


def test_a_setting_that_also_takes_other_values_checks_each_by_its_own_rule() -> None:
    named = declared(_Pick)[2]
    assert named.allowed() == "one of 'a', 'b', or x:path"
    assert Section({"named": "x:y"}, "p.yaml").take_declared(named) == "x:y"
    with pytest.raises(ConfigError) as info:
        Section({"named": "z"}, "p.yaml").take_declared(named)
    assert str(info.value) == ("p.yaml: named: 'z' is not allowed; expected one of 'a', 'b', "
                               "or x:path (no 'z' here)")
    assert named.refuses("z") and not named.refuses("x:y") and named.refuses(3)


def test_a_default_the_reader_resolves_is_the_declarations() -> None:
    decls = {d.name: d for d in declared(_Pick)}
    assert decls["every"].default == ()  # the dataclass's own default comes first
    assert decls["layered"].default == 100.0  # none: the file's default, as written


@dataclass(frozen=True)
class _Pair:
    RULES: ClassVar[tuple[settings.Rule, ...]] = (settings.Rule(
        "hi", "at least `lo`", lambda v: None if v["hi"] >= v["lo"] else (v["hi"], "more")),)

    lo: float = setting(0.0, "low")
    hi: float = setting(1.0, "high")


def test_rules_are_declared_on_the_class_and_not_fields() -> None:
    (rule,) = settings.rules(_Pair)
    assert [d.name for d in declared(_Pair)] == ["lo", "hi"]  # the rules are no field
    assert rule.broken({"lo": 0.0, "hi": 1.0}) is None
    assert rule.broken({"lo": 2.0, "hi": 1.0}) == (1.0, "more")
    assert settings.rules(_Radio) == ()
    # a configuration file is held to them after its fields' ranges, its defaults included
    with pytest.raises(configfile.ConfigFileError) as info:
        configfile.decode(_Pair, {"lo": 2}, "p.json", "pair")
    assert str(info.value) == "p.json: pair.hi: 1.0 is not allowed; expected more"
    assert configfile.decode(_Pair, {"hi": 2}, "p.json") == _Pair(hi=2.0)
