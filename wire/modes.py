"""The pursuit modes on the wire: the HEARTBEAT ``custom_mode`` of each, written once.

Ground stations name the custom_mode of a MAV_TYPE_FIXED_WING HEARTBEAT from ArduPlane's mode
table, whatever its autopilot field says: pymavlink's ``mavutil.mode_string_v10`` (so MAVProxy,
MAVExplorer and every pymavlink script), Mission Planner, QGroundControl's ArduPilot plugin. The
standard-mode messages that would carry our own names (AVAILABLE_MODES, CURRENT_MODE) are not in
the ``common`` dialect of pymavlink 2.4.50 (only in ``development``), and MAVProxy 1.8.75 does
not read them. So each pursuit mode is sent as the ArduPlane mode that says what the UAV does,
and this table is the documented mapping (README, "Pursuit modes"):

=============  ===========  ==============  ================================================
pursuit mode   custom_mode  shown as        why
=============  ===========  ==============  ================================================
init           16           INITIALISING    no pursuit update yet (no GPS fix)
pursuit        10           AUTO            the paper's law, target seen and neighbour heard
blind          15           GUIDED          no target sighting: guided by the neighbour alone
target-only    12           LOITER          neighbour silent: orbits the target
hold           1            CIRCLE          neither: keeps the last turn (ArduPlane's CIRCLE
                                            is its no-guidance failsafe circle)
=============  ===========  ==============  ================================================
"""

from __future__ import annotations

INIT = "init"
PURSUIT = "pursuit"
BLIND = "blind"
TARGET_ONLY = "target-only"
HOLD = "hold"

CUSTOM_MODE: dict[str, int] = {INIT: 16, PURSUIT: 10, BLIND: 15, TARGET_ONLY: 12, HOLD: 1}
MODE_BY_CUSTOM: dict[int, str] = {number: name for name, number in CUSTOM_MODE.items()}
# The law's fallbacks (obc.guidance): a UAV in one of them is not flying the paper's law as
# designed, so reports and the ground station single them out.
FALLBACK_MODES: tuple[str, ...] = (BLIND, TARGET_ONLY, HOLD)
