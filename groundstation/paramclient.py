"""Confirmed parameter reads and writes, the way MAVProxy does them.

Each operation is a small state machine with time as an argument (no sockets, no clock):
:meth:`ParamOp.poll` returns the requests due now (the first one, then retries), and
:meth:`ParamOp.on_message` takes what the UAV sends back.

* :class:`SetParam`: PARAM_SET, retried every second, three tries (MAVProxy's ParamSet). It is
  done only when a PARAM_VALUE echoes the value sent (as REAL32, the wire type); it fails at
  once when the UAV echoes another value and explains why in a STATUSTEXT (the OBC's refusals,
  see :mod:`obc.mavparams`), else one second after the last try.
* :class:`GetParam`: PARAM_REQUEST_READ by name, same retries.
* :class:`FetchParams`: PARAM_REQUEST_LIST, then the missing indices by PARAM_REQUEST_READ
  (ten at a time, as MAVProxy's fetch_check) whenever a second passes without news.
"""

from __future__ import annotations

import math
import struct
from typing import Any

from groundstation.swarmstate import StatusChunks, param_name
from wire.hil import OBC_COMPID, mavlink

RETRY_S = 1.0
ATTEMPTS = 3
FETCH_ROUNDS = 5
FETCH_BATCH = 10
PARAM_TYPE = mavlink.MAV_PARAM_TYPE_REAL32


def as_float32(value: float) -> float:
    wire: float = struct.unpack("<f", struct.pack("<f", value))[0]
    return wire


def same_value(echo: float, wanted: float) -> bool:
    """The echo is what was sent, as a REAL32 carries it."""
    if not math.isfinite(wanted):
        return echo == wanted or (math.isnan(wanted) and math.isnan(echo))
    return echo == as_float32(wanted) or abs(echo - wanted) <= 1e-6 * max(1.0, abs(wanted))


class ParamOp:
    """One confirmed exchange with one UAV."""

    def __init__(self, sysid: int) -> None:
        self.sysid = sysid
        self.done = False
        self.error: str | None = None
        self._sent_s: float | None = None
        self._attempts_left = ATTEMPTS

    @property
    def ok(self) -> bool:
        return self.done and self.error is None

    def _fail(self, reason: str) -> None:
        self.done = True
        self.error = reason

    def _succeed(self) -> None:
        self.done = True

    def requests(self) -> list[Any]:
        raise NotImplementedError

    def timeout_reason(self) -> str:
        raise NotImplementedError

    def on_param_value(self, msg: Any, now_s: float) -> None:
        raise NotImplementedError

    def on_status(self, text: str, now_s: float) -> None:
        """A STATUSTEXT of the UAV (whole, chunks joined)."""

    def poll(self, now_s: float) -> list[Any]:
        """Requests to send now (the first try, or a retry that is due)."""
        if self.done:
            return []
        if self._sent_s is not None and now_s - self._sent_s < RETRY_S:
            return []
        if self._attempts_left <= 0:
            self._fail(self.timeout_reason())
            return []
        self._attempts_left -= 1
        self._sent_s = now_s
        return self.requests()


class SetParam(ParamOp):
    def __init__(self, sysid: int, name: str, value: float) -> None:
        super().__init__(sysid)
        self.name = name
        self.value = float(value)
        self.echo: float | None = None
        self._echo_differs = False

    def requests(self) -> list[Any]:
        self._echo_differs = False
        return [mavlink.MAVLink_param_set_message(self.sysid, OBC_COMPID, self.name.encode(),
                                                  self.value, PARAM_TYPE)]

    def on_param_value(self, msg: Any, now_s: float) -> None:
        if param_name(msg.param_id) == self.name:
            self.echo = float(msg.param_value)
            if same_value(self.echo, self.value):
                self._succeed()
            else:
                self._echo_differs = True

    def on_status(self, text: str, now_s: float) -> None:
        # The OBC explains a refusal right after echoing the unchanged value (or alone, for
        # a name it does not know).
        if "refused" in text and (self._echo_differs or f"{self.name}:" in text):
            self._fail(f"UAV {self.sysid} refused {self.name} = {self.value:g}: {text}")

    def timeout_reason(self) -> str:
        seen = ("no PARAM_VALUE received" if self.echo is None
                else f"it reports {self.echo:g}")
        return (f"UAV {self.sysid}: {self.name} = {self.value:g} not confirmed after "
                f"{ATTEMPTS} tries ({seen})")


class GetParam(ParamOp):
    def __init__(self, sysid: int, name: str) -> None:
        super().__init__(sysid)
        self.name = name
        self.value: float | None = None

    def requests(self) -> list[Any]:
        return [mavlink.MAVLink_param_request_read_message(self.sysid, OBC_COMPID,
                                                           self.name.encode(), -1)]

    def on_param_value(self, msg: Any, now_s: float) -> None:
        if param_name(msg.param_id) == self.name:
            self.value = float(msg.param_value)
            self._succeed()

    def on_status(self, text: str, now_s: float) -> None:
        if "refused" in text and f"{self.name}:" in text:
            self._fail(f"UAV {self.sysid}: {text}")

    def timeout_reason(self) -> str:
        return f"UAV {self.sysid}: no value for {self.name} after {ATTEMPTS} tries"


class FetchParams(ParamOp):
    """Every parameter of one UAV, by index."""

    def __init__(self, sysid: int) -> None:
        super().__init__(sysid)
        self.values: dict[str, float] = {}
        self.index: dict[int, str] = {}
        self.count: int | None = None
        self._last_rx_s: float | None = None
        self._rounds_left = FETCH_ROUNDS

    def requests(self) -> list[Any]:
        return [mavlink.MAVLink_param_request_list_message(self.sysid, OBC_COMPID)]

    def missing(self) -> list[int]:
        if self.count is None:
            return []
        return [i for i in range(self.count) if i not in self.index]

    def on_param_value(self, msg: Any, now_s: float) -> None:
        name = param_name(msg.param_id)
        self.values[name] = float(msg.param_value)
        if 0 <= msg.param_index < 65535:
            self.index[int(msg.param_index)] = name
        self.count = int(msg.param_count)
        self._last_rx_s = now_s
        if not self.missing():
            self._succeed()

    def poll(self, now_s: float) -> list[Any]:
        if self.done or self.count is None:
            return super().poll(now_s)
        assert self._last_rx_s is not None
        if now_s - self._last_rx_s < RETRY_S or (
                self._sent_s is not None and now_s - self._sent_s < RETRY_S):
            return []
        if self._rounds_left <= 0:
            self._fail(self.timeout_reason())
            return []
        self._rounds_left -= 1
        self._sent_s = now_s
        return [mavlink.MAVLink_param_request_read_message(self.sysid, OBC_COMPID, b"", i)
                for i in self.missing()[:FETCH_BATCH]]

    def timeout_reason(self) -> str:
        if self.count is None:
            return f"UAV {self.sysid}: no parameters received after {ATTEMPTS} requests"
        return f"UAV {self.sysid}: received {len(self.index)} of {self.count} parameters"


class ParamClient:
    """The operations in flight; messages from each UAV go to its operations."""

    def __init__(self) -> None:
        self.ops: list[ParamOp] = []
        self._chunks: dict[int, StatusChunks] = {}

    def add(self, op: ParamOp) -> ParamOp:
        self.ops.append(op)
        return op

    def on_message(self, msg: Any, now_s: float) -> None:
        kind = msg.get_type()
        if kind not in ("PARAM_VALUE", "STATUSTEXT"):
            return
        src = msg.get_srcSystem()
        text = None
        if kind == "STATUSTEXT":
            text = self._chunks.setdefault(src, StatusChunks()).add(msg)
            if text is None:
                return
        for op in self.ops:
            if not op.done and op.sysid == src:
                if text is None:
                    op.on_param_value(msg, now_s)
                else:
                    op.on_status(text, now_s)

    def poll(self, now_s: float) -> list[tuple[int, Any]]:
        """(sysid, request) pairs due now; finished operations are forgotten."""
        out = [(op.sysid, m) for op in self.ops for m in op.poll(now_s)]
        self.ops = [op for op in self.ops if not op.done]
        return out

    @property
    def busy(self) -> bool:
        return any(not op.done for op in self.ops)
