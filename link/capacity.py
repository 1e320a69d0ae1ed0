"""Can one radio channel carry N UAVs' broadcasts at the configured rates? A pure estimate.

Each UAV broadcasts its state (GLOBAL_POSITION_INT) at RAD_BCAST_HZ, a HEARTBEAT with it once
a second, and ATTITUDE + VFR_HUD at TEL_RADIO_HZ, all in its own slot of the broadcast period
(:mod:`obc.core`): a slot is one sim frame, so a period holds ``frame_rate / rate`` slots.
The schedule fits when every UAV has a frame of its own. Past that number UAVs share frames;
within a frame each host writes at its own random instant (:mod:`link.network`), so two UAVs
that share one collide at random, when their frames overlap on air (``shared_frame_loss``:
about 1 - (1 - a / W)^2 for air time a in a window W), and the rate that fits is the one whose
period has a frame for each UAV. What no schedule can fix is air time: the swarm's broadcasts,
with every copy the firmware sends (DigiMesh MT + 1), must leave the channel idle often enough
for random access to work. ``AIR_SHARE_MAX`` = 0.5 is where unslotted random access (ALOHA)
carries the most; beyond it every extra frame destroys more than it delivers. A DigiMesh radio
also sends one broadcast at a time, each taking up to NN (MT + 1) 18 ms in its delay slots.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from link.channel import BROADCAST_SLOT_S, CCA_S, RF_BITRATE_BPS, TURNAROUND_S
from link.config import LinkConfig
from link.firmware import DEFAULT_NN, FIRMWARE_802, personality

AIR_SHARE_MAX = 0.5
# MAVLink 2 packet sizes (10 header + payload + 2 CRC bytes; common.xml payload lengths)
STATE_BYTES = 12 + 28  # GLOBAL_POSITION_INT
HEARTBEAT_BYTES = 12 + 9
TELEMETRY_BYTES = (12 + 28) + (12 + 20)  # ATTITUDE + VFR_HUD
HEARTBEAT_RATE_HZ = 1.0


@dataclass(frozen=True)
class RadioPlan:
    n_uavs: int
    firmware: str
    broadcast_rate_hz: float
    telemetry_rate_hz: float
    slots_per_period: int  # sim frames in one broadcast period: one UAV each
    uavs_per_slot: int  # most UAVs sharing one frame
    shared_frame_loss: float  # share of a UAV's broadcasts lost when it shares its frame
    air_per_uav_s: float  # air time per second of one UAV's broadcasts, copies included
    air_share: float  # of the channel's time, the whole swarm's
    radio_busy_share: float  # of one radio's time (DigiMesh: its broadcast delay slots)
    max_rate_hz: float  # the highest broadcast rate the channel carries for n_uavs
    fits: bool

    def warning(self) -> str | None:
        """One line for the user when the channel cannot carry the swarm, else None."""
        if self.fits:
            return None
        if self.air_share > AIR_SHARE_MAX:
            why = (f"their broadcasts need {100 * self.air_share:.0f} % of the air time (random "
                   f"access carries at most {100 * AIR_SHARE_MAX:.0f} %)")
        elif self.radio_busy_share > 1.0:
            why = (f"each radio would be busy {100 * self.radio_busy_share:.0f} % of the time "
                   "in its broadcast delay slots")
        else:
            why = (f"the broadcast period has {self.slots_per_period} slots of one sim frame, "
                   f"so up to {self.uavs_per_slot} UAVs share a frame and lose about "
                   f"{100 * self.shared_frame_loss:.0f} % of their broadcasts to collisions")
        fit = (f"RAD_BCAST_HZ {self.max_rate_hz:g} would fit" if self.max_rate_hz > 0 else
               "no broadcast rate fits: fewer UAVs per channel, or lower TEL_RADIO_HZ")
        return (f"the radio channel cannot carry {self.n_uavs} UAVs at RAD_BCAST_HZ "
                f"{self.broadcast_rate_hz:g} ({self.firmware}): {why}; {fit}")

    def to_dict(self) -> dict[str, object]:
        return asdict(self) | {"warning": self.warning()}


def _air_s(config: LinkConfig, payload_bytes: int) -> float:
    """Air time of one request's RF frames (all copies), CSMA included."""
    p = personality(config.firmware)
    frames = math.ceil(payload_bytes / p.max_payload)
    copies = 1 if p.name == FIRMWARE_802 else (p.default_mt or 0) + 1
    per_frame = CCA_S + TURNAROUND_S + (payload_bytes / frames + p.air_overhead_bytes) * 8 \
        / RF_BITRATE_BPS
    return frames * copies * per_frame


def _slots(frame_rate_hz: float, rate_hz: float) -> int:
    return max(1, int(frame_rate_hz / rate_hz + 1e-9))


def plan(n_uavs: int, config: LinkConfig, *, broadcast_rate_hz: float, frame_rate_hz: float,
         telemetry_rate_hz: float) -> RadioPlan:
    """The broadcast schedule of `n_uavs` and whether the channel carries it."""
    p = personality(config.firmware)
    slots = _slots(frame_rate_hz, broadcast_rate_hz)
    hb_hz = min(HEARTBEAT_RATE_HZ, broadcast_rate_hz)
    tel_hz = min(telemetry_rate_hz, broadcast_rate_hz)
    state_air = _air_s(config, STATE_BYTES)

    def per_uav(rate: float) -> tuple[float, float]:
        air = (rate * state_air + min(hb_hz, rate) * (_air_s(config, STATE_BYTES + HEARTBEAT_BYTES)
                                                      - state_air)
               + min(tel_hz, rate) * _air_s(config, TELEMETRY_BYTES))
        busy = 0.0
        if p.name != FIRMWARE_802:
            # a request holds its radio for all its copies' delay-slot windows (mean: all but
            # the last window, then half of it)
            hold = ((p.default_mt or 0) + 0.5) * DEFAULT_NN * BROADCAST_SLOT_S + p.processing_s
            busy = (rate + min(tel_hz, rate)) * hold
        return air, busy

    def carried(rate: float) -> bool:
        a, b = per_uav(rate)
        return _slots(frame_rate_hz, rate) >= n_uavs and n_uavs * a <= AIR_SHARE_MAX and b <= 1.0

    air, busy = per_uav(broadcast_rate_hz)
    fits = carried(broadcast_rate_hz)
    best = broadcast_rate_hz if fits else 0.0
    if not fits:
        # the highest rate (in 0.05 Hz steps, down from the configured one) that fits
        rate = math.floor(broadcast_rate_hz * 20) / 20
        while rate > 0:
            if carried(rate):
                best = rate
                break
            rate = round(rate - 0.05, 2)
    # two writes uniform in a window W collide when they start less than a burst's air time
    # apart (the same serial time delays both)
    window = config.host_jitter_s if config.host_jitter_s is not None else 0.5 / frame_rate_hz
    per_slot = math.ceil(n_uavs / slots)
    if p.name == FIRMWARE_802:
        a = min(1.0, _air_s(config, STATE_BYTES + HEARTBEAT_BYTES) / window) if window else 1.0
        pair = 1.0 - (1.0 - a) ** 2
    else:
        # DigiMesh: a broadcast is lost only when each of its MT + 1 copies falls in the same
        # of the NN delay slots as one of the other's
        pair = (1.0 / DEFAULT_NN) ** ((p.default_mt or 0) + 1)
    shared_loss = 1.0 - (1.0 - pair) ** (per_slot - 1)
    return RadioPlan(n_uavs, config.firmware, broadcast_rate_hz, telemetry_rate_hz, slots,
                     per_slot, round(shared_loss, 4), round(air, 6), round(n_uavs * air, 4),
                     round(busy, 4), best, fits)
