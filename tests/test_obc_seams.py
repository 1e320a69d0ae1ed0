"""The OBC core's seams are named types (docs/CONVENTIONS.md, "Types and units"): the flight
control it drives is a Protocol that both airframes' controls satisfy, and ``Any`` is left only
for JSON."""

from __future__ import annotations

import inspect
import re
import typing
from pathlib import Path

import pytest

from obc.config import ObcConfig
from obc.core import ObcCore
from obc.fixedwing import FixedWingFlight
from obc.flight import FlightControl
from obc.kinematic import KinematicFlight

ROOT = Path(__file__).resolve().parents[1]
# the OBC's on-board code whose values have types (the journal and the configuration carry
# JSON, where Any is the truth)
TYPED = ("obc/core.py", "obc/flight.py", "obc/kinematic.py", "obc/fixedwing.py",
         "obc/mavparams.py", "obc/ftp.py", "obc/process.py")


def _protocol_methods() -> list[str]:
    return [n for n, v in vars(FlightControl).items()
            if inspect.isfunction(v) and not n.startswith("_")]


def test_the_core_names_its_flight_control() -> None:
    assert typing.get_type_hints(ObcCore)["flight"] is FlightControl
    uni = ObcCore(ObcConfig(1, 2))
    six = ObcCore(ObcConfig(1, 2, model="sixdof"))
    assert isinstance(uni.flight, KinematicFlight) and isinstance(uni.flight, FlightControl)
    assert isinstance(six.flight, FixedWingFlight) and isinstance(six.flight, FlightControl)


@pytest.mark.parametrize("impl", [KinematicFlight, FixedWingFlight])
def test_each_flight_control_has_the_protocols_signatures(impl: type) -> None:
    """isinstance() checks only that the methods exist; the parameters must match too."""
    assert _protocol_methods() == ["on_imu", "on_gps", "nav", "crab_rad", "airspeed_mps",
                                   "attitude", "controls"]
    for name in _protocol_methods():
        want = list(inspect.signature(getattr(FlightControl, name)).parameters)
        got = list(inspect.signature(getattr(impl, name)).parameters)
        assert len(got) == len(want), (impl.__name__, name, got, want)
    sensor = list(inspect.signature(impl.on_imu).parameters)[2]  # after self, time_s
    assert typing.get_type_hints(impl.on_imu)[sensor] is \
        typing.get_type_hints(FlightControl.on_imu)["sensor"]


def test_any_is_left_only_for_json() -> None:
    found = []
    for rel in TYPED:
        for k, line in enumerate((ROOT / rel).read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("#")[0]
            uses = re.findall(r"\bAny\b", code)
            json_uses = re.findall(r"dict\[str, Any\]|\*\*\w+: Any", code)
            if code.lstrip().startswith(("from typing import", "import ")):
                continue
            if len(uses) > len(json_uses):
                found.append(f"{rel}:{k}: {line.strip()}")
    assert found == []
