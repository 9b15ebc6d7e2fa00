"""The OPC UA server against asyncua's client (an independent OPC UA stack): identification,
units, subscriptions while the rig moves, roles on the methods, alarms as A&C events with
Acknowledge. One rig for the module, used in file order (it ends with an alarm and a stop)."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from asyncua import Client, ua
from asyncua.common.events import Event

import jumboctl
from jumboctl.hmi import Identity, Role
from jumboctl.hmi._commands import InjectFault
from jumboctl.opcua import DI_NS, MACHINERY_NS, RIG_NS

from .conftest import OP_TOKEN, VIEW_TOKEN, Changes, Rig, alarm_events, await_until, connect

# the test's own commands go as the OPC UA operator "cab" (its token holder, station remote):
# one holder of the control location, so that neither refuses the other's commands
TEST = Identity("cab", Role.OPERATOR)
# UnitIds of the UNECE codes as the OPC Foundation's UNECE_to_OPCUA.csv lists them
MTR, C81, PAL, VLT = 5067858, 4405297, 5259596, 5655636


async def nsi(c: Client) -> int:
    return await c.get_namespace_index(RIG_NS)


async def node(c: Client, path: str) -> Any:
    return c.get_node(ua.NodeId(path, await nsi(c)))


def joint(rig: Rig, name: str) -> dict[str, Any]:
    return next(j for j in rig.svc.snapshot_data["joints"] if j["name"] == name)


def test_the_identification_browses_as_opc_40001_1(rig: Rig) -> None:
    async def go() -> None:
        c = await connect(rig, "office", VIEW_TOKEN)
        try:
            uris = await c.get_namespace_array()
            assert DI_NS in uris and MACHINERY_NS in uris and RIG_NS in uris
            di, mach = uris.index(DI_NS), uris.index(MACHINERY_NS)
            machines = await c.nodes.objects.get_child(f"{mach}:Machines")
            kids = {(await k.read_browse_name()).Name: k for k in await machines.get_children()}
            assert "Jumbo" in kids
            ident = await kids["Jumbo"].get_child(f"{di}:Identification")
            props = {}
            for p in await ident.get_properties():
                bn = await p.read_browse_name()
                props[(bn.NamespaceIndex, bn.Name)] = await p.read_value()
            assert props[(di, "SoftwareRevision")] == jumboctl.__version__
            assert props[(di, "SerialNumber")] == rig.srv.cfg.serial_number
            assert props[(di, "Manufacturer")].Text == rig.srv.cfg.manufacturer
            assert props[(mach, "YearOfConstruction")] == rig.srv.cfg.year_of_construction
            assert "default" in props[(di, "Model")].Text
            st = await kids["Jumbo"].get_child([f"{mach}:MachineryItemState", "0:CurrentState"])
            assert (await st.read_value()).Text == "OutOfService"  # the rig powers up stopped
            om = await kids["Jumbo"].get_child([f"{mach}:MachineryOperationMode",
                                                "0:CurrentState"])  # fmt: skip
            assert (await om.read_value()).Text == "Processing"  # auto
        finally:
            await c.disconnect()

    asyncio.run(go())


def test_a_joint_reads_with_its_units_and_range(rig: Rig) -> None:
    async def go() -> None:
        c = await connect(rig, "office", VIEW_TOKEN)
        try:
            for name, unit in (("extension", MTR), ("rotation_motor", C81)):
                pos = await node(c, f"Jumbo.Joints.{name}.Position")
                x = await pos.read_value()
                assert x == pytest.approx(joint(rig, name)["x_m"], abs=2e-3)
                eu = await (await pos.get_child("0:EngineeringUnits")).read_value()
                assert eu.UnitId == unit
                assert eu.NamespaceUri == "http://www.opcfoundation.org/UA/units/un/cefact"
                rng = await (await pos.get_child("0:EURange")).read_value()
                assert rng.Low < x < rng.High
                td = await pos.read_type_definition()
                assert td == ua.NodeId(ua.ObjectIds.AnalogItemType)
            pa = await node(c, "Jumbo.Joints.tilt.PressureA")
            assert (await (await pa.get_child("0:EngineeringUnits")).read_value()).UnitId == PAL
            assert await pa.read_value() == pytest.approx(joint(rig, "tilt")["p_a_Pa"], rel=0.05)
            v = await node(c, "Jumbo.Joints.tilt.ValveCommand")
            assert (await (await v.get_child("0:EngineeringUnits")).read_value()).UnitId == VLT
            rng = await (await v.get_child("0:EURange")).read_value()
            assert (rng.Low, rng.High) == (-10.0, 10.0)
            ticks = await (await node(c, "Jumbo.Diagnostics.Ticks")).read_value()
            sessions = await node(c, "Jumbo.Diagnostics.Sessions")
            for _ in range(50):  # the diagnostics are written once a second
                if await sessions.read_value() >= 1:
                    break
                await asyncio.sleep(0.1)
            assert ticks > 0 and await sessions.read_value() >= 1
            plan = await node(c, "Jumbo.Round.PlanId")
            assert await plan.read_value() == "EXAMPLE-R001"
            assert await (await node(c, "Jumbo.Round.HolesPlanned")).read_value() == 47
            with pytest.raises(ua.UaStatusCodeError):  # read-only: a viewer cannot write
                await pos.write_value(1.0)
        finally:
            await c.disconnect()

    asyncio.run(go())


def test_a_viewer_cannot_command_and_nothing_moves(rig: Rig) -> None:
    async def go() -> None:
        c = await connect(rig, "office", VIEW_TOKEN)
        try:
            cmds = await node(c, "Jumbo.Commands")
            ns = await nsi(c)
            x0 = joint(rig, "extension")["x_m"]
            for method, args in (("Reset", ()), ("PumpStart", ()),
                                 ("MoveToHole", ("CUT01", ""))):  # fmt: skip
                with pytest.raises(ua.uaerrors.BadUserAccessDenied):
                    await cmds.call_method(f"{ns}:{method}", *args)
            await asyncio.sleep(0.3)
            assert rig.svc.snapshot_data["state"] == "safe_stop"
            assert joint(rig, "extension")["x_m"] == pytest.approx(x0, abs=1e-3)
        finally:
            await c.disconnect()

    asyncio.run(go())


def test_wrong_credentials_and_anonymous_are_refused(rig: Rig) -> None:
    async def go() -> None:
        for user, pw in (("cab", VIEW_TOKEN), ("office", "x" * 20), (None, None)):
            with pytest.raises(ua.UaError):
                c = await connect(rig, user, pw)
                await c.disconnect()

    asyncio.run(go())


def test_the_none_policy_is_refused_by_default(rig: Rig) -> None:
    async def go() -> None:
        c = Client(rig.url, timeout=5)
        eps = await c.connect_and_get_server_endpoints()
        assert eps and all(
            e.SecurityPolicyUri == "http://opcfoundation.org/UA/SecurityPolicy#Basic256Sha256"
            and e.SecurityMode == ua.MessageSecurityMode.SignAndEncrypt
            for e in eps
        )
        c = Client(rig.url, timeout=5)
        c.set_user("cab")
        c.set_password(OP_TOKEN)
        with pytest.raises((ua.UaError, OSError, TimeoutError)):
            await c.connect()

    asyncio.run(go())


def test_an_operator_moves_the_rig_and_a_subscription_follows(rig: Rig) -> None:
    async def go() -> None:
        c = await connect(rig, "cab", OP_TOKEN)
        try:
            cmds = await node(c, "Jumbo.Commands")
            ns = await nsi(c)
            assert (await cmds.call_method(f"{ns}:Reset"))[0] is True
            assert (await cmds.call_method(f"{ns}:PumpStart"))[0] is True
            state = await node(c, "Jumbo.Status.State")
            for _ in range(200):
                if await state.read_value() == "active":
                    break
                await asyncio.sleep(0.05)
            assert await state.read_value() == "active"
            h = Changes()
            sub = await c.create_subscription(100, h)  # 10 Hz
            pos = [await node(c, f"Jumbo.Joints.{n}.Position")
                   for n in ("rear_left", "rear_right", "extension")]  # fmt: skip
            await sub.subscribe_data_change(pos)
            await asyncio.sleep(0.5)
            n0 = len(h.values)
            x0 = [joint(rig, n)["x_m"] for n in ("rear_left", "rear_right", "extension")]
            accepted, reason, move_id = await cmds.call_method(f"{ns}:MoveToHole", "CUT01", "")
            assert accepted is True and move_id >= 1, reason
            ok = await await_until(lambda: len(set(h.values[n0:])) > 10, 10.0)
            assert ok, len(h.values)
            x1 = [joint(rig, n)["x_m"] for n in ("rear_left", "rear_right", "extension")]
            assert max(abs(a - b) for a, b in zip(x0, x1, strict=True)) > 2e-3  # it moved
            vel = [await (await node(c, f"Jumbo.Joints.{n}.Velocity")).read_value()
                   for n in ("rear_left", "rear_right", "extension")]  # fmt: skip
            assert max(abs(v) for v in vel) > 1e-3, vel
            ms = await node(c, "Jumbo.MachineryItemState.CurrentState")
            assert (await ms.read_value()).Text == "Executing"
            await sub.delete()
            with pytest.raises(ua.UaStatusCodeError):  # not a hole of the plan
                await cmds.call_method(f"{ns}:MoveToHole", "NOPE", "")
            with pytest.raises(ua.UaStatusCodeError):  # not a mode
                await cmds.call_method(f"{ns}:SetOperationMode", "turbo")
            assert (await cmds.call_method(f"{ns}:Stop"))[0] is True
        finally:
            await c.disconnect()

    asyncio.run(go())


def test_an_alarm_is_an_event_and_acknowledge_reaches_the_alarm_device(rig: Rig) -> None:
    async def go() -> None:
        op = await connect(rig, "cab", OP_TOKEN)
        view = await connect(rig, "office", VIEW_TOKEN)
        try:
            h, sub = await alarm_events(op)
            await rig.svc.aexecute(
                "inject_fault", InjectFault(actuator="extension", kind="open_wire"), TEST, "t"
            )

            def found(acked: bool) -> Event | None:
                return h.alarm("SENSOR_FAULT", "extension", acked)  # type: ignore[no-any-return]

            assert await await_until(lambda: found(False) is not None, 10.0), h.events
            ev = found(False)
            assert ev is not None
            f = ev.get_event_props_as_fields_dict()
            assert f["Severity"].Value == 700  # HIGH
            assert f["Retain"].Value is True and f["ActiveState/Id"].Value is True
            cond_id = f["NodeId"].Value
            ack = ua.NodeId(ua.ObjectIds.AcknowledgeableConditionType_Acknowledge)
            comment = ua.LocalizedText("seen")
            with pytest.raises(ua.uaerrors.BadUserAccessDenied):
                await view.get_node(cond_id).call_method(ack, ev.EventId, comment)
            with pytest.raises(ua.UaStatusCodeError):  # an event id it never sent
                await op.get_node(cond_id).call_method(ack, b"not-an-event", comment)
            await op.get_node(cond_id).call_method(ack, ev.EventId, comment)
            assert await await_until(lambda: found(True) is not None, 10.0)
            alarms = rig.svc.snapshot_data["alarms"]
            row = next(a for a in alarms if (a["code"], a["source"]) ==
                       ("SENSOR_FAULT", "extension"))  # fmt: skip
            assert row["state"] == "ACKED"  # the wire is still open: acknowledged, not cleared
            await sub.delete()
            # a client that connects later asks for the retained conditions (ConditionRefresh)
            h2, sub2 = await alarm_events(view)
            await view.get_node(ua.NodeId(ua.ObjectIds.ConditionType)).call_method(
                ua.NodeId(ua.ObjectIds.ConditionType_ConditionRefresh),
                ua.Variant(sub2.subscription_id, ua.VariantType.UInt32),
            )

            def refreshed() -> bool:
                for e in h2.events:
                    f = e.get_event_props_as_fields_dict()
                    if f.get("ConditionName") and f["ConditionName"].Value == "SENSOR_FAULT":
                        return f["AckedState/Id"].Value is True and f["Retain"].Value is True
                return False

            assert await await_until(refreshed, 10.0), h2.events
            await sub2.delete()
        finally:
            await op.disconnect()
            await view.disconnect()

    asyncio.run(go())


def test_a_viewer_may_estop(rig: Rig) -> None:
    async def go() -> None:
        c = await connect(rig, "office", VIEW_TOKEN)
        try:
            ns = await nsi(c)
            out = await (await node(c, "Jumbo.Commands")).call_method(f"{ns}:EStop")
            assert out[0] is True
            assert await await_until(lambda: rig.svc.snapshot_data["state"] == "safe_stop", 10)
        finally:
            await c.disconnect()

    asyncio.run(go())
