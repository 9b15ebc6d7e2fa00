"""The OPC UA server of a carrier runtime (two booms, issue 23) against asyncua's client: one
object per boom (its status, proximity, joints and commands), the carrier's distances, a boom's
move by its own method and by index, a bad index's Bad status with its message, an alarm of one
boom as a condition of its own. One test (its parts in order): a module fixture would be built
once per xdist worker, and a carrier runtime with its server takes seconds."""

from __future__ import annotations

import asyncio
import os
from collections.abc import Iterator
from typing import Any

import pytest
from asyncua import Client, ua

from jumboctl.hmi import HMIConfig, Identity, Role
from jumboctl.hmi._commands import InjectFault
from jumboctl.opcua import RIG_NS, make_service

from .conftest import (
    OP_TOKEN,
    VIEW_TOKEN,
    Changes,
    Rig,
    alarm_events,
    await_until,
    connect,
    start_rig,
)

TEST = Identity("cab", Role.OPERATOR)


@pytest.fixture
def car(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    """A two-boom carrier runtime (6 holes of the example plan, split among the booms) and its
    OPC UA server."""
    from jumboctl.plan import example_plan, plan_json_text

    tmp = tmp_path_factory.mktemp("opcua_carrier")
    p = example_plan()
    f = tmp / "small.json"
    f.write_text(plan_json_text(p.with_holes(p.holes[::8])), encoding="utf-8")
    svc = make_service(HMIConfig(
        speed=5.0, plan=str(f), db=str(tmp / "hmi.db"), carrier="two_boom", drill_model="side",
        drill_time_scale=0.05, allocation="split", rt_priority=20 if os.geteuid() == 0 else 0,
    ))  # fmt: skip
    svc.start()
    try:
        r = start_rig(tmp, svc=svc)
    except BaseException:
        svc.stop()
        raise
    yield r
    r.stop()
    svc.stop()


async def node(c: Client, path: str) -> Any:
    return c.get_node(ua.NodeId(path, await c.get_namespace_index(RIG_NS)))


async def read(c: Client, path: str) -> Any:
    return await (await node(c, path)).read_value()


def boom_joint(rig: Rig, i: int, name: str) -> dict[str, Any]:
    return next(j for j in rig.svc.snapshot_data["booms"][i]["joints"] if j["name"] == name)


async def browse(car: Rig) -> None:
    """The address space: an object per boom and the carrier; the single-boom nodes stay."""
    c = await connect(car, "office", VIEW_TOKEN)
    try:
        ns = await c.get_namespace_index(RIG_NS)
        booms = await node(c, "Jumbo.Booms")
        kids = {(await k.read_browse_name()).Name: k for k in await booms.get_children()}
        assert set(kids) == {"left", "right"}
        for i, name in enumerate(("left", "right")):
            assert await (await kids[name].get_child(f"{ns}:Index")).read_value() == i
            for part in ("Status", "Proximity", "Joints", "Commands"):
                await kids[name].get_child(f"{ns}:{part}")  # browses
        assert await read(c, "Jumbo.Booms.right.MountY") == pytest.approx(-0.8)
        joints = await (await node(c, "Jumbo.Booms.right.Joints")).get_children()
        names = {(await j.read_browse_name()).Name for j in joints}
        assert names == {a["name"] for a in car.svc.info()["actuators"]}
        pos = await node(c, "Jumbo.Booms.right.Joints.extension.Position")
        eu = await (await pos.get_child("0:EngineeringUnits")).read_value()
        assert eu.UnitId == 5067858  # MTR
        assert await pos.read_value() == pytest.approx(
            boom_joint(car, 1, "extension")["x_m"], abs=2e-3)
        assert await read(c, "Jumbo.Booms.right.Joints.tilt.PressureA") == pytest.approx(
            boom_joint(car, 1, "tilt")["p_a_Pa"], rel=0.05)
        # the single-boom nodes stay: boom 0's
        top = await read(c, "Jumbo.Joints.extension.Position")
        assert top == pytest.approx(boom_joint(car, 0, "extension")["x_m"], abs=2e-3)
        d = car.svc.snapshot_data
        prox = d["carrier"]["proximity"]
        assert await read(c, "Jumbo.Carrier.BoomCount") == 2
        assert await read(c, "Jumbo.Carrier.StopDistance") == d["carrier"]["stop_distance_m"]
        assert await read(c, "Jumbo.Carrier.BoomBoomDistance") == pytest.approx(
            prox["boom_boom_m"], abs=0.02)
        assert await read(c, "Jumbo.Carrier.MinBoomBoomDistance") <= await read(
            c, "Jumbo.Carrier.BoomBoomDistance") + 1e-9
        assert "left" in await read(c, "Jumbo.Carrier.ClosestPair")
        assert await read(c, "Jumbo.Booms.right.Proximity.DistanceToBooms") == pytest.approx(
            prox["per_boom_m"][1], abs=0.02)
        assert await read(c, "Jumbo.Booms.left.Proximity.SpeedOverride") == 1.0
        assert await read(c, "Jumbo.Booms.left.Proximity.StoppedShort") is False
        args = await (await node(c, "Jumbo.Commands.MoveToHole.InputArguments")).read_value()
        assert [a.Name for a in args] == ["HoleId", "Mode", "Boom"]
    finally:
        await c.disconnect()


async def move_boom_1(car: Rig) -> None:
    """Boom 1 moves by its own method (a subscription follows it, boom 0 stands); a bad index
    is a Bad status with the runtime's message; the index form reaches its boom."""
    c = await connect(car, "cab", OP_TOKEN)
    try:
        ns = await c.get_namespace_index(RIG_NS)
        cmds = await node(c, "Jumbo.Commands")
        for m in ("EStop", "Reset"):  # a clean start (the e-stop: a watchdog trip undone)
            await cmds.call_method(f"{ns}:{m}")
        assert await await_until(
            lambda: car.svc.snapshot_data["state"] != "safe_stop", 10.0)
        assert (await cmds.call_method(f"{ns}:PumpStart"))[0] is True
        for b in ("left", "right"):
            st = await node(c, f"Jumbo.Booms.{b}.Status.State")
            for _ in range(300):
                if await st.read_value() == "active":
                    break
                await asyncio.sleep(0.05)
            assert await st.read_value() == "active", b
        def boom1_hole() -> str | None:  # the plan is installed once it is prepared
            holes = car.svc.plan_view()["holes"]
            return next((h["hole_id"] for h in holes if h.get("boom") == 1), None)

        assert await await_until(lambda: boom1_hole() is not None, 20.0), (
            car.svc.plan_view(), car.svc.snapshot_data["round"])
        h1 = boom1_hole()
        # a bad index: BadInvalidArgument, the Boom argument BadOutOfRange, the message
        req = ua.CallMethodRequest()
        req.ObjectId = cmds.nodeid
        req.MethodId = (await cmds.get_child(f"{ns}:MoveToHole")).nodeid
        req.InputArguments = [ua.Variant(h1, ua.VariantType.String),
                              ua.Variant("", ua.VariantType.String),
                              ua.Variant(5, ua.VariantType.Int32)]  # fmt: skip
        res = (await c.uaclient.call([req]))[0]
        assert res.StatusCode.value == ua.StatusCodes.BadInvalidArgument
        assert res.InputArgumentResults[2].value == ua.StatusCodes.BadOutOfRange
        why = res.InputArgumentDiagnosticInfos[2].AdditionalInfo
        assert "boom: 5" in why and "allowed 0..1" in why, why
        with pytest.raises(ua.uaerrors.BadInvalidArgument):  # as a plain client sees it
            await cmds.call_method(f"{ns}:MoveToHole", h1, "",
                                   ua.Variant(-2, ua.VariantType.Int32))  # fmt: skip
        # boom 1's move by its own method; a subscription follows its joints
        h = Changes()
        sub = await c.create_subscription(100, h)
        names = ("rear_left", "rear_right", "extension", "swing")
        pos = [await node(c, f"Jumbo.Booms.right.Joints.{n}.Position") for n in names]
        await sub.subscribe_data_change(pos)
        await asyncio.sleep(0.3)
        n0 = len(h.values)
        x0 = [[boom_joint(car, i, n)["x_m"] for n in names] for i in (0, 1)]
        bcmds = await node(c, "Jumbo.Booms.right.Commands")
        accepted, reason, move_id = await bcmds.call_method(f"{ns}:MoveToHole", h1, "sync")
        assert accepted is True and move_id >= 1, reason
        assert await await_until(lambda: len(set(h.values[n0:])) > 5, 10.0), h.values

        def moved(i: int) -> float:
            x = [boom_joint(car, i, n)["x_m"] for n in names]
            return max(abs(a - b) for a, b in zip(x0[i], x, strict=True))

        ms = await node(c, "Jumbo.Booms.right.Status.MoveState")
        # the valves open once the pump has spun up for the move's flow
        assert await await_until(lambda: moved(1) > 2e-3, 10.0), moved(1)
        x1 = [[boom_joint(car, i, n)["x_m"] for n in names] for i in (0, 1)]
        assert max(abs(a - b) for a, b in zip(x0[0], x1[0], strict=True)) < 2e-3  # did not
        vel = [await read(c, f"Jumbo.Booms.right.Joints.{n}.Velocity") for n in names]
        assert max(abs(v) for v in vel) > 1e-3, vel
        await sub.delete()
        # the index form to boom 0, sent to boom 1's hole (boom 1 stands in the way):
        # refused by the carrier's check, with the reason (an answer, not a Bad status)
        ok, why, _ = await cmds.call_method(f"{ns}:MoveToHole", h1, "sync",
                                            ua.Variant(0, ua.VariantType.Int32))  # fmt: skip
        assert ok is False and why, why
        # boom 1's own Stop ends its move
        assert (await bcmds.call_method(f"{ns}:Stop"))[0] is True
        last = await node(c, "Jumbo.Booms.right.Status.LastMoveState")
        for _ in range(200):
            if await last.read_value() in ("aborted", "done") and not await ms.read_value():
                break
            await asyncio.sleep(0.05)
        assert await last.read_value() in ("aborted", "done")
        assert await ms.read_value() == ""
    finally:
        await c.disconnect()


async def alarm_of_boom_1(car: Rig) -> None:
    """An alarm of boom 1 is a condition of its own, acknowledged on boom 1."""
    c = await connect(car, "cab", OP_TOKEN)
    try:
        h, sub = await alarm_events(c)
        await car.svc.aexecute("inject_fault", InjectFault(
            actuator="extension", kind="open_wire", boom=1), TEST, "t")  # fmt: skip

        def found(acked: bool) -> Any:
            return h.alarm("SENSOR_FAULT", "right.extension", acked)

        assert await await_until(lambda: found(False) is not None, 10.0), h.events
        ev = found(False)
        f = ev.get_event_props_as_fields_dict()
        ns = await c.get_namespace_index(RIG_NS)
        assert f["NodeId"].Value == ua.NodeId("Jumbo.Alarms.right.SENSOR_FAULT.extension", ns)
        right_ext = ua.NodeId("Jumbo.Booms.right.Joints.extension", ns)
        assert f["SourceNode"].Value == right_ext
        ack = ua.NodeId(ua.ObjectIds.AcknowledgeableConditionType_Acknowledge)
        await c.get_node(f["NodeId"].Value).call_method(ack, ev.EventId,
                                                        ua.LocalizedText("seen"))
        assert await await_until(lambda: found(True) is not None, 10.0)
        rows = [a for a in car.svc.snapshot_data["alarms"] if a["code"] == "SENSOR_FAULT"]
        assert [(a["boom"], a["state"]) for a in rows] == [("right", "ACKED")], rows
        await sub.delete()
    finally:
        await c.disconnect()


def test_a_carrier_over_opc_ua(car: Rig) -> None:
    """The three parts above, in order, on one carrier runtime and server."""
    asyncio.run(browse(car))
    asyncio.run(move_boom_1(car))
    asyncio.run(alarm_of_boom_1(car))
