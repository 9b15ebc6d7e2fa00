"""The OPC UA server of the rig (asyncua): its address space, the status updates, the methods
and the alarms as OPC UA Alarms & Conditions.

Address space (node ids in the rig's namespace `RIG_NS`, string ids that name the path):

    Objects/Machines                        (Machinery:Machines)
      Jumbo                                 the machine; HasNotifier: the alarm events
        Identification                      (DI:Identification) OPC 40001-1 (manufacturer,
                                            model, serial number, year, software revision, ...)
        MachineryBuildingBlocks             (Machinery:) Organizes the building blocks below
        MachineryItemState/CurrentState     (Machinery:) OPC 40001-1: NotAvailable |
                                            OutOfService | NotExecuting | Executing
        MachineryOperationMode/CurrentState (Machinery:) OPC 40001-1: None | Maintenance |
                                            Setup | Processing
        Status                              the rig's own state, mode, control location, panel
        Joints/<actuator>                   position, target, reference, velocity, valve
                                            command, chamber pressures, mode, fault, ...
        PumpStation                         supply pressure, oil temperature, frequency, state
        Round                               plan, holes done / left, current hole, estimated end
        Alarms                              counts; one AlarmConditionType node per alarm
        Commands                            one method per command (jumboctl.hmi._commands)
        Diagnostics                         the runtime's lateness, scan time, overruns
        Carrier                             (a carrier runtime only) name, boom count, the
                                            proximity now (boom-boom, boom-tunnel, boom-body
                                            distances, closest pair) and its minima since start,
                                            the slow-down and stop distances
        Booms/<boom name>                   (a carrier runtime only) one object per boom:
                                            Index, BoomModel and mount properties;
          Status                            state, mode, move, round state and hole, jog
          Proximity                         distance to the nearest other boom, to the tunnel
                                            and the carrier body; speed override (0..1) and
                                            StoppedShort (the proximity guard stopped it)
          Joints/<actuator>                 as the machine's Joints
          Commands                          MoveToHole(HoleId, Mode), Stop(): this boom's

On a carrier the machine-level nodes stay (a single-boom client reads them unchanged) and are
boom 0's, as the runtime's top-level status is; its Stop stops every boom, its MoveToHole takes
an optional third argument Boom (Int32 index; omitted or -1: boom 0), refused with
BadInvalidArgument outside 0..n-1. The per-boom methods are the ones to use: the object is the
boom (the OPC UA way: a client browses Booms and calls a boom's method with the same arguments
on any boom, never a bare index); the index form serves scripts that address booms by number.
A refused argument's reason (the runtime's message: key, value, allowed range) is in the
method result's InputArgumentDiagnosticInfos (AdditionalInfo) of that argument.

An alarm of a carrier's boom is a condition of its own per boom (Alarms/<boom>.<code>.<source>,
its SourceNode that boom's actuator or the boom); Acknowledge acknowledges it on that boom only.

Every analogue value is an AnalogItemType variable with EngineeringUnits (UNECE Rec. 20
codes, OPC 10000-8, EUInformation) and EURange. The OPC Foundation's DI and Machinery NodeSet2 files
are not loaded (not available offline): the identification objects carry the specifications'
BrowseNames in their namespaces (http://opcfoundation.org/UA/DI/,
http://opcfoundation.org/UA/Machinery/) but are of BaseObjectType, and their node ids are in
the rig's namespace.

Alarms (OPC 10000-9): each alarm instance (code, source) of the rig's alarm device is an
AlarmConditionType condition; every change of its ISA-18.2 state is an event emitted by the
Server object and the machine (ActiveState, AckedState, Retain, Severity from the priority:
CRITICAL 900, HIGH 700, MEDIUM 500, LOW 300). Acknowledge (i=9111) on a condition sends the
rig's `acknowledge` command for that (code, source); ConditionRefresh replays the retained
conditions (asyncua).

Methods run the HMI's commands through the rig service's command path (`aexecute`), validated
with the HMI's pydantic models and rate-limited per user as the HTTP API is (the stops never
are); roles are the HMI's (jumboctl.opcua._security).
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as dt
import logging
import math
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from asyncua import Server, ua
from asyncua.common import event_objects
from asyncua.server.event_generator import EventGenerator
from pydantic import ValidationError

from jumboctl.errors import ParameterError
from jumboctl.hmi._auth import Identity, RateLimiter, TokenStore, is_loopback
from jumboctl.hmi._commands import COMMANDS, UNLIMITED
from jumboctl.hmi._service import CommandError
from jumboctl.opcua._rig import rig_info
from jumboctl.opcua._security import (
    CALLER,
    CallerRules,
    RigUserManager,
    may_call,
    server_certificate,
    watch_x509,
)

_log = logging.getLogger("jumboctl.opcua")

DI_NS = "http://opcfoundation.org/UA/DI/"
MACHINERY_NS = "http://opcfoundation.org/UA/Machinery/"
RIG_NS = "urn:jumboctl:opcua:rig"
APP_URI = "urn:jumboctl:opcua:server"
UNITS_NS = "http://www.opcfoundation.org/UA/units/un/cefact"

#: unit -> (UNECE Rec. 20 common code, symbol, name)
UNITS: dict[str, tuple[str, str, str]] = {
    "m": ("MTR", "m", "metre"),
    "rad": ("C81", "rad", "radian"),
    "m/s": ("MTS", "m/s", "metre per second"),
    "rad/s": ("2A", "rad/s", "radian per second"),
    "V": ("VLT", "V", "volt"),
    "Pa": ("PAL", "Pa", "pascal"),
    "K": ("KEL", "K", "kelvin"),
    "Hz": ("HTZ", "Hz", "hertz"),
    "s": ("SEC", "s", "second"),
}
#: wall time over which Diagnostics' percentiles are taken (s)
DIAG_WINDOW_S = 10.0
#: alarm priority -> OPC UA severity (1..1000)
SEVERITY = {"CRITICAL": 900, "HIGH": 700, "MEDIUM": 500, "LOW": 300}
#: CommandError status -> OPC UA status code of the method call
_STATUS = {
    404: ua.StatusCodes.BadNotFound,
    409: ua.StatusCodes.BadInvalidState,
    422: ua.StatusCodes.BadInvalidArgument,
    429: ua.StatusCodes.BadTooManyOperations,
    503: ua.StatusCodes.BadResourceUnavailable,
}

_S = ua.VariantType.String
_D = ua.VariantType.Double
_B = ua.VariantType.Boolean
_I = ua.VariantType.Int32
_U = ua.VariantType.UInt32
_L = ua.VariantType.LocalizedText
_T = ua.VariantType.DateTime


def unit_id(code: str) -> int:
    """The UnitId of a UNECE common code (OPC 10000-8: its characters as bytes, big-endian)."""
    return int.from_bytes(code.encode("ascii"), "big")


def eu_information(unit: str) -> ua.EUInformation:
    """EngineeringUnits of ``unit`` (a key of `UNITS`)."""
    code, sym, name = UNITS[unit]
    return ua.EUInformation(
        NamespaceUri=UNITS_NS, UnitId=unit_id(code),
        DisplayName=ua.LocalizedText(sym), Description=ua.LocalizedText(name),
    )  # fmt: skip


@dataclass(frozen=True)
class OpcUaConfig:
    """What `jumboctl opcua` serves (SI). anonymous: read-only anonymous sessions allowed;
    insecure_loopback: also offer the None security policy (loopback hosts only); trust: a
    folder of client application certificates (PEM or DER), the only ones accepted (None:
    any client certificate opens a channel, and the user's credentials decide)."""

    host: str = "127.0.0.1"
    port: int = 4840
    pki: str = "out/opcua/pki"
    anonymous: bool = False
    insecure_loopback: bool = False
    update_hz: float = 20.0
    manufacturer: str = "jumboctl project (simulated rig)"
    serial_number: str = "SIM-0001"
    year_of_construction: int = 2026
    max_sessions: int = 50
    trust: str | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.port, int) and 0 < self.port <= 65535):
            raise ParameterError("port", self.port, "1..65535")
        if not (math.isfinite(self.update_hz) and 1.0 <= self.update_hz <= 50.0):
            raise ParameterError("update_hz", self.update_hz, "1 <= update_hz <= 50")
        if not (1900 <= self.year_of_construction <= 2200):
            raise ParameterError("year_of_construction", self.year_of_construction, "1900..2200")
        if not (1 <= self.max_sessions <= 1000):
            raise ParameterError("max_sessions", self.max_sessions, "1..1000")
        if self.insecure_loopback and not is_loopback(self.host):
            why = "a loopback host (127.0.0.1, ::1, localhost) with --insecure-loopback"
            raise ParameterError("host", self.host, why)

    @property
    def endpoint(self) -> str:
        """The endpoint URL clients connect to."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"opc.tcp://{host}:{self.port}/jumboctl/"


@dataclass
class _Var:
    node: ua.NodeId
    vtype: ua.VariantType
    last: Any = field(default=None)


@dataclass
class _Condition:
    node: ua.NodeId
    code: str
    source: str
    state: str = "NORMAL"
    priority: str = "MEDIUM"
    event_ids: list[bytes] = field(default_factory=list)
    boom: int | None = None  # a carrier's boom index (None: one boom)


def _share_monitored_values() -> None:
    """asyncua deep-copies a variable's DataValue into every monitored item it notifies (to
    keep the previous value for the change test): 20 clients with 26 items each at 20 Hz are
    10^4 deep copies a second, most of the server's CPU. This server never changes a DataValue
    once written (every update writes a new one, and asyncua's notifications already share
    it), so the items keep a reference instead. Applied once, for this process's asyncua."""
    from asyncua.server import monitored_item_service as mis

    cls = mis.MonitoredItemValues
    if getattr(cls, "_jumboctl_shared", False) or not hasattr(cls, "set_current_datavalue"):
        return

    def set_current_datavalue(self: Any, cur_val: ua.DataValue) -> None:
        self.old_dvalue = self.current_dvalue
        self.current_dvalue = cur_val

    cls.set_current_datavalue = set_current_datavalue
    cls._jumboctl_shared = True


class RigOpcServer:
    """The OPC UA server of one rig service (module docstring). ``svc`` is what
    `jumboctl.opcua.make_service` returns, started by the caller."""

    def __init__(
        self,
        svc: Any,
        cfg: OpcUaConfig,
        tokens: TokenStore | None = None,
        user_certificates: dict[bytes, Identity] | None = None,
    ) -> None:
        self.svc = svc
        self.cfg = cfg
        self.users = RigUserManager(tokens, user_certificates, cfg.anonymous)
        _share_monitored_values()
        self.server = Server(user_manager=self.users)
        watch_x509(self.server.iserver)
        self.info = rig_info(svc)
        self._vars: dict[str, _Var] = {}
        self._conds: dict[tuple[str, str], _Condition] = {}
        self._joint_nodes: dict[str, ua.NodeId] = {}
        self._last_x: dict[str, tuple[float, float]] = {}
        #: a carrier's booms (info's carrier block; empty: one boom) and their nodes
        self.booms: list[dict[str, Any]] = list((self.info.get("carrier") or {}).get("booms")
                                                or [])  # fmt: skip
        self._boom_nodes: list[ua.NodeId] = []
        self._boom_joint_nodes: list[dict[str, ua.NodeId]] = []
        self._seq = -1
        self._task: asyncio.Task[None] | None = None
        self._events: EventGenerator | None = None
        self._machine_events: EventGenerator | None = None
        self.ns = 0
        self.cert_path: Path | None = None
        self.cert_made = False
        self.updates = 0
        self.update_s = 0.0
        self._diag_last: int | None = None
        rc = getattr(svc, "cfg", None)
        self.limiter = RateLimiter(getattr(rc, "command_rate", 20.0),
                                   getattr(rc, "command_burst", 40.0))  # fmt: skip

    # ---- set-up ---------------------------------------------------------------------------
    async def init(self) -> None:
        """Build the server: security, namespaces, address space (not yet listening)."""
        cfg = self.cfg
        srv = self.server
        srv.iserver.bind_condition_methods = True  # ConditionRefresh (OPC 10000-9)
        await srv.init()
        srv.set_endpoint(cfg.endpoint)
        srv.set_server_name(f"jumboctl rig {self.info['rig']}")
        await srv.set_application_uri(APP_URI)
        srv.product_uri = "urn:jumboctl"
        srv.manufacturer_name = "jumboctl"
        from jumboctl import __version__

        await srv.set_build_info(
            "urn:jumboctl", "jumboctl", "jumboctl OPC UA server", __version__, "0",
            dt.datetime.now(dt.UTC),
        )  # fmt: skip
        self.cert_path, key_path, self.cert_made = server_certificate(
            Path(cfg.pki), APP_URI, [cfg.host]
        )
        await srv.load_certificate(str(self.cert_path))
        await srv.load_private_key(str(key_path))
        if cfg.trust is not None:
            from asyncua.crypto.truststore import TrustStore
            from asyncua.crypto.validator import CertificateValidator, CertificateValidatorOptions

            if not Path(cfg.trust).is_dir():
                raise ParameterError("trust", cfg.trust, "a folder of client certificates")
            store = TrustStore([Path(cfg.trust)], [])
            await store.load()
            opts = (CertificateValidatorOptions.TRUSTED_VALIDATION
                    | CertificateValidatorOptions.PEER_CLIENT)  # fmt: skip
            srv.set_certificate_validator(CertificateValidator(opts, store))
        policies = [ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt]
        if cfg.insecure_loopback:
            policies.append(ua.SecurityPolicyType.NoSecurity)
        srv.set_security_policy(policies, permission_ruleset=CallerRules())
        tokens: list[type] = [ua.UserNameIdentityToken, ua.X509IdentityToken]
        if cfg.anonymous:
            tokens.append(ua.AnonymousIdentityToken)
        srv.set_identity_tokens(tokens)
        from asyncua.server.internal_session import InternalSession

        InternalSession.max_connections = cfg.max_sessions
        self.di = await srv.register_namespace(DI_NS)
        self.mach = await srv.register_namespace(MACHINERY_NS)
        self.ns = await srv.register_namespace(RIG_NS)
        await self._build()

    def nid(self, path: str) -> ua.NodeId:
        """The node id of ``path`` in the rig's namespace."""
        return ua.NodeId(path, self.ns)

    async def _add(self, item: ua.AddNodesItem) -> ua.NodeId:
        res = await self.server.iserver.isession.add_nodes([item])
        res[0].StatusCode.check()
        return res[0].AddedNodeId

    async def _obj(
        self, parent: ua.NodeId, path: str, name: str, ns: int | None = None,
        tdef: int = ua.ObjectIds.BaseObjectType, ref: int = ua.ObjectIds.HasComponent,
        desc: str = "",
    ) -> ua.NodeId:  # fmt: skip
        it = ua.AddNodesItem()
        it.RequestedNewNodeId = self.nid(path)
        it.BrowseName = ua.QualifiedName(name, self.ns if ns is None else ns)
        it.NodeClass = ua.NodeClass.Object
        it.ParentNodeId = parent
        it.ReferenceTypeId = ua.NodeId(ref)
        it.TypeDefinition = ua.NodeId(tdef)
        a = ua.ObjectAttributes()
        a.DisplayName = ua.LocalizedText(name)
        a.Description = ua.LocalizedText(desc or name)
        a.EventNotifier = 0
        it.NodeAttributes = a
        return await self._add(it)

    async def _var(
        self, parent: ua.NodeId, path: str, name: str, value: Any, vtype: ua.VariantType,
        desc: str, ns: int | None = None, unit: str | None = None,
        rng: tuple[float, float] | None = None, prop: bool = False, key: str | None = None,
    ) -> ua.NodeId:  # fmt: skip
        """A read-only variable (AnalogItemType when it has a unit), or a property."""
        it = ua.AddNodesItem()
        it.RequestedNewNodeId = self.nid(path)
        it.BrowseName = ua.QualifiedName(name, self.ns if ns is None else ns)
        it.NodeClass = ua.NodeClass.Variable
        it.ParentNodeId = parent
        if prop:
            it.ReferenceTypeId = ua.NodeId(ua.ObjectIds.HasProperty)
            it.TypeDefinition = ua.NodeId(ua.ObjectIds.PropertyType)
        else:
            it.ReferenceTypeId = ua.NodeId(ua.ObjectIds.HasComponent)
            tdef = ua.ObjectIds.AnalogItemType if unit else ua.ObjectIds.BaseDataVariableType
            it.TypeDefinition = ua.NodeId(tdef)
        a = ua.VariableAttributes()
        a.DisplayName = ua.LocalizedText(name)
        a.Description = ua.LocalizedText(desc)
        a.DataType = ua.NodeId(vtype.value)
        a.Value = ua.Variant(value, vtype)
        a.ValueRank = ua.ValueRank.Scalar
        a.ArrayDimensions = None
        a.AccessLevel = a.UserAccessLevel = ua.AccessLevel.CurrentRead.mask
        a.WriteMask = a.UserWriteMask = 0
        a.MinimumSamplingInterval = 1000.0 / self.cfg.update_hz
        it.NodeAttributes = a
        node = await self._add(it)
        if unit is not None:
            eu = ua.Variant(eu_information(unit), ua.VariantType.ExtensionObject)
            await self._prop(node, f"{path}.EngineeringUnits", "EngineeringUnits", eu,
                             ua.ObjectIds.EUInformation)  # fmt: skip
        if rng is not None:
            r = ua.Variant(ua.Range(Low=float(rng[0]), High=float(rng[1])),
                           ua.VariantType.ExtensionObject)  # fmt: skip
            await self._prop(node, f"{path}.EURange", "EURange", r, ua.ObjectIds.Range)
        if key is not None:
            self._vars[key] = _Var(node, vtype, value)
        return node

    async def _prop(
        self, parent: ua.NodeId, path: str, name: str, v: ua.Variant, dtype: int
    ) -> None:
        it = ua.AddNodesItem()
        it.RequestedNewNodeId = self.nid(path)
        it.BrowseName = ua.QualifiedName(name, 0)
        it.NodeClass = ua.NodeClass.Variable
        it.ParentNodeId = parent
        it.ReferenceTypeId = ua.NodeId(ua.ObjectIds.HasProperty)
        it.TypeDefinition = ua.NodeId(ua.ObjectIds.PropertyType)
        a = ua.VariableAttributes()
        a.DisplayName = ua.LocalizedText(name)
        a.DataType = ua.NodeId(dtype)
        a.Value = v
        a.ValueRank = ua.ValueRank.Scalar if not isinstance(v.Value, list) else 1
        a.AccessLevel = a.UserAccessLevel = ua.AccessLevel.CurrentRead.mask
        it.NodeAttributes = a
        await self._add(it)

    async def _method(
        self, parent: ua.NodeId, path: str, name: str, desc: str,
        fn: Callable[..., Awaitable[Any]], inputs: list[ua.Argument], outputs: list[ua.Argument],
    ) -> ua.NodeId:  # fmt: skip
        it = ua.AddNodesItem()
        it.RequestedNewNodeId = self.nid(path)
        it.BrowseName = ua.QualifiedName(name, self.ns)
        it.NodeClass = ua.NodeClass.Method
        it.ParentNodeId = parent
        it.ReferenceTypeId = ua.NodeId(ua.ObjectIds.HasComponent)
        a = ua.MethodAttributes()
        a.DisplayName = ua.LocalizedText(name)
        a.Description = ua.LocalizedText(desc)
        a.Executable = a.UserExecutable = True
        it.NodeAttributes = a
        node = await self._add(it)
        ext = ua.VariantType.ExtensionObject
        if inputs:
            await self._prop(node, f"{path}.InputArguments", "InputArguments",
                             ua.Variant(inputs, ext), ua.ObjectIds.Argument)  # fmt: skip
        if outputs:
            await self._prop(node, f"{path}.OutputArguments", "OutputArguments",
                             ua.Variant(outputs, ext), ua.ObjectIds.Argument)  # fmt: skip
        self.server.iserver.isession.add_method_callback(node, fn)
        return node

    async def _build(self) -> None:
        info = self.info
        objects = ua.NodeId(ua.ObjectIds.ObjectsFolder)
        machines = await self._obj(objects, "Machines", "Machines", self.mach,
                                   ua.ObjectIds.FolderType, ua.ObjectIds.Organizes,
                                   "The machines of this server (OPC 40001-1)")  # fmt: skip
        m = await self._obj(machines, "Jumbo", "Jumbo", tdef=ua.ObjectIds.BaseObjectType,
                            ref=ua.ObjectIds.Organizes,
                            desc=f"Drill jumbo boom rig '{info['rig']}'")  # fmt: skip
        self.machine = m
        # -- OPC 40001-1 identification
        from jumboctl import __version__

        cfg = self.cfg
        ident = await self._obj(m, "Jumbo.Identification", "Identification", self.di,
                                desc="Machine identification (OPC 40001-1)")  # fmt: skip
        rows: list[tuple[str, Any, ua.VariantType, int]] = [
            ("Manufacturer", ua.LocalizedText(cfg.manufacturer), _L, self.di),
            ("ManufacturerUri", "urn:jumboctl", _S, self.di),
            ("Model", ua.LocalizedText(f"jumboctl rig {info['rig']}"), _L, self.di),
            ("ProductCode", info["rig"], _S, self.di),
            ("SerialNumber", cfg.serial_number, _S, self.di),
            ("ProductInstanceUri", f"urn:jumboctl:rig:{info['rig']}:{cfg.serial_number}", _S,
             self.di),
            ("SoftwareRevision", __version__, _S, self.di),
            ("DeviceClass", "Tunnel drill jumbo (face drilling rig)", _S, self.di),
            ("YearOfConstruction", cfg.year_of_construction, ua.VariantType.UInt16, self.mach),
        ]  # fmt: skip
        for name, value, vt, ns in rows:
            await self._var(ident, f"Jumbo.Identification.{name}", name, value, vt,
                            f"{name} (OPC 40001-1)", ns=ns, prop=True)  # fmt: skip
        bb = await self._obj(m, "Jumbo.MachineryBuildingBlocks", "MachineryBuildingBlocks",
                             self.mach, ua.ObjectIds.FolderType)  # fmt: skip
        st = await self._obj(m, "Jumbo.MachineryItemState", "MachineryItemState", self.mach,
                             desc="OPC 40001-1 machine state")  # fmt: skip
        await self._var(st, "Jumbo.MachineryItemState.CurrentState", "CurrentState",
                        ua.LocalizedText("NotAvailable"), _L,
                        "NotAvailable | OutOfService | NotExecuting | Executing",
                        ns=0, key="machinery_state")  # fmt: skip
        om = await self._obj(m, "Jumbo.MachineryOperationMode", "MachineryOperationMode",
                             self.mach, desc="OPC 40001-1 operation mode")  # fmt: skip
        await self._var(om, "Jumbo.MachineryOperationMode.CurrentState", "CurrentState",
                        ua.LocalizedText("None"), _L,
                        "None | Maintenance | Setup (manual) | Processing (auto)",
                        ns=0, key="machinery_mode")  # fmt: skip
        for target in (ident, st, om):
            await self.server.get_node(bb).add_reference(target, ua.ObjectIds.Organizes)
        # -- the rig's own status
        s = await self._obj(m, "Jumbo.Status", "Status", desc="Rig state, mode, control")
        for name, vt, v0, desc, key in [
            ("State", _S, "", "Supervisor state: safe_stop | ready | active", "state"),
            ("StateReason", _S, "", "Why the rig is in its state", "state_reason"),
            ("OperationMode", _S, "", "Operator mode: auto | manual", "operation"),
            ("ControlLocation", _S, "", "Station holding control (cab | remote | office | "
             "opcua; empty: nobody)", "control_holder"),
            ("ControlHolderName", _S, "", "Who holds control", "control_holder_name"),
            ("ControlRequest", _S, "", "A pending hand-over request: station and name",
             "control_request"),
            ("EStopOK", _B, False, "Cab e-stop circuit closed", "estop_ok"),
            ("EnablingDevice", _B, False, "Enabling device held", "enable"),
            ("SelectedHole", _S, "", "The selected hole of the plan", "selected_hole"),
            ("MoveState", _S, "", "The coordinated move: running | done | aborted", "move"),
            ("Error", _S, "", "An error that stopped the rig thread", "error"),
        ]:  # fmt: skip
            await self._var(s, f"Jumbo.Status.{name}", name, v0, vt, desc, key=key)
        await self._var(s, "Jumbo.Status.RigTime", "RigTime", 0.0, _D, "Rig time", unit="s",
                        rng=(0.0, 1e9), key="t_s")  # fmt: skip
        await self._var(s, "Jumbo.Status.Speed", "Speed", float(info["speed"]), _D,
                        "Rig time per wall time (simulation)", key="speed")  # fmt: skip
        # -- joints
        jf = await self._obj(m, "Jumbo.Joints", "Joints", tdef=ua.ObjectIds.FolderType,
                             desc="The boom's actuators")  # fmt: skip
        self._joint_nodes = await self._joints(jf, "Jumbo.Joints", "j", info["actuators"])
        # -- pump station
        ps = await self._obj(m, "Jumbo.PumpStation", "PumpStation", desc="Power pack")
        await self._var(ps, "Jumbo.PumpStation.State", "State", "", _S, "Pump state",
                        key="pump.state")  # fmt: skip
        await self._var(ps, "Jumbo.PumpStation.Reason", "Reason", "", _S, "Why",
                        key="pump.reason")  # fmt: skip
        for name, key, unit, rng, desc in [
            ("SupplyPressure", "p_supply_Pa", "Pa", (0.0, 40e6), "Supply pressure"),
            ("OilTemperature", "t_oil_K", "K", (233.15, 393.15), "Oil temperature"),
            ("Frequency", "frequency_Hz", "Hz", (0.0, 400.0), "Motor frequency"),
            ("FrequencySetpoint", "frequency_set_Hz", "Hz", (0.0, 400.0), "Frequency setpoint"),
        ]:
            await self._var(ps, f"Jumbo.PumpStation.{name}", name, 0.0, _D, desc, unit=unit,
                            rng=rng, key=f"pump.{key}")  # fmt: skip
        # -- the round
        r = await self._obj(m, "Jumbo.Round", "Round", desc="The drilling round")
        for name, vt, v0, desc, key in [
            ("PlanId", _S, "", "Drill plan id", "round.plan_id"),
            ("RoundId", _S, "", "Round id", "round.round_id"),
            ("State", _S, "", "prepared | running | paused | done | aborted", "round.state"),
            ("Phase", _S, "", "Phase of the current hole", "round.phase"),
            ("CurrentHole", _S, "", "The hole being positioned or drilled", "round.current"),
            ("NextHole", _S, "", "The next hole to drill", "round.next_hole"),
            ("HolesPlanned", _U, 0, "Holes in the plan", "round.total"),
            ("HolesDone", _U, 0, "Holes drilled", "round.done"),
            ("HolesSkipped", _U, 0, "Holes skipped", "round.skipped"),
            ("HolesLeft", _U, 0, "Holes still to drill", "round.left"),
            ("EstimatedEnd", _T, dt.datetime(1601, 1, 1, tzinfo=dt.UTC),
             "Estimated end of the round (UTC; the minimum date when unknown)", "round.end"),
        ]:  # fmt: skip
            await self._var(r, f"Jumbo.Round.{name}", name, v0, vt, desc, key=key)
        await self._var(r, "Jumbo.Round.Elapsed", "Elapsed", 0.0, _D, "Round clock", unit="s",
                        rng=(0.0, 1e6), key="round.t_round_s")  # fmt: skip
        await self._var(r, "Jumbo.Round.EstimatedTimeLeft", "EstimatedTimeLeft", math.nan, _D,
                        "Estimated time to finish (NaN: unknown)", unit="s", rng=(0.0, 1e6),
                        key="round.eta_s")  # fmt: skip
        # -- alarms
        al = await self._obj(m, "Jumbo.Alarms", "Alarms", desc="The alarm device (ISA-18.2)")
        self.alarms_node = al
        await self._var(al, "Jumbo.Alarms.ActiveCount", "ActiveCount", 0, _U,
                        "Active alarms (UNACK or ACKED)", key="alarms.active")  # fmt: skip
        await self._var(al, "Jumbo.Alarms.UnackedCount", "UnackedCount", 0, _U,
                        "Unacknowledged alarms (UNACK or RTN_UNACK)", key="alarms.unacked")
        # -- diagnostics
        dg = await self._obj(m, "Jumbo.Diagnostics", "Diagnostics", desc="The runtime's timing")
        for name, unit, desc, key in [
            ("LatenessP99", "s", "Tick start lateness, 99th percentile of the last 10 s",
             "diag.late_p99"),
            ("LatenessMax", "s", "Tick start lateness, maximum of the last 10 s",
             "diag.late_max"),
            ("ScanP99", "s", "Scan time, 99th percentile of the last 10 s", "diag.scan_p99"),
        ]:
            await self._var(dg, f"Jumbo.Diagnostics.{name}", name, 0.0, _D, desc, unit=unit,
                            rng=(0.0, 1.0), key=key)  # fmt: skip
        for name, desc, key in [
            ("Ticks", "Supervision ticks run", "diag.ticks"),
            ("Overruns", "Ticks that overran the watchdog", "diag.overruns"),
            ("Sessions", "OPC UA sessions open", "diag.sessions"),
        ]:
            await self._var(dg, f"Jumbo.Diagnostics.{name}", name, 0, _U, desc, key=key)
        if self.booms:  # a carrier runtime
            await self._build_carrier(m)
        # -- commands
        await self._build_methods(m)
        # -- events: the Server object and the machine notify
        await self.server.get_node(m).set_event_notifier([ua.EventNotifier.SubscribeToEvents])
        await self.server.get_node(al).set_event_notifier([ua.EventNotifier.SubscribeToEvents])
        srv_node = ua.NodeId(ua.ObjectIds.Server)
        await self.server.get_node(srv_node).add_reference(m, ua.ObjectIds.HasNotifier)
        await self.server.get_node(m).add_reference(al, ua.ObjectIds.HasNotifier)
        self._events = await self._generator(srv_node)
        self._machine_events = await self._generator(m)
        self.server.link_method(
            self.server.get_node(ua.NodeId(ua.ObjectIds.AcknowledgeableConditionType_Acknowledge)),
            self._acknowledge,
        )

    async def _joints(
        self, folder: ua.NodeId, path: str, key: str, actuators: list[dict[str, Any]]
    ) -> dict[str, ua.NodeId]:
        """One object per actuator under ``folder`` (nodes ``path.<name>``, keys
        ``key.<name>.<value>``); returns name -> node."""
        nodes: dict[str, ua.NodeId] = {}
        for a in actuators:
            n, u = a["name"], a["unit"]
            p = f"{path}.{n}"
            j = await self._obj(folder, p, n, desc=f"Actuator {n} ({a['group']})")
            nodes[n] = j
            xr = (a["x_min_m"], a["x_max_m"])
            span = xr[1] - xr[0]
            pr = (a.get("p_min_Pa", 0.0), a.get("p_max_Pa", 40e6))
            um = a.get("u_max_V", 10.0)
            await self._var(j, f"{p}.Group", "Group", a["group"], _S, "Boom group", prop=True)
            for name, k, unit, rng, desc in [
                ("Position", "x_m", u, xr, "Measured position"),
                ("Target", "target_m", u, xr, "Target of the running move"),
                ("Reference", "ref_m", u, xr, "Position reference of the controller"),
                ("Velocity", "v", u + "/s", (-span, span), "Measured velocity (from "
                 "successive status snapshots)"),
                ("FollowingError", "following_error_m", u, (-span, span),
                 "Reference minus position"),
                ("ValveCommand", "valve_V", "V", (-um, um), "Proportional valve command"),
                ("PressureA", "p_a_Pa", "Pa", pr, "Chamber A (piston side) pressure"),
                ("PressureB", "p_b_Pa", "Pa", pr, "Chamber B (rod side) pressure"),
            ]:  # fmt: skip
                await self._var(j, f"{p}.{name}", name, 0.0, _D, desc, unit=unit, rng=rng,
                                key=f"{key}.{n}.{k}")  # fmt: skip
            for name, k, desc in [
                ("Mode", "mode", "Joint mode: off | hold | auto | jog | fault"),
                ("Fault", "fault", "Joint fault (none if healthy)"),
                ("SensorStatus", "sensor_status", "Position sensor status"),
            ]:
                await self._var(j, f"{p}.{name}", name, "", _S, desc, key=f"{key}.{n}.{k}")
        return nodes

    async def _build_carrier(self, m: ua.NodeId) -> None:
        """A carrier runtime's Carrier object and one object per boom (module docstring)."""
        car = self.info["carrier"]
        cn = await self._obj(m, "Jumbo.Carrier", "Carrier",
                             desc=f"The carrier '{car['name']}' and its booms' proximity")
        await self._var(cn, "Jumbo.Carrier.Name", "Name", str(car["name"]), _S,
                        "Carrier data set", prop=True)  # fmt: skip
        await self._var(cn, "Jumbo.Carrier.BoomCount", "BoomCount", len(self.booms), _U,
                        "Booms on the carrier", prop=True)  # fmt: skip
        prox = car.get("proximity") or {}
        for name, k, desc in [
            ("StopDistance", "stop_distance_m", "A boom stops short before this distance"),
            ("SlowDistance", "slow_distance_m", "Speeds scale down inside this distance"),
        ]:
            await self._var(cn, f"Jumbo.Carrier.{name}", name, _num(prox.get(k)), _D, desc,
                            unit="m", rng=(0.0, 10.0), key=f"carrier.{k}")  # fmt: skip
        for name, k, desc in [
            ("BoomBoomDistance", "prox.boom_boom_m", "Minimum distance between two booms now"),
            ("BoomTunnelDistance", "prox.boom_tunnel_m", "Minimum boom-tunnel distance now"),
            ("BoomBodyDistance", "prox.boom_body_m", "Minimum boom-carrier body distance now"),
            ("MinBoomBoomDistance", "min.boom_boom_m",
             "Minimum boom-boom distance since start"),
            ("MinBoomTunnelDistance", "min.boom_tunnel_m",
             "Minimum boom-tunnel distance since start"),
            ("MinBoomBodyDistance", "min.boom_body_m",
             "Minimum boom-carrier body distance since start"),
        ]:  # fmt: skip
            await self._var(cn, f"Jumbo.Carrier.{name}", name, math.nan, _D,
                            desc + " (NaN: nothing to measure)", unit="m", rng=(0.0, 100.0),
                            key=f"carrier.{k}")  # fmt: skip
        await self._var(cn, "Jumbo.Carrier.ClosestPair", "ClosestPair", "", _S,
                        "The two booms (and their parts) nearest each other now",
                        key="carrier.pair")  # fmt: skip
        bf = await self._obj(m, "Jumbo.Booms", "Booms", tdef=ua.ObjectIds.FolderType,
                             desc="The booms of the carrier, one object each")  # fmt: skip
        for i, b in enumerate(self.booms):
            bn = b["name"]
            p = f"Jumbo.Booms.{bn}"
            bo = await self._obj(bf, p, bn, desc=f"Boom {i} ({bn}) of the carrier")
            self._boom_nodes.append(bo)
            mount = b.get("mount") or {}
            await self._var(bo, f"{p}.Index", "Index", i, _U,
                            "The boom's index (the HTTP API's and MoveToHole's Boom)",
                            prop=True)  # fmt: skip
            await self._var(bo, f"{p}.BoomModel", "BoomModel", str(b.get("boom") or ""), _S,
                            "Boom-model data set", prop=True)  # fmt: skip
            for name, k, desc in [("MountX", "x", "Mount x in the rig frame (forward), m"),
                                  ("MountY", "y", "Mount y in the rig frame (left), m"),
                                  ("MountZ", "z", "Mount z in the rig frame (up), m"),
                                  ("MountYaw", "yaw", "Mount yaw about z, rad")]:  # fmt: skip
                await self._var(bo, f"{p}.{name}", name, float(mount.get(k, 0.0)), _D, desc,
                                prop=True)  # fmt: skip
            st = await self._obj(bo, f"{p}.Status", "Status", desc=f"Boom {bn}'s state")
            for name, vt, v0, desc, k in [
                ("State", _S, "", "Supervisor state: safe_stop | ready | active", "state"),
                ("StateReason", _S, "", "Why the boom is in its state", "state_reason"),
                ("OperationMode", _S, "", "Operator mode: auto | manual", "operation"),
                ("MoveState", _S, "", "The boom's move: running (empty: none)", "move"),
                ("LastMoveState", _S, "", "The newest move's state: done | aborted | ...",
                 "last_move"),
                ("RoundState", _S, "", "The boom in the carrier round (waiting | moving | "
                 "drilling | ...)", "round_state"),
                ("CurrentHole", _S, "", "The boom's hole in the round", "hole"),
                ("Jogging", _B, False, "A jog of one of its actuators runs", "jogging"),
            ]:  # fmt: skip
                await self._var(st, f"{p}.Status.{name}", name, v0, vt, desc, key=f"b{i}.{k}")
            await self._var(st, f"{p}.Status.DrillTravel", "DrillTravel", 0.0, _D,
                            "Measured drill travel on the feed", unit="m", rng=(0.0, 10.0),
                            key=f"b{i}.travel")  # fmt: skip
            pr = await self._obj(bo, f"{p}.Proximity", "Proximity",
                                 desc=f"Boom {bn}'s distances and proximity guard")  # fmt: skip
            for name, k, desc in [
                ("DistanceToBooms", "per_boom_m", "Distance to the nearest other boom"),
                ("DistanceToTunnel", "per_boom_tunnel_m", "Distance to the tunnel wall"),
                ("DistanceToBody", "per_boom_body_m", "Distance to the carrier body"),
            ]:
                await self._var(pr, f"{p}.Proximity.{name}", name, math.nan, _D,
                                desc + " (NaN: nothing to measure)", unit="m",
                                rng=(0.0, 100.0), key=f"b{i}.{k}")  # fmt: skip
            await self._var(pr, f"{p}.Proximity.SpeedOverride", "SpeedOverride", 1.0, _D,
                            "Speed scale of the proximity guard (1: full speed, 0: held)",
                            key=f"b{i}.speed_override")  # fmt: skip
            await self._var(pr, f"{p}.Proximity.StoppedShort", "StoppedShort", False, _B,
                            "The proximity guard stopped the boom short of the stop distance",
                            key=f"b{i}.stopped")  # fmt: skip
            jf = await self._obj(bo, f"{p}.Joints", "Joints", tdef=ua.ObjectIds.FolderType,
                                 desc=f"Boom {bn}'s actuators")  # fmt: skip
            acts = b.get("actuators") or self.info["actuators"]
            self._boom_joint_nodes.append(await self._joints(jf, f"{p}.Joints", f"b{i}.j", acts))
            c = await self._obj(bo, f"{p}.Commands", "Commands",
                                desc=f"Boom {bn}'s commands")  # fmt: skip
            out = _outputs()
            hole = [_arg("HoleId", _S, "A hole of the loaded plan"),
                    _arg("Mode", _S, "sequenced | sync (empty: sequenced)")]  # fmt: skip
            for bname, cmd, inputs, desc in [
                ("MoveToHole", "move_to_hole", hole,
                 f"Move boom {bn} to a hole of the plan (checked against the other booms)"),
                ("Stop", "stop", [], f"Stop boom {bn} (controlled stop)"),
            ]:  # fmt: skip
                role = COMMANDS[cmd][1]
                await self._method(c, f"{p}.Commands.{bname}", bname, f"{desc} (role: {role})",
                                   self._handler(cmd, inputs, boom=i), inputs, out)  # fmt: skip

    async def _generator(self, node: ua.NodeId) -> EventGenerator:
        gen = EventGenerator(self.server.iserver.isession)
        await gen.init(event_objects.AlarmCondition(), node)
        return gen

    # ---- methods --------------------------------------------------------------------------
    async def _build_methods(self, m: ua.NodeId) -> None:
        c = await self._obj(m, "Jumbo.Commands", "Commands",
                            desc="The rig's commands (validated as the HTTP API does)")  # fmt: skip
        self.commands_node = c
        out = _outputs()
        hole = _arg("HoleId", _S, "A hole of the loaded plan")
        move = [hole, _arg("Mode", _S, "sequenced | sync (empty: sequenced)")]
        if self.booms:  # a carrier: the boom by index, optional (module docstring)
            n = len(self.booms)
            move.append(_arg("Boom", _I, f"The boom's index 0..{n - 1} (optional; omitted or "
                             "-1: boom 0); or call Booms/<boom>/Commands/MoveToHole"))
        spec: list[tuple[str, str, list[ua.Argument], str]] = [
            ("MoveToHole", "move_to_hole", move, "Coordinated move to a hole of the plan"),
            ("SelectHole", "select_hole", [_arg("HoleId", _S, "A hole (empty: none)")],
             "Select a hole of the plan"),
            ("RoundStart", "round_start", [], "Start the drilling round"),
            ("RoundPause", "round_pause", [], "Pause the round"),
            ("RoundResume", "round_resume", [], "Resume the round"),
            ("RoundAbort", "round_abort", [], "Abort the round"),
            ("Stop", "stop", [], "Stop every motion of every boom (controlled stop)"),
            ("Reset", "reset", [], "Reset after a safe stop"),
            ("EStop", "estop", [], "E-stop: the program's safe stop (any role)"),
            ("PumpStart", "pump_start", [], "Start the power pack"),
            ("PumpStop", "pump_stop", [], "Stop the power pack"),
            ("SetOperationMode", "operation", [_arg("Mode", _S, "auto | manual")],
             "Operator mode"),
            ("AcknowledgeAlarm", "acknowledge",
             [_arg("Code", _S, "Alarm code (empty: every alarm)"),
              _arg("Source", _S, "Alarm source (empty: every source)")],
             "Acknowledge alarms"),
            ("ControlTake", "control_take", [], "Take control (or request it)"),
            ("ControlAccept", "control_accept", [], "Hand control to the requester"),
            ("ControlRefuse", "control_refuse", [], "Refuse the hand-over request"),
            ("ControlRelease", "control_release", [], "Release control"),
        ]  # fmt: skip
        for bname, cmd, inputs, desc in spec:
            if cmd not in COMMANDS:  # control_* arrive with the runtime process (issue 19)
                continue
            role = COMMANDS[cmd][1]
            await self._method(c, f"Jumbo.Commands.{bname}", bname,
                               f"{desc} (role: {role})", self._handler(cmd, inputs),
                               inputs, out)  # fmt: skip

    def _handler(
        self, cmd: str, inputs: list[ua.Argument], boom: int | None = None
    ) -> Callable[..., Awaitable[Any]]:
        names = [a.Name for a in inputs]

        async def call(parent: ua.NodeId, *args: ua.Variant) -> Any:
            return await self._command(cmd, names, args, boom)

        return call

    async def _command(
        self, cmd: str, names: list[str], args: tuple[ua.Variant, ...], boom: int | None = None
    ) -> Any:
        """Run ``cmd`` with the method's arguments (``boom``: a boom object's method)."""
        user = CALLER.get()
        model, role = COMMANDS[cmd]
        if not may_call(user, role):
            return ua.StatusCode(ua.StatusCodes.BadUserAccessDenied)
        assert user is not None and user.identity is not None
        if names and names[-1] == "Boom" and len(args) == len(names) - 1:
            names = names[:-1]  # the optional boom index omitted
        if len(args) < len(names):
            return ua.StatusCode(ua.StatusCodes.BadArgumentsMissing)
        if len(args) > len(names):
            return ua.StatusCode(ua.StatusCodes.BadTooManyArguments)
        kw: dict[str, Any] = {} if boom is None else {"boom": boom}
        fields = {"HoleId": "hole_id", "Mode": "mode", "Code": "code", "Source": "source",
                  "Boom": "boom"}  # fmt: skip
        for name, v in zip(names, args, strict=True):
            val = v.Value if isinstance(v, ua.Variant) else v
            if name == "Boom":
                if not isinstance(val, int) or isinstance(val, bool):
                    return _bad_args(len(names), names.index(name),
                                     ua.StatusCodes.BadTypeMismatch)  # fmt: skip
                if val != -1:
                    kw["boom"] = int(val)
                continue
            if not isinstance(val, str):
                return _bad_args(len(names), names.index(name), ua.StatusCodes.BadTypeMismatch)
            if val != "" or (name == "HoleId" and cmd == "move_to_hole"):
                kw[fields[name]] = val
        try:
            a = model.model_validate(kw)
        except ValidationError as exc:
            loc = str(exc.errors()[0]["loc"][0]) if exc.errors() else ""
            rev = {v: k for k, v in fields.items()}
            k = names.index(rev[loc]) if rev.get(loc) in names else 0
            return _bad_args(len(names), k, ua.StatusCodes.BadInvalidArgument)
        who = user.identity
        if cmd not in UNLIMITED and not self.limiter.allow(who.source):
            return ua.StatusCode(ua.StatusCodes.BadTooManyOperations)
        if cmd == "estop":  # past every queue first (the runtime takes it before its next tick)
            self.svc.request_estop(f"OPC UA e-stop ({who.name})")
        try:
            ack = await self.svc.aexecute(cmd, a, who, f"opcua:{who.name}")
        except CommandError as exc:
            _log.info("OPC UA %s by %s refused: %s", cmd, who.name, exc.detail)
            if cmd == "estop":
                why = "e-stop requested; the rig takes it before its next tick"
                return [ua.Variant(True, _B), ua.Variant(why, _S), ua.Variant(-1, _I)]
            return _refused(exc, names, fields)
        mid = ack.get("move_id")
        return [
            ua.Variant(bool(ack["accepted"]), _B),
            ua.Variant(str(ack.get("reason") or ""), _S),
            ua.Variant(-1 if mid is None else int(mid), _I),
        ]

    async def _acknowledge(self, parent: ua.NodeId, *args: ua.Variant) -> Any:
        """Acknowledge (OPC 10000-9) of a condition: the rig's `acknowledge` command."""
        cond = next((c for c in self._conds.values() if c.node == parent), None)
        if cond is None:
            return ua.StatusCode(ua.StatusCodes.BadConditionNotEnabled
                                 if parent is None else ua.StatusCodes.BadNodeIdUnknown)
        user = CALLER.get()
        if not may_call(user, COMMANDS["acknowledge"][1]):
            return ua.StatusCode(ua.StatusCodes.BadUserAccessDenied)
        assert user is not None and user.identity is not None
        if len(args) != 2:
            return ua.StatusCode(ua.StatusCodes.BadArgumentsMissing if len(args) < 2
                                 else ua.StatusCodes.BadTooManyArguments)  # fmt: skip
        event_id = args[0].Value if isinstance(args[0], ua.Variant) else args[0]
        if bytes(event_id or b"") not in cond.event_ids:
            return ua.StatusCode(ua.StatusCodes.BadEventIdUnknown)
        if cond.state not in ("UNACK", "RTN_UNACK"):
            return ua.StatusCode(ua.StatusCodes.BadConditionBranchAlreadyAcked)
        model = COMMANDS["acknowledge"][0]
        who = user.identity
        try:
            ack = await self.svc.aexecute(
                "acknowledge", model(code=cond.code, source=cond.source, boom=cond.boom), who,
                f"opcua:{who.name}",
            )  # fmt: skip
        except CommandError as exc:
            return ua.StatusCode(_STATUS.get(exc.status, ua.StatusCodes.BadInternalError))
        if not ack["accepted"]:
            return ua.StatusCode(ua.StatusCodes.BadConditionBranchAlreadyAcked)
        return []

    # ---- running --------------------------------------------------------------------------
    async def start(self) -> None:
        """Listen, and follow the rig's status at update_hz."""
        await self.server.start()
        await self.apply_async(self.svc.snapshot)
        self._task = asyncio.create_task(self._follow(), name="jumboctl-opcua-update")

    async def stop(self) -> None:
        """Stop following and listening (the rig service is the caller's)."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        await self.server.stop()

    async def _follow(self) -> None:
        period = 1.0 / self.cfg.update_hz
        next_diag = 0.0
        while True:
            t0 = time.perf_counter()
            try:
                snap = self.svc.snapshot
                if snap[0] != self._seq:
                    await self.apply_async(snap)
                if t0 >= next_diag:
                    next_diag = t0 + 1.0
                    await self._diagnostics()
            except asyncio.CancelledError:
                raise
            except Exception:  # never let one bad snapshot end the updates
                _log.exception("OPC UA status update failed")
            dt_s = time.perf_counter() - t0
            self.update_s += dt_s
            await asyncio.sleep(max(0.0, period - dt_s))

    async def apply_async(self, snap: tuple[int, float, dict[str, Any], str]) -> None:
        """Write the values of one status snapshot and emit the alarm events it implies."""
        seq, t_wall, data, _ = snap
        if not data:
            return
        self._seq = seq
        self.updates += 1
        ts = dt.datetime.fromtimestamp(t_wall, dt.UTC)
        vals = self._values(data, t_wall)
        for key, v in vals.items():
            var = self._vars.get(key)
            if var is None or v == var.last or (v != v and var.last != var.last):
                continue
            var.last = v
            dv = ua.DataValue(ua.Variant(v, var.vtype), SourceTimestamp=ts, ServerTimestamp=ts)
            await self.server.write_attribute_value(var.node, dv)
        await self._alarms(data.get("alarms") or [], ts)

    def _values(self, d: dict[str, Any], t_wall: float) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k in ("state", "state_reason", "operation", "selected_hole", "error"):
            out[k] = str(d.get(k) or "")
        out["t_s"] = float(d.get("t_s") or 0.0)
        out["speed"] = float(d.get("speed") or 0.0)
        ctl = d.get("control") or {}
        req = ctl.get("request") or None
        out["control_holder"] = str(ctl.get("holder") or "")
        out["control_holder_name"] = str(ctl.get("holder_name") or "")
        out["control_request"] = "" if not req else f"{req.get('station')} {req.get('name')}"
        panel = d.get("panel") or {}
        out["estop_ok"] = bool(panel.get("estop_ok"))
        out["enable"] = bool(panel.get("enable"))
        mv = d.get("move") or {}
        out["move"] = str(mv.get("state") or "")
        rn = d.get("round") or {}
        out["machinery_state"] = ua.LocalizedText(_machinery_state(d, mv, rn))
        out["machinery_mode"] = ua.LocalizedText(
            {"auto": "Processing", "manual": "Setup"}.get(str(d.get("operation")), "None")
        )
        t = float(d.get("t_s") or 0.0)
        self._joint_values(d.get("joints") or [], "j", "", t, out)
        pump = d.get("pump") or {}
        out["pump.state"] = str(pump.get("state") or "")
        out["pump.reason"] = str(pump.get("reason") or "")
        for k in ("p_supply_Pa", "t_oil_K", "frequency_Hz", "frequency_set_Hz"):
            out[f"pump.{k}"] = _num(pump.get(k))
        counts = rn.get("counts") or {}
        total = sum(int(v) for v in counts.values())
        done = int(rn["done"] if rn.get("done") is not None else counts.get("drilled", 0))
        skipped = int(counts.get("skipped", 0))
        left = int(rn["left"] if rn.get("left") is not None else max(0, total - done - skipped))
        for k in ("plan_id", "round_id", "state", "phase", "current", "next_hole"):
            out[f"round.{k}"] = str(rn.get(k) or "")
        out["round.total"], out["round.done"] = total, done
        out["round.skipped"], out["round.left"] = skipped, left
        out["round.t_round_s"] = _num(rn.get("t_round_s"))
        eta = rn.get("eta_s")
        out["round.eta_s"] = math.nan if eta is None else float(eta)
        speed = float(d.get("speed") or 1.0)
        out["round.end"] = (dt.datetime(1601, 1, 1, tzinfo=dt.UTC) if eta is None
                            else dt.datetime.fromtimestamp(t_wall + float(eta) / speed, dt.UTC))
        if self.booms:
            self._carrier_values(d, out, t)
        alarms = d.get("alarms") or []
        out["alarms.active"] = sum(a.get("state") in ("UNACK", "ACKED") for a in alarms)
        out["alarms.unacked"] = sum(a.get("state") in ("UNACK", "RTN_UNACK") for a in alarms)
        return out

    def _joint_values(self, joints: list[dict[str, Any]], key: str, vkey: str, t: float,
                      out: dict[str, Any]) -> None:  # fmt: skip
        """The values of one boom's joints (keys ``key.<name>.<value>``; the velocity from the
        previous snapshot's position, kept under ``vkey + name``)."""
        for j in joints:
            n = j["name"]
            for k in ("x_m", "target_m", "ref_m", "following_error_m", "valve_V", "p_a_Pa",
                      "p_b_Pa"):  # fmt: skip
                out[f"{key}.{n}.{k}"] = _num(j.get(k))
            for k in ("mode", "fault", "sensor_status"):
                out[f"{key}.{n}.{k}"] = str(j.get(k) or "")
            x = _num(j.get("x_m"))
            prev = self._last_x.get(vkey + n)
            if prev is not None and t > prev[0]:
                out[f"{key}.{n}.v"] = (x - prev[1]) / (t - prev[0])
                self._last_x[vkey + n] = (t, x)
            elif prev is None:
                self._last_x[vkey + n] = (t, x)

    def _carrier_values(self, d: dict[str, Any], out: dict[str, Any], t: float) -> None:
        """A carrier's values: the Carrier object's and every boom's."""
        car = d.get("carrier") or {}
        prox = car.get("proximity") or {}
        ms = car.get("min_seen") or {}
        for k in ("stop_distance_m", "slow_distance_m"):
            out[f"carrier.{k}"] = _num(car.get(k))
        for k in ("boom_boom_m", "boom_tunnel_m", "boom_body_m"):
            out[f"carrier.prox.{k}"] = _num(prox.get(k))
            out[f"carrier.min.{k}"] = _num(ms.get(k))
        pair = prox.get("pair")
        names = [b["name"] for b in self.booms]
        if pair and len(pair) == 4 and all(0 <= int(x) < len(names) for x in pair[:2]):
            out["carrier.pair"] = (f"{names[int(pair[0])]}.{pair[2]} - "
                                   f"{names[int(pair[1])]}.{pair[3]}")  # fmt: skip
        else:
            out["carrier.pair"] = ""
        for i, b in enumerate((d.get("booms") or [])[: len(self.booms)]):
            p = f"b{i}"
            for k in ("state", "state_reason", "operation", "round_state", "hole"):
                out[f"{p}.{k}"] = str(b.get(k) or "")
            out[f"{p}.move"] = str((b.get("move") or {}).get("state") or "")
            out[f"{p}.last_move"] = str((b.get("last_move") or {}).get("state") or "")
            out[f"{p}.jogging"] = bool(b.get("jog"))
            out[f"{p}.travel"] = _num(b.get("travel_measured_m"))
            out[f"{p}.speed_override"] = _num(b.get("speed_override"))
            out[f"{p}.stopped"] = bool(b.get("stopped_by_proximity"))
            for k in ("per_boom_m", "per_boom_tunnel_m", "per_boom_body_m"):
                v = prox.get(k) or []
                out[f"{p}.{k}"] = _num(v[i]) if i < len(v) else math.nan
            self._joint_values(b.get("joints") or [], f"{p}.j", f"{i}:", t, out)

    async def _diagnostics(self) -> None:
        diag = await asyncio.to_thread(self.svc.diagnostics, self._diag_last)
        if self._diag_last is None and diag.get("period_s"):  # from now on: the last 10 s
            self._diag_last = max(1, int(DIAG_WINDOW_S / float(diag["period_s"])))
        late, scan = diag.get("lateness_s") or {}, diag.get("scan_s") or {}
        now = time.time()
        vals = {
            "diag.late_p99": _num(late.get("p99")), "diag.late_max": _num(late.get("max")),
            "diag.scan_p99": _num(scan.get("p99")), "diag.ticks": int(diag.get("ticks", 0)),
            "diag.overruns": int(diag.get("overruns", 0)),
            "diag.sessions": _sessions(),
        }  # fmt: skip
        ts = dt.datetime.fromtimestamp(now, dt.UTC)
        for key, v in vals.items():
            var = self._vars[key]
            if v != var.last:
                var.last = v
                dv = ua.DataValue(ua.Variant(v, var.vtype), SourceTimestamp=ts,
                                  ServerTimestamp=ts)  # fmt: skip
                await self.server.write_attribute_value(var.node, dv)

    # ---- alarms ---------------------------------------------------------------------------
    async def _alarms(self, alarms: list[dict[str, Any]], ts: dt.datetime) -> None:
        seen: set[tuple[str, str]] = set()
        names = [b["name"] for b in self.booms]
        for a in alarms:
            boom = names.index(a["boom"]) if a.get("boom") in names else None
            src = str(a["source"]) if boom is None else f"{names[boom]}.{a['source']}"
            key = (str(a["code"]), src)
            seen.add(key)
            cond = self._conds.get(key) or await self._condition(*key, boom, str(a["source"]))
            if a.get("state") != cond.state:
                cond.state = str(a.get("state"))
                cond.priority = str(a.get("priority") or cond.priority)
                await self._emit(cond, a, ts)
        for key, cond in self._conds.items():
            if key not in seen and cond.state != "NORMAL":
                cond.state = "NORMAL"
                await self._emit(cond, {"priority": cond.priority, "text": "normal"}, ts)

    async def _condition(
        self, code: str, key: str, boom: int | None = None, source: str | None = None
    ) -> _Condition:
        """The condition node of alarm (code, source); ``key``: the source, or on a carrier
        '<boom>.<source>' (each boom's alarm a condition of its own)."""
        source = key if source is None else source
        name = f"{code}.{source}" if boom is None else f"{self.booms[boom]['name']}.{code}.{source}"
        path = f"Jumbo.Alarms.{name}"
        node = await self._obj(self.alarms_node, path, name,
                               tdef=ua.ObjectIds.AlarmConditionType,
                               desc=f"Alarm {code} of {key}")  # fmt: skip
        await self.server.get_node(node).add_reference(
            ua.NodeId(ua.ObjectIds.AcknowledgeableConditionType_Acknowledge),
            ua.ObjectIds.HasComponent,
        )
        cond = _Condition(node, code, source, boom=boom)
        self._conds[(code, key)] = cond
        return cond

    async def _emit(self, cond: _Condition, a: dict[str, Any], ts: dt.datetime) -> None:
        state = cond.state
        active = state in ("UNACK", "ACKED")
        acked = state not in ("UNACK", "RTN_UNACK")
        sev = SEVERITY.get(str(a.get("priority")), 500)
        if cond.boom is None:
            src = self._joint_nodes.get(cond.source, self.machine)
        else:
            src = self._boom_joint_nodes[cond.boom].get(cond.source,
                                                        self._boom_nodes[cond.boom])  # fmt: skip
        ids: list[bytes] = []
        # the Server object last: asyncua keeps the last event of a condition for
        # ConditionRefresh, and the Server object is where a SCADA client subscribes
        for gen in (self._machine_events, self._events):
            assert gen is not None
            ev = event_objects.AlarmCondition(sourcenode=src, severity=sev)
            ev.add_property("NodeId", cond.node, ua.VariantType.NodeId)
            ev.emitting_node = gen.event.emitting_node
            ev.SourceName = (cond.source if cond.boom is None
                             else f"{self.booms[cond.boom]['name']}.{cond.source}")  # fmt: skip
            ev.ConditionName = cond.code
            ev.ConditionClassId = ua.NodeId(ua.ObjectIds.ProcessConditionClassType)
            ev.ConditionClassName = ua.LocalizedText("Process")
            ev.Retain = state != "NORMAL"
            ev.BranchId = ua.NodeId()
            ev.Quality = ua.StatusCode(ua.StatusCodes.Good)
            ev.LastSeverity = sev
            ev.EnabledState = ua.LocalizedText("Enabled")
            setattr(ev, "EnabledState/Id", True)
            ev.ActiveState = ua.LocalizedText("Active" if active else "Inactive")
            setattr(ev, "ActiveState/Id", active)
            ev.AckedState = ua.LocalizedText("Acknowledged" if acked else "Unacknowledged")
            setattr(ev, "AckedState/Id", acked)
            ev.add_property("RigState", state, ua.VariantType.String)
            gen.event = ev
            await gen.trigger(ts, f"{cond.code} {cond.source}: {a.get('text', '')} [{state}]")
            ids.append(bytes(ev.EventId.Value))
        cond.event_ids = [*cond.event_ids, *ids][-16:]  # the events of its latest states


def _arg(name: str, vt: ua.VariantType, desc: str) -> ua.Argument:
    a = ua.Argument()
    a.Name = name
    a.DataType = ua.NodeId(vt.value)
    a.ValueRank = ua.ValueRank.Scalar
    a.ArrayDimensions = []
    a.Description = ua.LocalizedText(desc)
    return a


def _outputs() -> list[ua.Argument]:
    """The output arguments of every command method."""
    return [
        _arg("Accepted", _B, "The rig took the command"),
        _arg("Reason", _S, "Why it was refused, or what it does"),
        _arg("MoveId", _I, "The coordinated move started (-1: none)"),
    ]


def _refused(exc: CommandError, names: list[str], fields: dict[str, str]) -> Any:
    """The Bad status of a command the runtime refused; when its message names an argument
    ('boom: 5 is not ...', 'hole_id: ...'), that argument's InputArgumentResults entry is Bad
    too and its InputArgumentDiagnosticInfos carry the message (AdditionalInfo)."""
    code = _STATUS.get(exc.status, ua.StatusCodes.BadInternalError)
    key = exc.detail.split(":", 1)[0].strip()
    arg = next((n for n in names if fields.get(n) == key), None)
    if arg is None:
        return ua.StatusCode(code)
    k = names.index(arg)
    res = ua.CallMethodResult()
    res.StatusCode = ua.StatusCode(code)
    bad = ua.StatusCodes.BadOutOfRange if arg == "Boom" else ua.StatusCodes.BadInvalidArgument
    res.InputArgumentResults = [ua.StatusCode(bad if i == k else ua.StatusCodes.Good)
                                for i in range(len(names))]  # fmt: skip
    diag = [ua.DiagnosticInfo() for _ in names]
    diag[k].AdditionalInfo = exc.detail
    res.InputArgumentDiagnosticInfos = diag
    return res


def _bad_args(n: int, k: int, code: int) -> ua.CallMethodResult:
    res = ua.CallMethodResult()
    res.StatusCode = ua.StatusCode(ua.StatusCodes.BadInvalidArgument)
    res.InputArgumentResults = [ua.StatusCode(code if i == k else ua.StatusCodes.Good)
                                for i in range(n)]  # fmt: skip
    return res


def _num(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def _sessions() -> int:
    from asyncua.server.internal_session import InternalSession

    return int(InternalSession._current_connections)


def _machinery_state(d: dict[str, Any], mv: dict[str, Any], rn: dict[str, Any]) -> str:
    """OPC 40001-1 MachineryItemState from the rig's state (see the README's table)."""
    if d.get("error"):
        return "NotAvailable"
    state = d.get("state")
    if state == "safe_stop":
        return "OutOfService"
    moving = mv.get("state") == "running" or any(
        (b.get("move") or {}).get("state") == "running" for b in d.get("booms") or [])
    if state == "active" and (moving or rn.get("state") == "running"):
        return "Executing"
    return "NotExecuting"
