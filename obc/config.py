"""What one on-board computer is told at start: who it is, what it flies, where it talks.

:class:`ObcConfig` is what the core is built from; it is stored in the journal's header, so
that ``swarm replay`` rebuilds the same core with :meth:`ObcConfig.from_dict`.
:class:`ObcProcessConfig` adds what only the process needs (its addresses, the signing key's
file, the run directory): ``config/obc-N.json`` of a run, written by the launcher or by
``swarm configs`` and read by ``swarm obc --config FILE``, through the same ``from_dict``.
Nothing secret goes in either (the signing key is read from its file and never journaled).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from link.config import LinkConfig
from obc.laws import registry
from wire import address, configfile, hil, settings
from wire.geo import DEFAULT_HOME, GeoOrigin

KIND = "obc"  # the `process` of its configuration file


# the tolerance of the OBCs' clocks, of which each one's drift is a draw
_DRIFT = next(d.setting for d in settings.declared(LinkConfig) if d.name == "clock_drift_ppm")


def _broken_sysid(v: Mapping[str, Any]) -> tuple[object, str] | None:
    return None if 1 <= v["sysid"] <= v["n_uavs"] else (v["sysid"], f"1..{v['n_uavs']} (n_uavs)")


def _broken_key_file(v: Mapping[str, Any]) -> tuple[object, str] | None:
    if not v["config"].signing or v["signing_key_file"] is not None:
        return None
    return None, "the signing key's file (config.signing is true)"


@dataclass(frozen=True)
class ObcConfig:
    RULES: ClassVar[tuple[settings.Rule, ...]] = (
        settings.Rule("sysid", "in 1..`n_uavs`", _broken_sysid),)

    sysid: int  # MAVLink system id = UAV number (1-based)
    n_uavs: int = field(metadata=settings.about("UAVs in the swarm", lo=1, hi=hil.MAX_UAVS,
                                                reason="the rig's MAVLink system ids"))
    model: str = settings.setting("unicycle", "the vehicle model", choices=hil.MODELS)
    # the local frame origin (the target's frame)
    home_lat_deg: float = settings.like(GeoOrigin, "lat_deg", default=DEFAULT_HOME.lat_deg)
    home_lon_deg: float = settings.like(GeoOrigin, "lon_deg", default=DEFAULT_HOME.lon_deg)
    home_alt_m: float = settings.like(GeoOrigin, "alt_m", default=DEFAULT_HOME.alt_m)
    cruise_speed_mps: float = settings.setting(15.0, "the speed the UAV holds", unit="m/s",
                                               lo=0.0, lo_open=True)
    cruise_alt_m: float = settings.setting(100.0, "the altitude it holds, above home",
                                           unit="m", lo=0.0)
    lockstep: bool = False
    radio_firmware: str = settings.like(LinkConfig, "firmware")  # the network's radios
    radio_api_mode: int = settings.like(LinkConfig, "api_mode")
    airframe: str | None = None  # read by nothing; recorded journal headers carry it
    param_defaults: dict[str, float] = field(default_factory=dict)
    signing: bool = False  # a key is required for parameter writes and commands
    signing_epoch_us: int = settings.setting(  # signing timestamps = epoch + sim time
        0, "the signing clock's start (deterministic: the same for every run)", unit="us",
        lo=0)
    # How fast this computer's own clock runs against sim time, in parts per million: its radio
    # schedule's period is off by that much, as a real companion computer's crystal is, so
    # that two UAVs whose broadcasts share a frame do not share it for ever.
    clock_drift_ppm: float = settings.setting(
        0.0, "this computer's clock drift against sim time", unit="ppm",
        lo=-_DRIFT.hi if _DRIFT.hi is not None else None, hi=_DRIFT.hi)
    # the scenario's control.law declares itself by reference (swarm.scenario.model)
    law: str = settings.setting(
        registry.DEFAULT, "the control law: a built-in (cyclic-pursuit, dcf), an installed "
        "entry point (group swarm_hils.laws) or package.module:Class",
        choices_from=registry.names, others="package.module:Class", accepts=registry.refusal)
    # The target's position in the local frame, m, where the scenario gives it to the UAV (a
    # law that needs it, as DCF's circle centre is a flight-plan waypoint); None: it does not.
    target_east_m: float | None = None
    target_north_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Any, source: str = "<OBC config>", where: str = "") -> ObcConfig:
        """The configuration in `data` (JSON values, e.g. a journal header's ``config``);
        :class:`wire.configfile.ConfigFileError` (a ValueError) naming the bad field."""
        return configfile.decode(cls, data, source, where)  # the declarations and RULES


@dataclass(frozen=True)
class ObcEndpoints:
    """Where the OBC process listens and sends: (host, port) pairs and the radio's port."""

    sim: tuple[str, int] = field(metadata=settings.about(
        "the sim's HIL port (answers go there)", elements=address.Address))
    hil_bind: tuple[str, int] = field(metadata=settings.about(
        "sensor frames arrive here", elements=address.Address))
    gcs_bind: tuple[str, int] = field(metadata=settings.about(
        "ground stations send here", elements=address.Address))
    gcs_out: list[tuple[str, int]] = field(default_factory=list)  # also sent telemetry
    radio: str | None = None  # a pty path, /dev/ttyUSB0 or socket://host:port; None = none
    radio_baud: int = settings.like(LinkConfig, "baud")


@dataclass(frozen=True)
class ObcProcessConfig:
    """Everything one OBC process is told: ``config/obc-N.json``."""

    RULES: ClassVar[tuple[settings.Rule, ...]] = (
        settings.Rule("signing_key_file", "given when `config.signing` is true",
                      _broken_key_file),)

    config: ObcConfig
    endpoints: ObcEndpoints
    signing_key_file: str | None = None  # where the key is (required when config.signing)
    run_dir: str | None = None  # journal/ and params/ go here; None = no journal
    # Lockstep: the sim's frame period. A frame one period ahead of the one due waits for it
    # (obc.frameorder: a network between hosts may reorder); None: frames taken as they come.
    lockstep_frame_us: int | None = settings.setting(
        None, "lockstep: the sim's frame period", unit="us", lo=1)

    @classmethod
    def from_dict(cls, data: Any, source: str = "<OBC process config>", where: str = ""
                  ) -> ObcProcessConfig:
        return configfile.decode(cls, data, source, where)  # the declarations and RULES

    @classmethod
    def load(cls, path: str | Path) -> ObcProcessConfig:
        """Read an OBC configuration file (ConfigFileError naming file, field and value)."""
        return configfile.read(path, KIND, cls)
