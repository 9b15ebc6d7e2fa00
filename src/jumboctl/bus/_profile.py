"""The bus profile of a rig data set: which CANopen nodes carry which process-image channels.

One table drives everything: the simulated nodes' object dictionaries and EDS files, the master's
PDO encoding and decoding, and the log decoder. Nodes (CiA 301 node-IDs):

=============  ======  ===========================================  ====================
node           id      PDO content (process-image channels)         device profile
=============  ======  ===========================================  ====================
valve.<a>      1..     RPDO1 set-point mV INT16 (0x6300.1), control CiA 408-like valve
                       word (0x6040); TPDO1 actual spool 1e-4       amplifier
                       INT16 (0x6301.1), status word (0x6041)
pos.<a>        21..    TPDO1 position INT32 (0x6004) in uA / uV /   CiA 406-like linear
                       counts, speed INT32 per s (0x6030)           (draw-wire) encoder
enc.<j>        41..    TPDO1 as pos.<a> (joint encoder counts)      CiA 406-like encoder
press.<a>      61..    TPDO1 pa, pb INT32 uA (0x9130.1/.2)          CiA 404-like AI
pump           100     RPDO1 frequency set mHz INT32 (0x60FF),      CiA 402 inverter
                       controlword (0x6040); TPDO1 frequency mHz    (profile velocity
                       (0x606C), statusword (0x6041)                mode 0x6060 = 3)
hpu            101     TPDO1 supply pressure, oil temperature uA    CiA 404-like AI +
                       (0x9130.1/.2); TPDO2 oil level 1e-4          CiA 401 DO
                       (0x9130.3); RPDO1 unload bit (0x6200.1)
panel          110     TPDO1 e-stop, enable bits (0x6000.1);        CiA 401 I/O module
                       TPDO2/3 levers 1e-4 INT16 (0x6401.n);
                       RPDO1 valve_enable, horn, lamp bits
                       (0x6200.1)
=============  ======  ===========================================  ====================

The 'axis' layout (bus_profile(cfg, 'axis')) has fewer nodes: axis.<a> (id 1..) is a CiA 408
axis valve carrying its actuator's position (TPDO1 with spool and status) and chamber pressures
(TPDO2); the pump inverter (100) also carries the hpu's PDOs; encoders and panel as above.

Where the objects differ from the device profiles' own tables (as objdictgen's DS-40x profiles
give them): the encoders' position 0x6004 is INTEGER32, not UNSIGNED32, and their speed 0x6030.1
INTEGER32, not INTEGER16 (signed positions, the NaN marker below, draw-wire speeds in counts/s
beyond 16 bits); the AI process values use CiA 404's 32-bit integer object 0x9130 (scaled
integers) rather than the REAL32 0x6130; everything else is typed as the profiles type it.

The pump inverter follows CiA 402's state machine: the master forms its controlword from the
program's ``pump.run`` (shutdown, switch on, enable operation; fault reset) and derives
``pump.running`` (operation enabled) and ``pump.fault`` from its statusword (jumboctl.bus._drive).

Values travel as scaled integers: raw = round(value·scale); a NaN (no valid value: an encoder's
line break) travels as the type's minimum and decodes to NaN. Safety-relevant nodes (pump, hpu,
panel) bring the whole rig to a safe stop when lost; the others stop their actuator's joint.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

from canopen import objectdictionary as od
from canopen.objectdictionary import datatypes as dt

from jumboctl.rig._config import RigConfig

INT16, UINT16, INT32, UINT8 = "h", "H", "i", "B"
_OD_TYPE = {INT16: dt.INTEGER16, UINT16: dt.UNSIGNED16, INT32: dt.INTEGER32, UINT8: dt.UNSIGNED8}
_MIN = {INT16: -(2**15), INT32: -(2**31), UINT16: 0, UINT8: 0}
_MAX = {INT16: 2**15 - 1, INT32: 2**31 - 1, UINT16: 2**16 - 1, UINT8: 255}

#: CiA 301 device type (0x1000): low word = device profile number, high word = type bits.
PROFILE_VALVE, PROFILE_ENCODER, PROFILE_AI, PROFILE_DRIVE, PROFILE_IO = 408, 406, 404, 402, 401
VENDOR_ID = 0x00000A5B  # jumboctl's simulated vendor (not a CiA-assigned ID)
HEARTBEAT_PERIOD = 0.05  # s, producer heartbeat time (0x1017) of every node [E]
REVISION = 0x00010000  # 0x1018.3
MASTER_ID = 0x7F  # the master's node-ID: its heartbeat is 0x77F, consumed by every node (0x1016)
BAUD_RATES = (10, 20, 50, 125, 250, 500, 800, 1000)  # kbit/s the nodes support (EDS BaudRate_*)
DEFAULT_BITRATE = 1_000_000  # bit/s


@dataclass(frozen=True)
class Signal:
    """One process-image channel in a PDO: kind ('ai'|'di'|'ao'|'do'), OD index/subindex,
    struct format, scale (raw = round(value·scale)); bit >= 0: one bit of a bit field."""

    channel: str
    kind: str
    index: int
    subindex: int
    fmt: str
    scale: float = 1.0
    bit: int = -1
    name: str = ""


@dataclass(frozen=True)
class Pdo:
    """A PDO: 'rpdo' (master -> node) or 'tpdo' (node -> master), number 1..4, its fields in
    frame order (bit fields share one field: consecutive Signals of the same index/subindex)."""

    direction: str
    number: int
    signals: tuple[Signal, ...]

    def cob_id(self, node_id: int) -> int:
        """CiA 301 pre-defined connection set: TPDOn 0x180 + 0x100(n-1), RPDOn 0x200 + ..."""
        base = 0x180 if self.direction == "tpdo" else 0x200
        return base + 0x100 * (self.number - 1) + node_id

    def fields(self) -> list[tuple[int, int, str, list[Signal]]]:
        """[(index, subindex, fmt, [signals])] in frame order."""
        out: list[tuple[int, int, str, list[Signal]]] = []
        for s in self.signals:
            if out and out[-1][0] == s.index and out[-1][1] == s.subindex and s.bit >= 0:
                out[-1][3].append(s)
            else:
                out.append((s.index, s.subindex, s.fmt, [s]))
        return out

    @property
    def struct(self) -> struct.Struct:
        """The frame layout (little endian, CiA 301)."""
        return struct.Struct("<" + "".join(f for _, _, f, _ in self.fields()))

    def encode(self, values: dict[str, float]) -> bytes:
        """Frame data from {channel: value} (missing channels: 0)."""
        raws: list[int] = []
        for _, _, fmt, sigs in self.fields():
            if sigs[0].bit >= 0:
                raws.append(sum((1 << s.bit) for s in sigs if values.get(s.channel, 0.0) >= 0.5))
            else:
                raws.append(to_raw(values.get(sigs[0].channel, 0.0), sigs[0].scale, fmt))
        return self.struct.pack(*raws)

    def decode(self, data: bytes) -> dict[str, float]:
        """{channel: value} from frame data; ValueError if the length is not the PDO's."""
        st = self.struct
        if len(data) != st.size:
            raise ValueError(f"PDO length {len(data)} != {st.size}")
        out: dict[str, float] = {}
        for raw, (_, _, fmt, sigs) in zip(st.unpack(data), self.fields(), strict=True):
            for s in sigs:
                if s.bit >= 0:
                    out[s.channel] = float((raw >> s.bit) & 1)
                else:
                    out[s.channel] = from_raw(raw, s.scale, fmt)
        return out


def to_raw(value: float, scale: float, fmt: str) -> int:
    """round(value·scale) clamped to the type; NaN -> the type's minimum (no valid value)."""
    if value != value:
        return _MIN[fmt]
    r = round(value * scale)
    return max(_MIN[fmt] + (1 if _MIN[fmt] < 0 else 0), min(_MAX[fmt], r))


def from_raw(raw: int, scale: float, fmt: str) -> float:
    """raw/scale; the signed type's minimum decodes to NaN."""
    if _MIN[fmt] < 0 and raw == _MIN[fmt]:
        return math.nan
    return raw / scale


@dataclass(frozen=True)
class NodeSpec:
    """A node: name, node-ID, profile (CiA device profile number), PDOs, the actuators it
    serves (empty: the whole rig), safety relevance, and manufacturer parameters
    (0x2000.n, {name: (subindex, value)})."""

    name: str
    node_id: int
    profile: int
    pdos: tuple[Pdo, ...]
    actuators: tuple[str, ...] = ()
    safety: bool = False
    product: str = ""
    params: dict[str, tuple[int, int]] = field(default_factory=dict)

    @property
    def device_type(self) -> int:
        """0x1000 value: profile number in the low word."""
        return self.profile

    @property
    def product_code(self) -> int:
        """0x1018.2: the profile number times 1000 plus the node-ID (unique per rig)."""
        return self.profile * 1000 + self.node_id


def _scale_sig(out: float) -> float:
    """uA per mA / uV per V (analogue transmitters) or 1 per count (encoders)."""
    return 1.0 if out == 2 else 1000.0


LAYOUTS = ("devices", "axis")


def bus_profile(cfg: RigConfig, layout: str = "devices") -> list[NodeSpec]:
    """The nodes of a rig data set: 'devices' (one node per device, the module docstring
    table) or 'axis' (fewer nodes, fewer frames: per actuator one CiA 408 axis valve that
    reads its position transducer and chamber pressures itself, as axis-control valves do;
    the pump inverter also carries the power pack's inputs and unloading valve)."""
    if layout not in LAYOUTS:
        from jumboctl.errors import ParameterError

        raise ParameterError("layout", layout, " | ".join(LAYOUTS))
    nodes = _device_nodes(cfg)
    return nodes if layout == "devices" else _axis_nodes(cfg, nodes)


def _renumber(p: Pdo, number: int) -> Pdo:
    return Pdo(p.direction, number, p.signals)


def _axis_nodes(cfg: RigConfig, dev: list[NodeSpec]) -> list[NodeSpec]:
    by = {n.name: n for n in dev}
    out: list[NodeSpec] = []
    for i, a in enumerate(a.name for a in cfg.actuators):
        v, pos, pr = by[f"valve.{a}"], by[f"pos.{a}"], by[f"press.{a}"]
        rp = next(p for p in v.pdos if p.direction == "rpdo")
        vt = next(p for p in v.pdos if p.direction == "tpdo")
        tp1 = Pdo("tpdo", 1, (pos.pdos[0].signals[0], *vt.signals))
        tp2 = _renumber(pr.pdos[0], 2)
        out.append(NodeSpec(f"axis.{a}", 1 + i, PROFILE_VALVE, (rp, tp1, tp2), (a,),
                            product="axis control valve", params=v.params))  # fmt: skip
    out += [n for n in dev if n.name.startswith("enc.")]
    pump, hpu = by["pump"], by["hpu"]
    pdos = list(pump.pdos)
    for d in ("rpdo", "tpdo"):
        k = sum(p.direction == d for p in pdos)
        for p in hpu.pdos:
            if p.direction == d:
                k += 1
                pdos.append(_renumber(p, k))
    prod = "pump inverter with power-pack I/O"
    out.append(NodeSpec("pump", pump.node_id, PROFILE_DRIVE, tuple(pdos), (), safety=True,
                        product=prod, params=pump.params))  # fmt: skip
    out.append(by["panel"])
    return out


def _device_nodes(cfg: RigConfig) -> list[NodeSpec]:
    """One node per device (the module docstring table)."""
    from jumboctl import sensors as _s

    acts = [a.name for a in cfg.actuators]
    nodes: list[NodeSpec] = []
    for i, a in enumerate(acts):
        rp = Pdo(
            "rpdo",
            1,
            (
                Signal(f"valve.{a}", "ao", 0x6300, 1, INT16, 1000.0, name="set-point"),
                Signal("valve_enable", "do", 0x6040, 0, UINT16, bit=0, name="control word"),
            ),
        )
        tp = Pdo(
            "tpdo",
            1,
            (
                Signal(f"spool.{a}", "x", 0x6301, 1, INT16, 1e4, name="actual spool"),
                Signal(f"status.{a}", "x", 0x6041, 0, UINT16, name="status word"),
            ),
        )
        nodes.append(
            NodeSpec(
                f"valve.{a}",
                1 + i,
                PROFILE_VALVE,
                (rp, tp),
                (a,),
                product="proportional valve amplifier",
                params={"max_current_mA": (1, 800), "dither_Hz": (2, 150)},
            )
        )
    for i, a in enumerate(cfg.actuators):
        out = _s.load_sensor(a.position_sensor).pack()[_s.P_OUTPUT]
        sc = _scale_sig(out)
        tp = Pdo(
            "tpdo",
            1,
            (
                Signal(f"pos.{a.name}", "ai", 0x6004, 0, INT32, sc, name="position value"),
                Signal(f"speed.{a.name}", "x", 0x6030, 1, INT32, sc, name="speed value"),
            ),
        )
        nodes.append(
            NodeSpec(
                f"pos.{a.name}",
                21 + i,
                PROFILE_ENCODER,
                (tp,),
                (a.name,),
                product="position transducer",
                params={"filter_ms": (1, 0)},
            )
        )
    for i, e in enumerate(cfg.encoders):
        tp = Pdo(
            "tpdo",
            1,
            (
                Signal(f"enc.{e.joint}", "ai", 0x6004, 0, INT32, 1.0, name="position value"),
                Signal(f"speed.enc.{e.joint}", "x", 0x6030, 1, INT32, 1.0, name="speed value"),
            ),
        )
        nodes.append(
            NodeSpec(
                f"enc.{e.joint}",
                41 + i,
                PROFILE_ENCODER,
                (tp,),
                (),
                product="rotary encoder",
                params={"filter_ms": (1, 0)},
            )
        )
    for i, a in enumerate(acts):
        tp = Pdo(
            "tpdo",
            1,
            (
                Signal(f"pa.{a}", "ai", 0x9130, 1, INT32, 1000.0, name="AI process value A"),
                Signal(f"pb.{a}", "ai", 0x9130, 2, INT32, 1000.0, name="AI process value B"),
            ),
        )
        nodes.append(
            NodeSpec(
                f"press.{a}",
                61 + i,
                PROFILE_AI,
                (tp,),
                (a,),
                product="pressure transmitter pair",
                params={"filter_ms": (1, 0)},
            )
        )
    pump = (
        Pdo(
            "rpdo",
            1,
            (
                Signal(
                    "pump.frequency_set", "ao", 0x60FF, 0, INT32, 1000.0, name="target frequency"
                ),
                Signal("pump.controlword", "x", 0x6040, 0, UINT16, name="controlword"),
            ),
        ),
        Pdo(
            "tpdo",
            1,
            (
                Signal("pump.frequency", "ai", 0x606C, 0, INT32, 1000.0, name="actual frequency"),
                Signal("pump.statusword", "x", 0x6041, 0, UINT16, name="statusword"),
            ),
        ),
    )
    nodes.append(
        NodeSpec(
            "pump",
            100,
            PROFILE_DRIVE,
            pump,
            (),
            safety=True,
            product="pump inverter",
            params={"ramp_ms": (1, 500)},
        )
    )
    hpu = (
        Pdo("rpdo", 1, (Signal("pump.unload", "do", 0x6200, 1, UINT8, bit=0, name="DO"),)),
        Pdo(
            "tpdo",
            1,
            (
                Signal("pump.pressure", "ai", 0x9130, 1, INT32, 1000.0, name="AI supply pressure"),
                Signal(
                    "pump.temperature", "ai", 0x9130, 2, INT32, 1000.0, name="AI oil temperature"
                ),
            ),
        ),
        Pdo(
            "tpdo", 2, (Signal("pump.oil_level", "ai", 0x9130, 3, INT32, 1e4, name="AI oil level"),)
        ),
    )
    nodes.append(
        NodeSpec(
            "hpu",
            101,
            PROFILE_AI,
            hpu,
            (),
            safety=True,
            product="power-pack I/O",
            params={"filter_ms": (1, 0)},
        )
    )
    panel: list[Pdo] = [
        Pdo(
            "rpdo",
            1,
            tuple(
                Signal(c, "do", 0x6200, 1, UINT8, bit=b, name="DO")
                for b, c in enumerate(("valve_enable", "alarm.horn", "alarm.lamp"))
            ),
        ),
        Pdo(
            "tpdo",
            1,
            tuple(
                Signal(c, "di", 0x6000, 1, UINT8, bit=b, name="DI")
                for b, c in enumerate(("estop_ok", "enable"))
            ),
        ),
    ]
    for k in range(0, len(acts), 4):
        panel.append(
            Pdo(
                "tpdo",
                2 + k // 4,
                tuple(
                    Signal(f"lever.{a}", "ai", 0x6401, 1 + k + j, INT16, 1e4, name=f"AI lever {a}")
                    for j, a in enumerate(acts[k : k + 4])
                ),
            )
        )
    nodes.append(
        NodeSpec(
            "panel",
            110,
            PROFILE_IO,
            tuple(panel),
            (),
            safety=True,
            product="operator panel I/O",
            params={"debounce_ms": (1, 20)},
        )
    )
    return nodes


def _var(
    name: str, index: int, sub: int, typ: int, value: int, access: str = "ro", pdo: bool = False
) -> od.ODVariable:
    v = od.ODVariable(name, index, sub)
    v.data_type = typ
    v.access_type = access
    v.default = value
    v.value = value
    v.pdo_mappable = pdo
    return v


#: Process objects that the device profiles define as a RECORD (value in sub-index 1):
#: CiA 408's VPOC set-point and actual value; every other multi-entry process object is an
#: ARRAY of one type, as the profiles define them.
_RECORDS = {0x6300: ("Value", "SI unit", "Prefix"), 0x6301: ("Value", "SI unit", "Prefix")}
ERROR_HISTORY = 8  # sub-indices of the pre-defined error field 0x1003


def object_dictionary(
    node: NodeSpec, heartbeat_ms: int, consumer_ms: int | None = None
) -> od.ObjectDictionary:
    """The node's object dictionary: CiA 301 communication objects (0x1000 device type, 0x1001
    error register, 0x1003 error history, 0x1014 COB-ID EMCY, 0x1016 consumer heartbeat time of
    the master (MASTER_ID; consumer_ms, default 3·heartbeat_ms), 0x1017 producer heartbeat
    time, 0x1018 identity, PDO communication/mapping 0x14xx/0x16xx/0x18xx/0x1Axx), the process
    objects of its PDOs (PDO-mappable), manufacturer parameters 0x2000.n (rw)."""
    if consumer_ms is None:
        consumer_ms = 3 * heartbeat_ms
    d = od.ObjectDictionary()
    d.node_id = node.node_id
    d.device_information.vendor_name = "jumboctl (simulated)"
    d.device_information.vendor_number = VENDOR_ID
    d.device_information.product_name = f"{node.product} {node.name}"
    d.device_information.product_number = node.product_code
    d.device_information.revision_number = REVISION
    d.device_information.order_code = f"JC-{node.profile}-{node.node_id:03d}"
    d.device_information.nr_of_RXPDO = sum(p.direction == "rpdo" for p in node.pdos)
    d.device_information.nr_of_TXPDO = sum(p.direction == "tpdo" for p in node.pdos)
    d.device_information.allowed_baudrates = {1000 * r for r in BAUD_RATES}
    d.add_object(_var("Device type", 0x1000, 0, dt.UNSIGNED32, node.device_type))
    d.add_object(_var("Error register", 0x1001, 0, dt.UNSIGNED8, 0))
    err = od.ODArray("Pre-defined error field", 0x1003)
    err.add_member(_var("Number of errors", 0x1003, 0, dt.UNSIGNED8, 0, "rw"))
    for k in range(1, ERROR_HISTORY + 1):
        err.add_member(_var(f"Standard error field {k}", 0x1003, k, dt.UNSIGNED32, 0))
    d.add_object(err)
    d.add_object(_var("COB-ID EMCY", 0x1014, 0, dt.UNSIGNED32, 0x80 + node.node_id))
    hbc = od.ODArray("Consumer heartbeat time", 0x1016)
    hbc.add_member(_var("Highest sub-index supported", 0x1016, 0, dt.UNSIGNED8, 1))
    hbc.add_member(_var("Consumer heartbeat time 1", 0x1016, 1, dt.UNSIGNED32,
                        (MASTER_ID << 16) | consumer_ms, "rw"))  # fmt: skip
    d.add_object(hbc)
    d.add_object(_var("Producer heartbeat time", 0x1017, 0, dt.UNSIGNED16, heartbeat_ms, "rw"))
    ident = od.ODRecord("Identity object", 0x1018)
    ident.add_member(_var("Highest sub-index supported", 0x1018, 0, dt.UNSIGNED8, 4))
    for sub, nm, val in (
        (1, "Vendor-ID", VENDOR_ID),
        (2, "Product code", node.product_code),
        (3, "Revision number", REVISION),
        (4, "Serial number", node.node_id),
    ):
        ident.add_member(_var(nm, 0x1018, sub, dt.UNSIGNED32, val))
    d.add_object(ident)
    process: dict[tuple[int, int], Signal] = {}
    for p in node.pdos:
        n = p.number - 1
        comm = 0x1800 + n if p.direction == "tpdo" else 0x1400 + n
        mapi = 0x1A00 + n if p.direction == "tpdo" else 0x1600 + n
        word = "Transmit" if p.direction == "tpdo" else "Receive"
        rec = od.ODRecord(f"{word} PDO {p.number} communication parameter", comm)
        rec.add_member(_var("Highest sub-index supported", comm, 0, dt.UNSIGNED8, 2))
        rec.add_member(_var("COB-ID", comm, 1, dt.UNSIGNED32, p.cob_id(node.node_id), "rw"))
        rec.add_member(_var("Transmission type", comm, 2, dt.UNSIGNED8, 1, "rw"))  # 1: every SYNC
        d.add_object(rec)
        m = od.ODRecord(f"{word} PDO {p.number} mapping parameter", mapi)
        flds = p.fields()
        m.add_member(_var("Number of mapped objects", mapi, 0, dt.UNSIGNED8, len(flds), "rw"))
        for k, (idx, sub, fmt, sigs) in enumerate(flds):
            val = (idx << 16) | (sub << 8) | (struct.calcsize(fmt) * 8)
            m.add_member(_var(f"Mapped object {k + 1}", mapi, k + 1, dt.UNSIGNED32, val, "rw"))
            process.setdefault((idx, sub), sigs[0])
        d.add_object(m)
    by_index: dict[int, list[tuple[int, Signal]]] = {}
    for (idx, sub), s in process.items():
        by_index.setdefault(idx, []).append((sub, s))
    for idx, members in sorted(by_index.items()):
        acc = "rww" if any(s.kind in ("ao", "do") for _, s in members) else "ro"
        if len(members) == 1 and members[0][0] == 0:
            s = members[0][1]
            d.add_object(_var(s.name or s.channel, idx, 0, _OD_TYPE[s.fmt], 0, acc, True))
            continue
        top = max(sub for sub, _ in members)
        if idx in _RECORDS:
            rec = od.ODRecord(f"Process object {idx:04X}", idx)
            rec.add_member(_var("Highest sub-index supported", idx, 0, dt.UNSIGNED8, 3))
            s = dict(members)[1]
            v, unit, prefix = _RECORDS[idx]
            rec.add_member(_var(f"{s.name} {v}".strip(), idx, 1, _OD_TYPE[s.fmt], 0, acc, True))
            rec.add_member(_var(unit, idx, 2, dt.UNSIGNED8, 0x26, "ro"))  # CiA 303-2: volt
            rec.add_member(_var(prefix, idx, 3, dt.INTEGER8, -3, "ro"))  # 10^-3: mV
            d.add_object(rec)
            continue
        arr = od.ODArray(f"Process object {idx:04X}", idx)
        arr.add_member(_var("Highest sub-index supported", idx, 0, dt.UNSIGNED8, top))
        by_sub = dict(members)
        fmt0 = members[0][1].fmt
        for sub in range(1, top + 1):
            s = by_sub.get(sub)
            nm = (s.name or s.channel) if s is not None else f"unused {sub}"
            arr.add_member(_var(nm, idx, sub, _OD_TYPE[fmt0], 0, acc, True))
        d.add_object(arr)
    if node.profile == PROFILE_DRIVE:  # CiA 402 modes of operation: profile velocity (3) only
        d.add_object(_var("Modes of operation", 0x6060, 0, dt.INTEGER8, 3, "rw", True))
        d.add_object(_var("Modes of operation display", 0x6061, 0, dt.INTEGER8, 3, "ro", True))
    rec = od.ODRecord("Manufacturer parameters", 0x2000)
    params = node.params or {"reserved": (1, 0)}
    top = max(s for s, _ in params.values())
    rec.add_member(_var("Highest sub-index supported", 0x2000, 0, dt.UNSIGNED8, top))
    for nm, (sub, val) in sorted(params.items(), key=lambda kv: kv[1][0]):
        rec.add_member(_var(nm, 0x2000, sub, dt.UNSIGNED32, val, "rw"))
    d.add_object(rec)
    return d


def export_eds(node: NodeSpec, heartbeat_ms: int) -> str:
    """The node's EDS file text (CiA 306 v1.3: jumboctl.bus._eds.write_eds)."""
    from jumboctl.bus._eds import write_eds

    return write_eds(object_dictionary(node, heartbeat_ms), f"{node.name}.eds")


def frame_bits(dlc: int) -> int:
    """Bits of a classic CAN base frame with ``dlc`` data bytes, without stuff bits (ISO
    11898-1: SOF 1, ID 11, RTR 1, IDE 1, r0 1, DLC 4, data 8·dlc, CRC 15, CRC delimiter 1,
    ACK 2, EOF 7, interframe space 3 = 47 + 8·dlc); bit stuffing adds up to ~20 %."""
    return 47 + 8 * dlc


def bus_load(nodes: list[NodeSpec], sync_hz: float, bitrate: float, heartbeat: float) -> float:
    """Share of the bit rate used by the cyclic traffic: per SYNC one SYNC frame and every
    PDO; plus one 1-byte heartbeat per node and heartbeat period (s); stuff bits excluded."""
    per_sync = frame_bits(0) + sum(frame_bits(p.struct.size) for n in nodes for p in n.pdos)
    hb = len(nodes) * frame_bits(1) / heartbeat
    return (per_sync * sync_hz + hb) / bitrate
