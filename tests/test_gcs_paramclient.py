"""The ground station's confirmed parameter operations, driven against a real OBC parameter
service (no sockets): retries, echo checks, refusals with reasons, fetch by index."""

from __future__ import annotations

import math

import pytest

from groundstation import reshape
from groundstation.paramclient import (
    ATTEMPTS,
    RETRY_S,
    FetchParams,
    GetParam,
    ParamClient,
    SetParam,
    as_float32,
)
from groundstation.signing import GcsCodec
from groundstation.swarmstate import Geometry, SwarmState, UavState
from obc import formation
from obc.mavparams import ParamService
from obc.paramdefs import new_table
from wire import fastmav
from wire.hil import OBC_COMPID, mavlink, new_mavlink


class FakeObc:
    """One OBC's parameter service behind a codec; `deliver` decides what gets through."""

    def __init__(self, sysid: int, **defaults: float) -> None:
        self.sysid = sysid
        self.table = new_table("unicycle", defaults)
        self.service = ParamService(self.table, sysid, OBC_COMPID)
        self.codec = new_mavlink(sysid, OBC_COMPID)
        self.gcs = GcsCodec()
        self.obc_parser = new_mavlink(sysid, OBC_COMPID)
        self.parser = new_mavlink(255, 190)
        self.requests: list[str] = []

    def answer(self, request: object) -> list[object]:
        """What the OBC sends back, both ways through the wire format."""
        (wire,) = self.obc_parser.parse_buffer(self.gcs.pack(request))
        self.requests.append(wire.get_type())
        reply = self.service.handle(wire)
        if reply is None:
            return []
        data = b"".join(fastmav.pack(m, self.codec) for m in reply.messages)
        return list(self.parser.parse_buffer(data) or [])


def drive(client: ParamClient, obcs: dict[int, FakeObc], until_s: float, *,
          drop: set[str] = frozenset(), step_s: float = 0.05) -> float:
    """Run the client against the OBCs in fake time; requests of a kind in `drop` are lost."""
    t = 0.0
    while t <= until_s and client.busy:
        for sysid, msg in client.poll(t):
            if msg.get_type() in drop:
                continue
            for reply in obcs[sysid].answer(msg):
                client.on_message(reply, t)
        t += step_s
    return t


def test_set_is_confirmed_by_the_echo_of_the_value_sent() -> None:
    obc = FakeObc(3)
    op = SetParam(3, "PUR_RHO", 0.4)
    client = ParamClient()
    client.add(op)
    drive(client, {3: obc}, 5.0)
    assert op.ok
    assert op.echo == as_float32(0.4)
    assert obc.table["PUR_RHO"] == as_float32(0.4)
    assert obc.requests == ["PARAM_SET"]  # confirmed at once: no retry


def test_refused_set_fails_at_once_with_the_obc_reason() -> None:
    obc = FakeObc(2)
    op = SetParam(2, "PUR_RHO", 2.0)  # PUR_RHO is in [0.001, 1]
    client = ParamClient()
    client.add(op)
    drive(client, {2: obc}, 5.0)
    assert op.done and not op.ok
    assert "outside [0.001, 1]" in op.error
    assert op.echo == 0.5  # the unchanged value was echoed
    assert obc.requests == ["PARAM_SET"]


def test_unknown_name_fails_with_reason() -> None:
    obc = FakeObc(1)
    op = SetParam(1, "NO_SUCH_PARAM", 1.0)
    client = ParamClient()
    client.add(op)
    drive(client, {1: obc}, 5.0)
    assert not op.ok and "unknown parameter" in op.error


def test_set_retries_three_times_one_second_apart_then_gives_up() -> None:
    obc = FakeObc(1)
    op = SetParam(1, "PUR_K", 0.3)
    client = ParamClient()
    client.add(op)
    t_end = drive(client, {1: obc}, 10.0, drop={"PARAM_SET"})
    assert not op.ok and "not confirmed after 3 tries" in op.error
    assert "no PARAM_VALUE" in op.error
    # tries at 0, 1, 2 s; expiry one retry period after the last try (MAVProxy's ParamSet)
    assert ATTEMPTS * RETRY_S - 0.1 <= t_end <= ATTEMPTS * RETRY_S + 0.2


def test_get_reads_by_name() -> None:
    obc = FakeObc(4, PUR_K=0.25)
    op = GetParam(4, "PUR_K")
    client = ParamClient()
    client.add(op)
    drive(client, {4: obc}, 5.0)
    assert op.ok and op.value == pytest.approx(0.25)


def test_fetch_asks_again_for_the_missing_indices() -> None:
    obc = FakeObc(1)
    op = FetchParams(1)
    client = ParamClient()
    client.add(op)
    lost = {2, 5, 7}
    t = 0.0
    while client.busy and t < 10:
        for _sysid, msg in client.poll(t):
            for reply in obc.answer(msg):
                if msg.get_type() == "PARAM_REQUEST_LIST" and reply.param_index in lost:
                    continue  # these three never arrive from the list
                client.on_message(reply, t)
        t += 0.05
    assert op.ok
    assert op.count == len(obc.table)
    assert op.values == pytest.approx(obc.table.values())
    assert obc.requests.count("PARAM_REQUEST_LIST") == 1
    assert obc.requests.count("PARAM_REQUEST_READ") == len(lost)


def _settled_state(rho: list[float], k: float, d: int, speed: float) -> SwarmState:
    """A swarm seen at the equilibrium of its gains (positions on the predicted circle)."""
    eq = formation.equilibrium(rho, d, speed, k)
    state = SwarmState(Geometry(None, (10.0, -5.0), speed), expected=len(rho))
    angle = 0.3
    for i, r in enumerate(rho, start=1):
        u = state.uavs[i] = UavState(i, 0.0)
        u.east_m = 10.0 + eq.radius_m * math.cos(angle)
        u.north_m = -5.0 + eq.radius_m * math.sin(angle)
        u.params.update(PUR_RHO=r, PUR_K=k)
        angle += eq.separations_rad[i - 1]
    return state


def test_reshape_keeps_the_radius_and_k() -> None:
    rho, k, speed = [0.5, 0.5, 0.3, 0.5], 0.2, 15.0
    state = _settled_state(rho, k, 1, speed)
    before = formation.equilibrium(rho, 1, speed, k)
    assert state.predicted().radius_m == pytest.approx(before.radius_m)
    p = reshape.plan(state, [60.0, 110.0, 80.0, 110.0])
    assert p.design.k == k
    assert p.predicted.radius_m == pytest.approx(before.radius_m, rel=1e-9)
    assert p.predicted.separations_deg == pytest.approx([60.0, 110.0, 80.0, 110.0], abs=1e-9)
    ops = reshape.operations(p)
    assert [(op.sysid, op.name) for op in ops] == [(i, "PUR_RHO") for i in range(1, 5)]
    assert [op.value for op in ops] == pytest.approx(list(p.design.rho))


def test_reshape_refuses_impossible_requests() -> None:
    state = _settled_state([0.5, 0.5, 0.5, 0.5], 0.2, 1, 15.0)
    with pytest.raises(formation.FormationError, match="3 separations for 4 UAVs"):
        reshape.plan(state, [120.0, 120.0, 120.0])
    with pytest.raises(formation.FormationError, match="not a positive multiple"):
        reshape.plan(state, [60.0, 60.0, 60.0, 60.0])
    state.uavs[2].params["PUR_K"] = 0.3
    with pytest.raises(formation.FormationError, match="PUR_K differs"):
        reshape.plan(state, [90.0, 90.0, 90.0, 90.0])


def test_param_set_message_is_real32_for_the_target() -> None:
    (msg,) = SetParam(7, "PUR_RHO", 0.4).requests()
    assert (msg.target_system, msg.target_component) == (7, OBC_COMPID)
    assert msg.param_type == mavlink.MAV_PARAM_TYPE_REAL32


def test_long_refusals_arrive_whole_in_statustext_chunks() -> None:
    obc = FakeObc(1)
    op = SetParam(1, "PUR_OMEGA_MAX", -math.inf)
    client = ParamClient()
    client.add(op)
    drive(client, {1: obc}, 5.0)
    # "PARAM refused: PUR_OMEGA_MAX: -inf is not a finite number" is 57 characters: more
    # than a STATUSTEXT holds, so it travels as two chunks of one id
    assert op.error.endswith("PARAM refused: PUR_OMEGA_MAX: -inf is not a finite number")
    assert len(obc.service.status_text("x" * 50)) == 1  # 50 characters fit (no terminator)
    chunks = obc.service.status_text("x" * 100)  # a whole number of chunks: an empty one ends
    assert [(m.id, m.chunk_seq, len(m.text)) for m in chunks] == [(2, 0, 50), (2, 1, 50),
                                                                   (2, 2, 0)]
