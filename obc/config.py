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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wire import configfile, hil
from wire.geo import DEFAULT_HOME

KIND = "obc"  # the `process` of its configuration file


@dataclass(frozen=True)
class ObcConfig:
    sysid: int  # MAVLink system id = UAV number (1-based)
    n_uavs: int
    model: str = "unicycle"  # or "sixdof"
    home_lat_deg: float = DEFAULT_HOME.lat_deg  # local frame origin (the target's frame)
    home_lon_deg: float = DEFAULT_HOME.lon_deg
    home_alt_m: float = DEFAULT_HOME.alt_m
    cruise_speed_mps: float = 15.0
    cruise_alt_m: float = 100.0  # above home
    lockstep: bool = False
    radio_firmware: str = "802.15.4"
    radio_api_mode: int = 1
    airframe: str | None = None  # read by nothing; recorded journal headers carry it
    param_defaults: dict[str, float] = field(default_factory=dict)
    signing: bool = False  # a key is required for parameter writes and commands
    signing_epoch_us: int = 0  # signing timestamps = epoch + sim time (deterministic)
    # How fast this computer's own clock runs against sim time, in parts per million: its radio
    # schedule's period is off by that much, as a real companion computer's crystal is, so
    # that two UAVs whose broadcasts share a frame do not share it for ever.
    clock_drift_ppm: float = 0.0
    law: str = "cyclic-pursuit"  # the control law (obc.laws.registry: a name or module:Class)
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
        cfg = configfile.decode(cls, data, source, where)
        at = f"{where}." if where else ""
        if not 1 <= cfg.n_uavs <= hil.MAX_UAVS:  # UAV i is system i; the sim is SIM_SYSID
            raise configfile.bad_value(source, f"{at}n_uavs", cfg.n_uavs,
                                       f"1..{hil.MAX_UAVS} (the rig's MAVLink system ids)")
        if not 1 <= cfg.sysid <= cfg.n_uavs:
            raise configfile.bad_value(source, f"{at}sysid", cfg.sysid, f"1..{cfg.n_uavs} "
                                       "(n_uavs)")
        if cfg.model not in hil.MODELS:
            raise configfile.bad_value(source, f"{at}model", cfg.model, " or ".join(
                repr(m) for m in hil.MODELS))
        return cfg


@dataclass(frozen=True)
class ObcEndpoints:
    """Where the OBC process listens and sends: (host, port) pairs and the radio's port."""

    sim: tuple[str, int]  # the sim's HIL port (answers go there)
    hil_bind: tuple[str, int]  # sensor frames arrive here
    gcs_bind: tuple[str, int]  # ground stations send here
    gcs_out: list[tuple[str, int]] = field(default_factory=list)  # also sent telemetry
    radio: str | None = None  # a pty path, /dev/ttyUSB0 or socket://host:port; None = none
    radio_baud: int = 115200


@dataclass(frozen=True)
class ObcProcessConfig:
    """Everything one OBC process is told: ``config/obc-N.json``."""

    config: ObcConfig
    endpoints: ObcEndpoints
    signing_key_file: str | None = None  # where the key is (required when config.signing)
    run_dir: str | None = None  # journal/ and params/ go here; None = no journal
    # Lockstep: the sim's frame period, us. A frame one period ahead of the one due waits for it
    # (obc.frameorder: a network between hosts may reorder); None: frames taken as they come.
    lockstep_frame_us: int | None = None

    @classmethod
    def from_dict(cls, data: Any, source: str = "<OBC process config>", where: str = ""
                  ) -> ObcProcessConfig:
        start = configfile.decode(cls, data, source, where)
        at = f"{where}." if where else ""
        if start.lockstep_frame_us is not None and start.lockstep_frame_us <= 0:
            raise configfile.bad_value(source, f"{at}lockstep_frame_us", start.lockstep_frame_us,
                                       "a frame period in us, above 0, or null")
        if start.config.signing and start.signing_key_file is None:
            raise configfile.bad_value(source, f"{at}signing_key_file", None,
                                       "the signing key's file (config.signing is true)")
        return start

    @classmethod
    def load(cls, path: str | Path) -> ObcProcessConfig:
        """Read an OBC configuration file (ConfigFileError naming file, field and value)."""
        return configfile.read(path, KIND, cls)
