"""The link: section reader and LinkConfig: defaults, overrides, errors that say what's wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from link.config import LinkConfig
from swarm.scenario.link_section import load_link_config, parse_link_section
from swarm.scenario.schema import ConfigError


def test_absent_section_gives_the_documented_defaults() -> None:
    c = parse_link_section(None, "s.yaml")
    assert c == LinkConfig()
    assert (c.firmware, c.api_mode, c.baud) == ("802.15.4", 1, 115200)
    assert (c.tx_power_dbm, c.sensitivity_dbm, c.range_m) == (18.0, -100.0, 1500.0)
    assert c.position_of(3) == (0.0, 0.0, 0.0)
    assert c.byte_time_s == pytest.approx(10 / 115200)


def test_every_key_is_read() -> None:
    c = parse_link_section({
        "firmware": "digimesh", "api_mode": 2, "baud": 57600, "range_m": 900,
        "tx_power_dbm": 10, "sensitivity_dbm": -95, "path_loss_exponent": 3.0,
        "reference_loss_db": 41.0, "reference_distance_m": 2.0, "loss_probability": 0.3,
        "latency_s": 0.05, "jitter_s": 0.01, "spike_rate_hz": 0.1, "spike_duration_s": 2.0,
        "mac_retries": 2, "cca_threshold_dbm": -60, "csma_min_be": 3,
        "serial_buffer_bytes": 1024, "flow_control": False, "seed": 9, "sync_timeout_s": 0.5,
        "feed_host": "0.0.0.0",
        "feed_port": 15000, "tcp_host": "0.0.0.0", "tcp_base_port": 16000,
        "positions": {4: [0, -50, 2], 1: [1.5, 2, 3]},
    }, "s.yaml", nodes=4)
    assert c.firmware == "digimesh" and c.api_mode == 2 and c.range_m == 900.0
    assert c.loss_probability == 0.3 and c.spike_rate_hz == 0.1 and c.csma_min_be == 3
    assert c.feed_port == 15000 and c.tcp_base_port == 16000 and not c.flow_control
    assert c.positions_m == ((1, (1.5, 2.0, 3.0)), (4, (0.0, -50.0, 2.0)))
    assert c.position_of(4) == (0.0, -50.0, 2.0)


@pytest.mark.parametrize(("data", "path", "value", "allowed"), [
    ({"loss_probability": 1.5}, "link.loss_probability", "1.5", "[0, 1]"),
    ({"firmware": "zigbee"}, "link.firmware", "'zigbee'", "'802.15.4', 'digimesh'"),
    ({"api_mode": 0}, "link.api_mode", "0", "[1, 2]"),
    ({"baud": "fast"}, "link.baud", "'fast'", "an integer"),
    ({"range_m": 0}, "link.range_m", "0", "(0, inf] m"),
    ({"rnage_m": 100}, "link.rnage_m", "100", "unknown key"),
    ({"positions": {7: [0, 0, 0]}}, "link.positions.7", "7", "[1, 4]"),
    ({"positions": {2: [0, 0]}}, "link.positions.2", "[0, 0]", "three numbers"),
    ({"spike_rate_hz": 1.0, "spike_duration_s": 0}, "link.spike_duration_s", "0.0", "positive"),
    ([1, 2], "link", "[1, 2]", "a mapping"),
])
def test_errors_name_file_field_value_and_what_is_allowed(data: object, path: str, value: str,
                                                          allowed: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_link_section(data, "scen.yaml", nodes=4)
    msg = str(err.value)
    assert msg.startswith(f"scen.yaml: {path}: {value} is not allowed")
    assert allowed in msg
    assert "\n" not in msg


def test_config_file(tmp_path: Path) -> None:
    f = tmp_path / "link.yaml"
    f.write_text("range_m: 800\nloss_probability: 0.1\npositions: {2: [10, 0, 1]}\n")
    c = load_link_config(f, nodes=2)
    assert c.range_m == 800.0 and c.position_of(2) == (10.0, 0.0, 1.0)
    f.write_text("range_m: [\n")
    with pytest.raises(ConfigError, match="valid YAML"):
        load_link_config(f)
    with pytest.raises(ConfigError, match="readable file"):
        load_link_config(tmp_path / "missing.yaml")
    f.write_text("link:\n  range_m: 800\n")  # a whole scenario is not a link section
    with pytest.raises(ConfigError, match=r"link: .*\(unknown key\)"):
        load_link_config(f)


def test_linkconfig_checks_its_own_ranges() -> None:
    with pytest.raises(ValueError, match="loss_probability"):
        LinkConfig(loss_probability=-0.1)
    with pytest.raises(ValueError, match="firmware"):
        LinkConfig(firmware="xbee")
    with pytest.raises(ValueError, match="positions_m"):
        LinkConfig(positions_m=((0, (0.0, 0.0, 0.0)),))
