"""Simulated CANopen nodes in front of the simulated rig (the devices of jumboctl.bus._profile).

Each node is a CiA 301 slave built on a canopen.LocalNode (its object dictionary and SDO
server); NMT, heartbeat, PDOs and EMCY are this module's own, because canopen's slave neither
sends a boot-up after a reset nor restores values, answers SDO in STOPPED, and runs its heartbeat
on a timer of its own. Per node:

- **NMT** (0x000): start, stop, enter pre-operational, reset node, reset communication. A reset
  restores the communication area 0x1000..0x1FFF (reset communication) or every object (reset
  node) to its EDS default, sends the boot-up message (0x700 + id, ``00``) and enters
  PRE-OPERATIONAL. Services per state as CiA 301 allows: SDO and EMCY in PRE-OPERATIONAL and
  OPERATIONAL (not in STOPPED), PDOs only in OPERATIONAL (an RPDO received in another state is
  dropped), heartbeat and NMT in every state.
- **Heartbeat producer** per 0x1017 (ms; 0 = off), one producer whatever is written; the first
  heartbeat one period after the boot-up.
- **Heartbeat consumer** of the master (0x1016.1 = master node-ID << 16 | time ms): when the
  master's heartbeat is older than the consumer time the node sends EMCY 0x8130 (heartbeat
  error), sets the communication bit of 0x1001 and leaves OPERATIONAL for PRE-OPERATIONAL
  (CiA 301 0x1029's default): its outputs drop to the safe state (valve set-points 0 V, pump
  inverter stopped, unloading valve open, panel outputs off). Monitoring starts with the first
  heartbeat received, as CiA 301 has it.
- **PDO parameters** (0x14xx/0x16xx/0x18xx/0x1Axx) are written in PRE-OPERATIONAL and take
  effect at the next NMT start; the CiA 301 procedure is enforced with its abort codes: a write
  in OPERATIONAL 0x08000022 (present device state); a mapping changed while the PDO is valid or
  its count is not 0, 0x06010000; an object that is not mappable or of another length
  0x06040041; more than 64 bits 0x06040042; a COB-ID changed while valid, a 29-bit COB-ID or a
  transmission type other than 0..240 (synchronous) 0x06090030.
- **Process objects by SDO** read the live value (the input the node samples now, or the output
  it holds), not the EDS default.
- **EMCY** with 0x1001 (error register) and 0x1003 (error history, newest first, 8 entries;
  writing 0 to 0x1003.0 clears it, any other value 0x06090030).

CiA 301 synchronous behaviour, on every SYNC (0x080):

1. every OPERATIONAL node takes over the RPDO data received since the last SYNC into its held
   outputs (synchronous RPDOs act at the SYNC);
2. the rig's output image is formed from the held outputs: a valve's command is its set-point
   when its control word enables it; a node that is powered off or not OPERATIONAL outputs its
   safe state (above);
3. each PRE-OPERATIONAL or OPERATIONAL node checks its faults and sends EMCY on a change (0x7300
   sensor: signal in the NAMUR NE 43 failure band or NaN; 0x2310 output over-current, injected;
   0x0000 on recovery);
4. every OPERATIONAL node samples the rig's input image and sends its TPDOs.

Clock (``clock``): 'rig' (default) runs heartbeats and the consumer on the rig's time, advanced by
the master's `advance` calls, so that an in-process run is reproducible and as fast as the machine
allows; 'wall' runs them on the wall clock in a thread of their own, and advances the physics at
each SYNC by the wall time since the last one, as real devices do (`serve_nodes`, the nodes in a
process of their own). A killed node (`kill`) sends nothing and drops to its safe outputs (a lost
supply or a cut cable); `revive` boots it again, as a node does at power-up.
"""

from __future__ import annotations

import math
import struct
import threading
import time
from typing import Any

import canopen
from canopen.sdo import SdoAbortedError

from jumboctl import sensors as _s
from jumboctl.bus._drive import ENABLED, FAULT, SOD, Drive
from jumboctl.bus._profile import (
    ERROR_HISTORY,
    HEARTBEAT_PERIOD,
    MASTER_ID,
    PROFILE_DRIVE,
    PROFILE_ENCODER,
    PROFILE_VALVE,
    NodeSpec,
    Pdo,
    Signal,
    bus_profile,
    from_raw,
    object_dictionary,
    to_raw,
)
from jumboctl.hydraulics import S_V, S_XV
from jumboctl.rig._config import RigConfig
from jumboctl.rig._simrig import SimulatedRig

EMCY_SENSOR = 0x7300  # CiA 301: sensor
EMCY_OVERCURRENT = 0x2310  # CiA 301: continuous over-current at outputs
EMCY_HEARTBEAT = 0x8130  # CiA 301: life guard error or heartbeat error
EMCY_NONE = 0x0000  # error reset / no error
NMT_INIT, NMT_STOPPED, NMT_OPERATIONAL, NMT_PREOP = 0, 4, 5, 127
_START, _STOP, _PREOP, _RESET_NODE, _RESET_COMM = 0x01, 0x02, 0x80, 0x81, 0x82

ABORT_UNSUPPORTED = 0x06010000  # unsupported access to an object
ABORT_NOT_MAPPABLE = 0x06040041  # object cannot be mapped to the PDO
ABORT_PDO_LENGTH = 0x06040042  # number and length of objects exceed the PDO length
ABORT_VALUE = 0x06090030  # invalid value for parameter
ABORT_STATE = 0x08000022  # data cannot be transferred because of the present device state


def _field_raw(fmt: str, sigs: list[Signal], values: dict[str, float]) -> int:
    """The raw integer of one PDO field (a bit field or a scaled value) from channel values."""
    if sigs[0].bit >= 0:
        return sum((1 << s.bit) for s in sigs if values.get(s.channel, 0.0) >= 0.5)
    return to_raw(values.get(sigs[0].channel, 0.0), sigs[0].scale, fmt)


class _Node:
    """One simulated node's run-time state."""

    def __init__(self, spec: NodeSpec, local: canopen.LocalNode) -> None:
        self.spec = spec
        self.local = local
        self.alive = True
        self.state = NMT_INIT
        self.pending: dict[int, bytes] = {}  # RPDO COB-ID -> data since the last SYNC
        self.held: dict[str, float] = {}
        self.emcy = EMCY_NONE
        self.overcurrent = False
        self.bad_frames = 0
        self.hb_period = 0.0  # s, 0: no heartbeat
        self.next_hb = math.inf
        self.consumer = 0.0  # s, 0: no master monitoring
        self.last_master: float | None = None
        #: the objects this node can map: (index, subindex) -> (struct format, signals)
        self.fields: dict[tuple[int, int], tuple[str, list[Signal]]] = {}
        for p in spec.pdos:
            for idx, sub, fmt, sigs in p.fields():
                self.fields.setdefault((idx, sub), (fmt, list(sigs)))
        self.drive = Drive() if spec.profile == PROFILE_DRIVE else None  # CiA 402
        self.rpdos: dict[int, Pdo] = {}  # active RPDOs by COB-ID
        self.tpdos: list[tuple[int, Pdo, int]] = []  # active TPDOs: (COB-ID, PDO, every n SYNC)

    def u(self, index: int, sub: int) -> int:
        """An unsigned value of the node's object dictionary (as stored, or its default)."""
        return int.from_bytes(self.local.get_data(index, sub), "little")


class SimulatedNodes:
    """The simulated node set on a python-can bus (module docstring).

    cfg: rig data set; sim: the physics (a SimulatedRig; made from cfg if None); bus: keyword
    arguments of python-can's Bus (default the in-process virtual bus, channel 'jumboctl');
    heartbeat_period: producer heartbeat time (s); layout: 'devices' | 'axis'
    (jumboctl.bus._profile.bus_profile); clock: 'rig' | 'wall' (module docstring).
    """

    def __init__(
        self,
        cfg: RigConfig,
        sim: SimulatedRig | None = None,
        bus: dict[str, Any] | None = None,
        heartbeat_period: float = HEARTBEAT_PERIOD,
        device_type_override: dict[str, int] | None = None,
        layout: str = "devices",
        clock: str = "rig",
    ) -> None:
        if clock not in ("rig", "wall"):
            from jumboctl.errors import ParameterError

            raise ParameterError("clock", clock, "rig | wall")
        self.cfg = cfg
        self.clock = clock
        self.sim = sim if sim is not None else SimulatedRig(cfg)
        self.specs = bus_profile(cfg, layout)
        self.layout = layout
        self.heartbeat_period = heartbeat_period
        self.net = canopen.Network()
        self.net.connect(**(bus or {"interface": "virtual", "channel": "jumboctl"}))
        self.lock = threading.RLock()
        self.nodes: dict[str, _Node] = {}
        self._by_sdo: dict[int, _Node] = {}
        self._by_cob: dict[int, _Node] = {}
        hb_ms = round(heartbeat_period * 1000)
        for spec in self.specs:
            d = object_dictionary(spec, hb_ms)
            if device_type_override and spec.name in device_type_override:
                d[0x1000].default = d[0x1000].value = device_type_override[spec.name]
            local = canopen.LocalNode(spec.node_id, d)
            self.net.add_node(local)
            node = _Node(spec, local)
            self.nodes[spec.name] = node
            # this module's NMT, heartbeat and SDO gate replace canopen's slave services
            local._write_callbacks.remove(local.nmt.on_write)
            local.add_write_callback(self._write_hook(node))
            local.add_read_callback(self._read_hook(node))
            self.net.unsubscribe(local.sdo.rx_cobid, local.sdo.on_request)
            self._by_sdo[local.sdo.rx_cobid] = node
            self.net.subscribe(local.sdo.rx_cobid, self._on_sdo)
        self.net.unsubscribe(0)
        self.net.subscribe(0, self._on_nmt)
        self.net.subscribe(0x700 + MASTER_ID, self._on_master_heartbeat)
        self.net.subscribe(0x80, self._on_sync)
        self.t = self.sim.t
        self.outputs = self.sim.iomap.new_outputs()
        self.syncs = 0
        self._steps = 0
        self._due = math.inf  # the next clock time a heartbeat or a consumer check is due
        self._n_slow = max(1, round(cfg.timing.supervision_period / cfg.timing.fast_period))
        m = self.sim.iomap
        self._valve_ch = {a: m.index("ao", f"valve.{a}") for a in self.sim.names}
        # each output channel from one node (valve_enable: the panel, the valves' control
        # words gate their own coils below)
        self._out_map: list[tuple[str, int, str, _Node]] = []
        self._valve_node: dict[str, _Node] = {}
        for n in self.nodes.values():
            for p in n.spec.pdos:
                if p.direction != "rpdo":
                    continue
                for sg in p.signals:
                    if sg.channel == "valve_enable" and n.spec.profile == PROFILE_VALVE:
                        continue
                    if sg.channel.startswith("valve."):
                        self._valve_node[sg.channel[6:]] = n
                    if sg.kind in ("ao", "do"):
                        self._out_map.append((sg.kind, m.index(sg.kind, sg.channel), sg.channel, n))
            if n.drive is not None:  # the motor runs in OPERATION ENABLED only
                self._out_map.append(("do", m.index("do", "pump.run"), "pump.run", n))
        self._fault_band = {}
        for j, ch in enumerate(self.sim.sen_ch):
            p = self.sim.sp[j]
            if p[_s.P_OUTPUT] != _s.OUT_DIGITAL:
                self._fault_band[m.ai[int(ch)]] = (float(p[_s.P_FAULT_LO]), float(p[_s.P_FAULT_HI]))
        self._wall0 = time.monotonic()
        self._wall_sync: float | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if clock == "wall":
            self._thread = threading.Thread(target=self._timer, name="bus-nodes", daemon=True)
            self._thread.start()

    # ---- clock --------------------------------------------------------------------------------
    def now(self) -> float:
        """The nodes' clock (s): rig time, or wall time since the node set was made."""
        return self.t if self.clock == "rig" else time.monotonic() - self._wall0

    def _timer(self) -> None:
        # not under self.lock: a heartbeat must not wait for a SYNC's physics (it reads the
        # states as they are; a state change meanwhile shows in the next heartbeat)
        while not self._stop.is_set():
            now = self.now()
            if now >= self._due:
                self._tick(now)
            self._stop.wait(min(0.005, max(0.0005, self._due - now)))

    def _tick(self, now: float) -> None:
        """Heartbeats due and the consumer check of every live node at clock time ``now``."""
        due = math.inf
        for n in self.nodes.values():
            if not n.alive or n.state == NMT_INIT:
                continue
            if n.hb_period > 0 and now >= n.next_hb - 1e-9:
                self.net.send_message(0x700 + n.spec.node_id, bytes([n.state]))
                n.next_hb += n.hb_period
                if n.next_hb <= now:
                    n.next_hb = now + n.hb_period
            if n.hb_period > 0:
                due = min(due, n.next_hb)
            if n.consumer > 0 and n.last_master is not None:
                if now - n.last_master > n.consumer + 1e-9:
                    self._master_lost(n)
                else:
                    due = min(due, n.last_master + n.consumer + 1e-6)
        self._due = due

    def _master_lost(self, n: _Node) -> None:
        """Heartbeat consumer event (module docstring): EMCY 0x8130, 0x1001 bit 4, PRE-OP."""
        n.last_master = None
        if n.state in (NMT_OPERATIONAL, NMT_PREOP):
            self._send_emcy(n, EMCY_HEARTBEAT, 0x10)
        if n.state == NMT_OPERATIONAL:
            self._set_state(n, NMT_PREOP)

    # ---- life cycle ---------------------------------------------------------------------------
    def power_on(self) -> None:
        """Every node boots: boot-up message (0x700 + id, state 0), then PRE-OPERATIONAL."""
        with self.lock:
            for n in self.nodes.values():
                self._boot(n, True)

    def _boot(self, n: _Node, application: bool) -> None:
        """Reset (communication, and the application too if ``application``), boot-up message,
        PRE-OPERATIONAL (module docstring)."""
        n.alive = True
        store = n.local.data_store
        for idx in list(store):
            if application or idx < 0x2000:
                del store[idx]
        n.pending.clear()
        n.held.clear()
        n.emcy = EMCY_NONE
        self._set_state(n, NMT_INIT)
        self.net.send_message(0x700 + n.spec.node_id, bytes([0]))
        self._set_state(n, NMT_PREOP)
        now = self.now()
        n.hb_period = n.u(0x1017, 0) / 1000.0
        n.next_hb = now + n.hb_period if n.hb_period > 0 else math.inf
        self._read_consumer(n)
        n.last_master = None
        self._configure_pdos(n)
        self._due = min(self._due, n.next_hb)

    def _read_consumer(self, n: _Node) -> None:
        v = n.u(0x1016, 1)
        n.consumer = (v & 0xFFFF) / 1000.0 if (v >> 16) & 0x7F == MASTER_ID else 0.0

    def _set_state(self, n: _Node, state: int) -> None:
        if state != NMT_OPERATIONAL:
            n.held.clear()
            n.pending.clear()
            if n.drive is not None and n.drive.state != FAULT:  # CiA 402 0x6007: off
                n.drive.state = SOD
        n.state = state
        n.local.nmt._state = state  # canopen's view (local.nmt.state) follows

    def kill(self, name: str) -> None:
        """Node ``name`` goes silent and drops to its safe outputs (lost supply, cut cable)."""
        self.node(name).alive = False

    def revive(self, name: str) -> None:
        """Node ``name`` powers up again (boot-up message, PRE-OPERATIONAL)."""
        with self.lock:
            self._boot(self.node(name), True)

    def inject_overcurrent(self, name: str, on: bool = True) -> None:
        """Valve amplifier ``name`` (valve.<actuator>) detects an output over-current: it
        de-energises its coil and sends EMCY 0x2310 at the next SYNC."""
        n = self.node(name)
        if n.spec.profile != PROFILE_VALVE:
            raise KeyError(f"{name} is not a valve amplifier")
        n.overcurrent = on

    def node(self, name: str) -> _Node:
        """The node called ``name``; KeyError listing the names if absent."""
        try:
            return self.nodes[name]
        except KeyError:
            raise KeyError(f"no bus node {name!r}; nodes: {', '.join(self.nodes)}") from None

    def close(self) -> None:
        """Stop the timer thread and disconnect from the bus."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
        self.net.disconnect()

    # ---- physics ------------------------------------------------------------------------------
    def advance(self, dt: float) -> None:
        """Advance the rig by one fast period with the held outputs (step 2 of the docstring);
        the slow plant (loads, oil temperature) once per supervision period; on the rig clock,
        the heartbeats and consumer checks now due."""
        with self.lock:
            self._step_physics()
            if self.clock == "rig" and self.t >= self._due:
                self._tick(self.t)

    def _step_physics(self) -> None:
        self.sim.t = self.t
        self.sim.step(self.outputs)
        self._steps += 1
        if self._steps % self._n_slow == 0:
            self.sim.update_loads()
            self.sim.advance_slow(self.cfg.timing.supervision_period)
        self.t = self.sim.t

    def _advance_wall(self) -> None:
        """Wall clock: the physics catches up with the wall time since the last SYNC (at most
        50 ms, in fast periods: after a longer pause of the SYNCs the model's time lags)."""
        now = time.monotonic()
        if self._wall_sync is not None:
            dt = self.cfg.timing.fast_period
            n = min(round((now - self._wall_sync) / dt), round(0.05 / dt))
            for _ in range(n):
                self._step_physics()
        self._wall_sync = now

    # ---- PDO configuration ----------------------------------------------------------------------
    def _configure_pdos(self, n: _Node) -> None:
        """The node's active PDOs from its object dictionary (COB-ID, transmission type,
        mapping)."""
        for cob in n.rpdos:
            self._by_cob.pop(cob, None)
            self.net.unsubscribe(cob, self._on_rpdo)
        n.rpdos, n.tpdos = {}, []
        d = n.local.object_dictionary
        for comm in range(0x1400, 0x1A00):
            if comm not in d or 0x1600 <= comm < 0x1800:
                continue
            cob = n.u(comm, 1)
            if cob >> 31:
                continue  # PDO not valid
            mapi = comm + 0x200
            sigs: list[Signal] = []
            for k in range(1, n.u(mapi, 0) + 1):
                v = n.u(mapi, k)
                sigs += n.fields[(v >> 16, (v >> 8) & 0xFF)][1]
            tpdo = comm >= 0x1800
            p = Pdo("tpdo" if tpdo else "rpdo", (comm & 0x1FF) + 1, tuple(sigs))
            if tpdo:
                n.tpdos.append((cob & 0x7FF, p, max(1, n.u(comm, 2))))
            else:
                n.rpdos[cob & 0x7FF] = p
                self._by_cob[cob & 0x7FF] = n
                self.net.subscribe(cob & 0x7FF, self._on_rpdo)

    def _check_write(self, n: _Node, index: int, sub: int, value: int) -> None:
        """Refuse a PDO parameter write that CiA 301 does not allow (module docstring)."""
        if n.state == NMT_OPERATIONAL:
            raise SdoAbortedError(ABORT_STATE)
        if 0x1400 <= index < 0x1600 or 0x1800 <= index < 0x1A00:  # communication parameter
            if sub == 1:
                old = n.u(index, 1)
                if value & 0x3FFFF800:  # a 29-bit COB-ID, or bits beyond 11
                    raise SdoAbortedError(ABORT_VALUE)
                if not old >> 31 and not value >> 31 and (old & 0x7FF) != (value & 0x7FF):
                    raise SdoAbortedError(ABORT_VALUE)
            elif sub == 2 and value > 240:
                raise SdoAbortedError(ABORT_VALUE)
            return
        comm = index - 0x200
        if not n.u(comm, 1) >> 31:
            raise SdoAbortedError(ABORT_UNSUPPORTED)  # remapping a valid PDO
        if sub == 0:
            bits = 0
            for k in range(1, value + 1):
                if k not in n.local.object_dictionary[index]:
                    raise SdoAbortedError(ABORT_PDO_LENGTH)
                bits += n.u(index, k) & 0xFF
            if bits > 64:
                raise SdoAbortedError(ABORT_PDO_LENGTH)
            return
        if n.u(index, 0) != 0:
            raise SdoAbortedError(ABORT_UNSUPPORTED)
        if value:
            f = n.fields.get((value >> 16, (value >> 8) & 0xFF))
            if f is None or struct.calcsize(f[0]) * 8 != value & 0xFF:
                raise SdoAbortedError(ABORT_NOT_MAPPABLE)

    def _write_hook(self, n: _Node) -> Any:
        def hook(index: int, subindex: int, od: Any, data: bytes) -> None:
            value = int.from_bytes(data, "little")
            if 0x1400 <= index < 0x1C00:
                self._check_write(n, index, subindex, value)
            elif index == 0x6060 and n.drive is not None:
                if value != 3:  # profile velocity mode only
                    raise SdoAbortedError(ABORT_VALUE)
            elif index == 0x1003:
                if value != 0:
                    raise SdoAbortedError(ABORT_VALUE)
                n.local.data_store.pop(0x1003, None)
            elif index == 0x1017:
                n.hb_period = value / 1000.0
                n.next_hb = self.now() + n.hb_period if value else math.inf
                self._due = min(self._due, n.next_hb)
            elif index == 0x1016:
                self._due = 0.0  # re-read below, at the next tick
                n.local.data_store.setdefault(0x1016, {})[subindex] = bytes(data)
                self._read_consumer(n)
            elif (index, subindex) in n.fields:
                fmt, sigs = n.fields[(index, subindex)]
                if n.state == NMT_OPERATIONAL and sigs[0].kind in ("ao", "do"):
                    raw = struct.unpack("<" + fmt, bytes(data))[0]
                    for s in sigs:
                        n.held[s.channel] = (
                            float((raw >> s.bit) & 1) if s.bit >= 0 else from_raw(raw, s.scale, fmt)
                        )

        return hook

    def _read_hook(self, n: _Node) -> Any:
        def hook(index: int, subindex: int, od: Any) -> int | None:
            if index == 0x6061 and n.drive is not None:
                return n.u(0x6060, 0)
            f = n.fields.get((index, subindex))
            if f is None:
                return None
            fmt, sigs = f
            if sigs[0].kind in ("ao", "do") or sigs[0].channel == "pump.controlword":
                return _field_raw(fmt, sigs, n.held)
            with self.lock:
                return _field_raw(fmt, sigs, self._sample(n))

        return hook

    # ---- bus callbacks (the notifier thread) --------------------------------------------------
    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if len(data) != 2:
            return
        cmd, target = data[0], data[1]
        with self.lock:
            for n in self.nodes.values():
                if not n.alive or target not in (0, n.spec.node_id):
                    continue
                if cmd == _START and n.state in (NMT_PREOP, NMT_STOPPED):
                    self._configure_pdos(n)
                    self._set_state(n, NMT_OPERATIONAL)
                elif cmd == _STOP:
                    self._set_state(n, NMT_STOPPED)
                elif cmd == _PREOP:
                    self._set_state(n, NMT_PREOP)
                elif cmd in (_RESET_NODE, _RESET_COMM):
                    self._boot(n, cmd == _RESET_NODE)

    def _on_sdo(self, can_id: int, data: bytearray, timestamp: float) -> None:
        n = self._by_sdo[can_id]
        if n.alive and n.state in (NMT_PREOP, NMT_OPERATIONAL):
            n.local.sdo.on_request(can_id, data, timestamp)

    def _on_master_heartbeat(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self.lock:
            now = self.now()
            for n in self.nodes.values():
                if n.consumer > 0:
                    n.last_master = now
            c = min((n.consumer for n in self.nodes.values() if n.consumer > 0), default=math.inf)
            self._due = min(self._due, now + c)

    def _on_rpdo(self, can_id: int, data: bytearray, timestamp: float) -> None:
        n = self._by_cob.get(can_id)
        if n is None or not n.alive or n.state != NMT_OPERATIONAL:
            return  # CiA 301: PDOs only in OPERATIONAL
        if len(data) != n.rpdos[can_id].struct.size:
            n.bad_frames += 1
            return
        n.pending[can_id] = bytes(data)

    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self.lock:
            if self.clock == "wall":
                self._advance_wall()
            self.syncs += 1
            fault = self.sim.inputs.get("pump.fault") >= 0.5
            for n in self.nodes.values():
                if n.alive and n.state == NMT_OPERATIONAL:
                    for cob, raw in n.pending.items():
                        n.held.update(n.rpdos[cob].decode(raw))
                    n.pending.clear()
                    if n.drive is not None:
                        n.drive.command(int(n.held.get("pump.controlword", 0.0)), fault)
            self._form_outputs()
            for n in self.nodes.values():
                if not n.alive or n.state not in (NMT_PREOP, NMT_OPERATIONAL):
                    continue
                self._check_emcy(n)
                if n.state == NMT_OPERATIONAL and n.tpdos:
                    vals = self._sample(n)
                    for cob, p, every in n.tpdos:
                        if self.syncs % every == 0:
                            self.net.send_message(cob, p.encode(vals))

    def _operational(self, n: _Node) -> bool:
        return n.alive and n.state == NMT_OPERATIONAL

    def _form_outputs(self) -> None:
        """The rig's output image from the nodes' held outputs (module docstring, step 2)."""
        ao, do = self.outputs.ao, self.outputs.do
        for kind, k, ch, n in self._out_map:
            if self._operational(n):
                val = n.held.get(ch, 0.0)
                if n.drive is not None and ch == "pump.run":
                    val = float(n.drive.state == ENABLED)
            else:
                val = 1.0 if ch == "pump.unload" else 0.0  # de-energised unloading valve: open
            if kind == "ao":
                ao[k] = val
            else:
                do[k] = val
        for a, k in self._valve_ch.items():  # the amplifier's own enable and trip
            n = self._valve_node[a]
            if not (n.held.get("valve_enable", 0.0) >= 0.5 and not n.overcurrent):
                ao[k] = 0.0

    def _sample(self, n: _Node) -> dict[str, float]:
        """The node's input values from the rig's input image (and its own state)."""
        inp = self.sim.inputs
        v: dict[str, float] = {}
        for _fmt, sigs in n.fields.values():
            for s in sigs:
                if s.kind in ("ai", "di"):
                    v[s.channel] = inp.get(s.channel)
        prof = n.spec.profile
        if n.drive is not None:
            v["pump.statusword"] = float(n.drive.statusword)
        if prof == PROFILE_VALVE:
            a = n.spec.actuators[0]
            i = self.sim.names.index(a)
            v[f"spool.{a}"] = float(self.sim.js[i, S_XV])
            enabled = n.held.get("valve_enable", 0.0) >= 0.5 and not n.overcurrent
            v[f"status.{a}"] = float(enabled | (n.overcurrent << 3))
        elif (
            prof == PROFILE_ENCODER and n.spec.actuators
        ):  # a draw-wire: speed from the piston speed
            i = self.sim.names.index(n.spec.actuators[0])
            p = self.sim.sp[i]
            per_si = (
                1.0 / float(p[_s.P_RESOLUTION] or 1.0) if p[_s.P_OUTPUT] == 2 else p[_s.P_K_SIG]
            )
            v[f"speed.{n.spec.name}"] = float(self.sim.js[i, S_V]) * float(per_si)
        return v

    def _check_emcy(self, n: _Node) -> None:
        code = EMCY_NONE
        if n.overcurrent:
            code = EMCY_OVERCURRENT
        else:
            inp = self.sim.inputs
            for _fmt, sigs in n.fields.values():
                for s in sigs:
                    if s.kind != "ai" or s.channel.startswith("lever."):
                        continue
                    x = inp.get(s.channel)
                    band = self._fault_band.get(s.channel)
                    if x != x or (band is not None and (x <= band[0] or x >= band[1])):
                        code = EMCY_SENSOR
        if code != n.emcy:
            n.emcy = code
            reg = 0 if code == EMCY_NONE else (0x01 | (0x02 if code == EMCY_OVERCURRENT else 0))
            self._send_emcy(n, code, reg)

    def _send_emcy(self, n: _Node, code: int, reg: int) -> None:
        """EMCY frame, error register 0x1001 and, for an error (code != 0), the history 0x1003."""
        store = n.local.data_store
        store.setdefault(0x1001, {})[0] = bytes([reg])
        if code != EMCY_NONE:
            hist = [n.u(0x1003, k) for k in range(1, n.u(0x1003, 0) + 1)]
            hist = [code, *hist][:ERROR_HISTORY]
            store[0x1003] = {0: bytes([len(hist)])}
            for k, c in enumerate(hist, 1):
                store[0x1003][k] = c.to_bytes(4, "little")
        self.net.send_message(0x80 + n.spec.node_id, struct.pack("<HB5s", code, reg, b""))
