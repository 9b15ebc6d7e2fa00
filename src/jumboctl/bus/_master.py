"""The CANopen master: an I/O provider (jumboctl.rig._runtime.IOProvider) for the control program.

Design (measured, see the README): the program's fast task stays at its 1 ms period and works on
the last received input image; the bus runs SYNC at ``sync_period`` (default 10 ms, 100 Hz), as
a PLC's bus cycle runs independently of a faster task. Per SYNC (CiA 301 synchronous PDOs):

    RPDOs (the output image: valve set-points, pump, panel outputs) -> SYNC ->
    wait for every live node's TPDOs (bounded by ``sync_timeout``) -> input image

so the nodes act on and sample at the SYNC instant; the program sees inputs one bus period old
at most, and its commands reach the valves at the next SYNC (zero-order hold).

Start-up (`start_up`, after CiA 302's boot-up): NMT reset communication to every node, then
collect a boot-up message or a heartbeat from each (so nodes that booted before the master are
met too); read every node's device type (0x1000) and identity (0x1018.1 vendor, .2 product code)
by SDO; a mismatch or a missing node stops every node (NMT stop, all) and raises BootUpError
naming the node, the object, the value read and the value expected. Then, with
``configure_pdos``, the PDO communication and mapping parameters of each node are written by SDO
from the bus profile (the EDS), so that a replaced device gets the mapping the master decodes;
then NMT start (OPERATIONAL). The master produces its own heartbeat (0x700 + MASTER_ID, every
``heartbeat_period``), which the nodes consume (0x1016): on the rig clock at each bus cycle that
is due, on the wall clock from a thread of its own (as a CANopen stack's timer) that stops once
the bus cycle has not run for CYCLE_STALL (0.5 s), so that a hung control program brings the
nodes' outputs to their safe state.

Supervision, per SYNC: a heartbeat consumer per node (a node whose last heartbeat is older than
``miss_factor`` (3) producer periods is LOST); the NMT state in each heartbeat of a started node:
any state but OPERATIONAL (a third-party NMT stop, pre-operational or reset; a boot-up, also one
of a node that rebooted faster than the consumer time) is a state fault, seen at the first
heartbeat that shows it; EMCY consumer (last code per node); frames with an unknown COB-ID or a
wrong length are counted and logged, never raised. A node in a state fault is reset
(communication) by the master and, after its boot-up, checked and started again; a lost node that
boots again likewise; in both cases the fault stays latched in the program (alarm, joint fault or
safe stop) until the operator's reset: `BusLink`.

Clock: without ``realtime`` the master runs on the rig's time (as fast as the machine allows,
reproducible: the in-process simulated nodes run on it too). ``realtime`` (the default for any
interface but ``virtual`` and for real nodes, ``nodes=None``) sends each SYNC at its wall-clock
due time and runs the heartbeat consumer and producer on the wall clock, as real nodes need; the
lateness of each SYNC is recorded (jitter). `close` brings the outputs to their safe values
(RPDOs and a SYNC), then stops every node (NMT stop).
"""

from __future__ import annotations

import logging
import struct
import threading
import time
from dataclasses import dataclass
from typing import Any

import can
import canopen
from canopen.sdo.exceptions import SdoError

from jumboctl.bus._drive import CW_DISABLE_VOLTAGE, DriveMaster
from jumboctl.bus._nodes import EMCY_NONE, NMT_OPERATIONAL, SimulatedNodes
from jumboctl.bus._profile import (
    HEARTBEAT_PERIOD,
    MASTER_ID,
    VENDOR_ID,
    NodeSpec,
    Pdo,
    bus_profile,
    object_dictionary,
)
from jumboctl.rig._config import RigConfig
from jumboctl.rig._image import InputImage, OutputImage, build_iomap

log = logging.getLogger("jumboctl.bus")
log.addHandler(logging.NullHandler())  # a library: the application decides where logs go

_NMT_START, _NMT_STOP, _NMT_RESET_COMM = 0x01, 0x02, 0x82
CYCLE_STALL = 0.5  # s without a bus cycle after which the wall-clock master heartbeat stops

#: an SDO request's answer time (s) before a retry, for the master's configuration reads
SDO_TIMEOUT = 1.0


class BootUpError(RuntimeError):
    """A node failed its boot-up check (absent, wrong device type or identity)."""


@dataclass
class NodeStatus:
    """What the master knows of one node: NMT state (from its heartbeat), master-clock time of
    the last heartbeat, lost (missed heartbeats), rebooted (boot-up seen, to be checked and
    started), started (the master started it: OPERATIONAL expected), state_fault (a started
    node's heartbeat shows another state; state_code the NMT state, 0 a boot-up), faults (count
    of state faults), last EMCY code."""

    spec: NodeSpec
    state: str = "UNKNOWN"
    last_hb: float = -1.0
    lost: bool = False
    t_lost: float = -1.0
    rebooted: bool = False
    emcy: int = EMCY_NONE
    emcy_count: int = 0
    bad_frames: int = 0
    silent: bool = False  # missed a SYNC's TPDOs: not waited for until it sends again
    started: bool = False
    state_fault: bool = False
    state_code: int = -1
    t_state_fault: float = -1.0
    faults: int = 0
    need_reset: bool = False
    restarts: int = 0
    confirmed: bool = False  # a heartbeat has shown OPERATIONAL since the NMT start
    t_started: float = -1.0

    def view(self, now: float) -> dict[str, Any]:
        """JSON-able status (heartbeat age in s at master-clock time ``now``, NaN-free)."""
        return {
            "name": self.spec.name, "node_id": self.spec.node_id, "profile": self.spec.profile,
            "state": self.state, "lost": self.lost, "state_fault": self.state_fault,
            "state_faults": self.faults, "restarts": self.restarts, "safety": self.spec.safety,
            "heartbeat_age": None if self.last_hb < 0 else round(max(0.0, now - self.last_hb), 6),
            "emcy": f"0x{self.emcy:04X}", "emcy_count": self.emcy_count,
            "bad_frames": self.bad_frames,
        }  # fmt: skip


class _Monitor(can.Listener):
    """Counts and logs every frame whose COB-ID the master does not know (never raises)."""

    def __init__(self, known: set[int]) -> None:
        self.known = known
        self.unknown = 0
        self.frames = 0

    def on_message_received(self, msg: can.Message) -> None:
        self.frames += 1
        if msg.arbitration_id not in self.known:
            self.unknown += 1
            log.warning("unknown COB-ID 0x%03X (%d bytes)", msg.arbitration_id, msg.dlc)


class BusMaster:
    """The CANopen master as an I/O provider (module docstring).

    cfg: rig data set; nodes: the simulated node set (None: real nodes, or nodes in another
    process); bus: python-can Bus keyword arguments (default virtual, channel 'jumboctl');
    sync_timeout: wall time to wait for the TPDOs after a SYNC (default 0.5 s on the virtual
    bus with in-process nodes, which always answer and where a longer wait only covers a loaded
    machine; 0.8 periods otherwise); a node that misses one SYNC is not waited for again until
    it sends; log_file: a bus log (.log: candump format, via python-can's loggers); realtime:
    pace by the wall clock (None: module docstring); configure_pdos: write the PDO parameters
    at start-up (None: with real nodes only).
    """

    def __init__(
        self,
        cfg: RigConfig,
        nodes: SimulatedNodes | None = None,
        *,
        bus: dict[str, Any] | None = None,
        sync_period: float = 0.01,
        heartbeat_period: float = HEARTBEAT_PERIOD,
        miss_factor: float = 3.0,
        sync_timeout: float | None = None,
        log_file: str | None = None,
        realtime: bool | None = None,
        layout: str | None = None,
        configure_pdos: bool | None = None,
    ) -> None:
        from jumboctl.errors import ParameterError

        dt = cfg.timing.fast_period
        n_sync = round(sync_period / dt)
        if n_sync < 1 or abs(n_sync * dt - sync_period) > 1e-9:
            raise ParameterError("sync_period", sync_period, f"a whole multiple of {dt} s")
        self.cfg = cfg
        self.nodes = nodes
        self.dt = dt
        self.n_sync = n_sync
        self.sync_period = sync_period
        self.heartbeat_period = heartbeat_period
        self.miss_time = miss_factor * heartbeat_period
        self.bus_kw = dict(bus or {"interface": "virtual", "channel": "jumboctl"})
        virtual = self.bus_kw.get("interface") == "virtual"
        if realtime is None:
            realtime = not virtual or nodes is None
        if sync_timeout is None:  # in-process nodes always answer; real ones within a period
            sync_timeout = 0.5 if virtual and nodes is not None else 0.8 * sync_period
        self.sync_timeout = sync_timeout
        self.configure_pdos = nodes is None if configure_pdos is None else configure_pdos
        self.iomap = build_iomap(cfg)
        self.image = self.iomap.new_inputs()
        self.t = nodes.t if nodes is not None else 0.0
        if layout is None:
            layout = nodes.layout if nodes is not None else "devices"
        self.layout = layout
        self.specs = bus_profile(cfg, layout)
        self.status: dict[str, NodeStatus] = {s.name: NodeStatus(s) for s in self.specs}
        self._by_id = {s.node_id: self.status[s.name] for s in self.specs}
        self._tpdo: dict[int, tuple[NodeStatus, Pdo]] = {}
        self._rpdo: list[tuple[NodeStatus, Pdo]] = []
        self.drive = DriveMaster()  # the pump inverter's CiA 402 state machine
        known = {0x000, 0x080, 0x700 + MASTER_ID}
        for s in self.specs:
            st = self.status[s.name]
            known |= {0x080 + s.node_id, 0x580 + s.node_id, 0x700 + s.node_id}
            for p in s.pdos:
                if p.direction == "tpdo":
                    self._tpdo[p.cob_id(s.node_id)] = (st, p)
                    known.add(p.cob_id(s.node_id))
                else:
                    self._rpdo.append((st, p))
        self._cond = threading.Condition()
        self._expect: set[int] = set()
        self._got: dict[int, bytes] = {}
        self._boot_pending: set[str] = set()
        self._present: set[str] = set()  # boot-up or heartbeat seen since the reset
        self.realtime = realtime
        self.net = canopen.Network()
        self.monitor = _Monitor(known)
        self.net.listeners.append(self.monitor)
        self.net.connect(**self.bus_kw)
        # the log listens on a connection of its own, so that it sees the master's frames too
        self._log_writer: can.Listener | None = None
        self._log_bus: can.BusABC | None = None
        self._log_notifier: can.Notifier | None = None
        if log_file is not None:
            self._log_writer = can.Logger(log_file)
            self._log_bus = can.Bus(**self.bus_kw)
            self._log_notifier = can.Notifier(self._log_bus, [self._log_writer], 0.1)
        hb_ms = round(heartbeat_period * 1000)
        for s in self.specs:
            rn = canopen.RemoteNode(s.node_id, object_dictionary(s, hb_ms))
            # canopen's SDO client waits 0.3 s and retries once: a node (or a simulated one on
            # a loaded machine) that answers later fails the start-up checks. Configuration
            # traffic only: 1 s and 3 tries (CiA 301 leaves the SDO timeout to the client).
            rn.sdo.RESPONSE_TIMEOUT = SDO_TIMEOUT
            rn.sdo.MAX_RETRIES = 3
            self.net.add_node(rn)
            self.net.subscribe(0x700 + s.node_id, self._on_heartbeat)
            self.net.subscribe(0x080 + s.node_id, self._on_emcy)
        for cob in self._tpdo:
            self.net.subscribe(cob, self._on_tpdo)
        self._sync_t = self.t
        self._k = 0
        self.syncs = 0
        self.sync_misses = 0  # SYNCs after which some live node's TPDO did not arrive in time
        self.bad_frames = 0
        self.wall_bus = 0.0  # s of wall time spent in PDO exchanges
        self.exchange_walls: list[float] = []
        self.link: BusLink | None = None
        self._wall0: float | None = None
        self.sync_lateness: list[float] = []  # s, wall time of each SYNC after its due time
        self.sync_walls: list[float] = []  # perf_counter time of each SYNC sent (paced)
        self.overruns = 0  # SYNCs later than one period (the schedule restarts from there)
        self._next_master_hb = -1.0
        self._running = False
        self._recovering: threading.Thread | None = None
        self._hb_thread: threading.Thread | None = None
        self._hb_stop = threading.Event()
        self._last_cycle = 0.0
        self._prev_cycle = 0.0
        self.stalls = 0  # wall-clock cycles after a stall of the master itself (no loss judged)

    def now(self) -> float:
        """The master's supervision clock (s): the wall clock when paced, else rig time."""
        return time.monotonic() if self.realtime else self._sync_t

    # ---- bus callbacks (notifier thread) -------------------------------------------------------
    def _on_heartbeat(self, can_id: int, data: bytearray, timestamp: float) -> None:
        st = self._by_id[can_id - 0x700]
        if len(data) != 1:
            st.bad_frames += 1
            self.bad_frames += 1
            log.warning("heartbeat of node %d with %d bytes", st.spec.node_id, len(data))
            return
        state = data[0] & 0x7F
        with self._cond:
            st.state = "BOOT-UP" if state == 0 else canopen.nmt.NMT_STATES.get(
                state, f"UNKNOWN {state}")  # fmt: skip
            st.last_hb = self.now()
            self._present.add(st.spec.name)
            if state == 0:  # boot-up
                self._boot_pending.add(st.spec.name)
                st.rebooted = True
            elif st.lost:  # back without a boot-up: reset it, then check and start it
                st.need_reset = True
            if st.started and not st.confirmed and state == NMT_OPERATIONAL:
                st.confirmed = True
            elif st.started and not st.confirmed and state in (0, 127):
                pass  # sent before the node took the NMT start (canopen's slave: 0 after a reset)
            elif st.started and state != NMT_OPERATIONAL:
                st.started = False
                if not st.lost:
                    st.state_fault = True
                    st.state_code = state
                    st.t_state_fault = self._sync_t
                    st.faults += 1
                    log.error("node %s left OPERATIONAL: NMT state %d", st.spec.name, state)
                st.need_reset = state != 0
            self._cond.notify_all()

    def _on_emcy(self, can_id: int, data: bytearray, timestamp: float) -> None:
        st = self._by_id[can_id - 0x080]
        if len(data) != 8:
            st.bad_frames += 1
            self.bad_frames += 1
            log.warning("EMCY of node %d with %d bytes", st.spec.node_id, len(data))
            return
        code, _reg = struct.unpack_from("<HB", data)
        st.emcy = code
        st.emcy_count += 1
        log.warning("EMCY 0x%04X from node %s", code, st.spec.name)

    def _on_tpdo(self, can_id: int, data: bytearray, timestamp: float) -> None:
        st, p = self._tpdo[can_id]
        if len(data) != p.struct.size:
            st.bad_frames += 1
            self.bad_frames += 1
            log.warning("TPDO 0x%03X with %d bytes, expected %d", can_id, len(data), p.struct.size)
            return
        with self._cond:
            st.silent = False
            self._got[can_id] = bytes(data)
            if self._expect.issubset(self._got):
                self._cond.notify_all()

    # ---- start-up ------------------------------------------------------------------------------
    def start_up(self, timeout: float = 2.0) -> None:
        """Reset communication, collect the nodes, check them all, configure and start them
        (module docstring); BootUpError with every node stopped."""
        if self.nodes is not None:
            self.nodes.power_on()
        with self._cond:
            self._present.clear()
            self._boot_pending.clear()
        self.net.send_message(0x000, bytes([_NMT_RESET_COMM, 0]))
        names = {s.name for s in self.specs}
        t_end = time.monotonic() + timeout
        try:
            with self._cond:
                while not names <= self._present:
                    left = t_end - time.monotonic()
                    if left <= 0:
                        missing = sorted(names - self._present)
                        raise BootUpError(
                            f"no boot-up message or heartbeat from node(s): {', '.join(missing)}"
                        )
                    self._cond.wait(left)
            for s in self.specs:
                self._check(s)
            for s in self.specs:
                self._start(s)
        except BaseException:
            self.net.send_message(0x000, bytes([_NMT_STOP, 0]))  # every node stopped
            raise
        self._running = True
        if self.realtime:
            self._last_cycle = time.monotonic()
            self._hb_thread = threading.Thread(target=self._heartbeat, name="bus-heartbeat",
                                               daemon=True)  # fmt: skip
            self._hb_thread.start()
        self._sync_t = self.t
        now = self._prev_cycle = self.now()
        for st in self.status.values():
            st.last_hb = now
        self._exchange(None)

    def _heartbeat(self) -> None:
        """Wall clock: the master's heartbeat every period while its bus cycle runs (none once
        the cycle has stopped for CYCLE_STALL s: the nodes' consumers then drop their outputs)."""
        t_next = time.monotonic()
        while not self._hb_stop.is_set():
            if time.monotonic() - self._last_cycle < CYCLE_STALL:
                self.net.send_message(0x700 + MASTER_ID, bytes([NMT_OPERATIONAL]))
            t_next += self.heartbeat_period
            self._hb_stop.wait(max(0.0, t_next - time.monotonic()))

    def _check(self, s: NodeSpec) -> None:
        """Device type and identity by SDO; BootUpError on a failed read or a mismatch."""
        node = self.net[s.node_id]
        want = ((0x1000, 0, s.device_type, "device type"), (0x1018, 1, VENDOR_ID, "vendor-ID"),
                (0x1018, 2, s.product_code, "product code"))  # fmt: skip
        for idx, sub, expected, what in want:
            try:
                raw = node.sdo.upload(idx, sub)
            except (SdoError, OSError) as e:
                raise BootUpError(f"node {s.name} (id {s.node_id}): SDO read of {what} "
                                  f"0x{idx:04X}.{sub} failed: {e}") from None  # fmt: skip
            got = int.from_bytes(raw[:4], "little")
            if got != expected:
                raise BootUpError(
                    f"node {s.name} (id {s.node_id}): {what} 0x{idx:04X}.{sub} is 0x{got:08X}, "
                    f"expected 0x{expected:08X}; node refused"
                )

    def _configure(self, s: NodeSpec) -> None:
        """The node's PDO parameters by SDO, from the bus profile (CiA 301's procedure: PDO
        invalid, mapping count 0, entries, count, transmission type 1, PDO valid)."""
        sdo = self.net[s.node_id].sdo

        def w(idx: int, sub: int, value: int, size: int) -> None:
            try:
                sdo.download(idx, sub, int(value).to_bytes(size, "little"))
            except (SdoError, OSError) as e:
                raise BootUpError(
                    f"node {s.name} (id {s.node_id}): SDO write of PDO parameter "
                    f"0x{idx:04X}.{sub} = 0x{value:X} failed: {e}"
                ) from None

        for p in s.pdos:
            comm = (0x1800 if p.direction == "tpdo" else 0x1400) + p.number - 1
            cob = p.cob_id(s.node_id)
            flds = p.fields()
            w(comm, 1, cob | (1 << 31), 4)
            w(comm + 0x200, 0, 0, 1)
            for k, (idx, sub, fmt, _sigs) in enumerate(flds, 1):
                w(comm + 0x200, k, (idx << 16) | (sub << 8) | (struct.calcsize(fmt) * 8), 4)
            w(comm + 0x200, 0, len(flds), 1)
            w(comm, 2, 1, 1)
            w(comm, 1, cob, 4)

    def _start(self, s: NodeSpec) -> None:
        if self.configure_pdos:
            self._configure(s)
        st = self.status[s.name]
        with self._cond:
            self._boot_pending.discard(s.name)
            st.rebooted = False
            st.started = True
            st.confirmed = False
            st.t_started = self.now()
            st.need_reset = False
            st.state = "OPERATIONAL"
        self.net[s.node_id].nmt.send_command(_NMT_START)

    def _check_and_start(self, s: NodeSpec) -> None:
        self._check(s)
        self._start(s)

    # ---- SDO parameter access ------------------------------------------------------------------
    def read_param(self, node: str, index: int, subindex: int = 0) -> int:
        """Read an unsigned parameter of ``node`` by SDO (expedited upload)."""
        raw = self.net[self.status[node].spec.node_id].sdo.upload(index, subindex)
        return int.from_bytes(raw, "little")

    def write_param(self, node: str, index: int, subindex: int, value: int, size: int = 4) -> None:
        """Write an unsigned parameter of ``node`` by SDO (expedited download)."""
        data = int(value).to_bytes(size, "little")
        self.net[self.status[node].spec.node_id].sdo.download(index, subindex, data)

    # ---- the I/O-provider interface ------------------------------------------------------------
    def read_inputs(self, image: InputImage) -> None:
        """Copy the last received input image."""
        image.ai[:] = self.image.ai
        image.di[:] = self.image.di

    def step(self, outputs: OutputImage) -> None:
        """One fast period: a PDO exchange every ``n_sync`` periods, then the simulated nodes'
        physics advances dt (real nodes run on their own)."""
        if self._k % self.n_sync == 0:
            self._exchange(outputs)
        self._k += 1
        if self.nodes is not None:
            self.nodes.t = self.t
            self.nodes.advance(self.dt)
        self.t += self.dt

    def _send_rpdos(self, vals: dict[str, float]) -> None:
        for st, p in self._rpdo:
            if not st.lost:
                self.net.send_message(p.cob_id(st.spec.node_id), p.encode(vals))

    def _exchange(self, outputs: OutputImage | None) -> None:
        if self.realtime:
            self._pace()
        w0 = time.perf_counter()  # the exchange's own cost (after any wait for its due time)
        with self._cond:
            self._sync_t = self.t
        now = self.now()
        self._last_cycle = time.monotonic()
        if not self.realtime and now >= self._next_master_hb - 1e-9:  # the master's heartbeat
            self.net.send_message(0x700 + MASTER_ID, bytes([NMT_OPERATIONAL]))
            self._next_master_hb = max(self._next_master_hb + self.heartbeat_period,
                                       now + 0.5 * self.heartbeat_period)  # fmt: skip
        self._recover()
        if outputs is not None:
            vals = dict(zip(self.iomap.ao, outputs.ao.tolist(), strict=True))
            vals.update(zip(self.iomap.do, outputs.do.tolist(), strict=True))
            vals["pump.controlword"] = float(self.drive.controlword(vals["pump.run"] >= 0.5))
            self._send_rpdos(vals)
        with self._cond:
            self._got = {}
            self._expect = {
                c for c, (st, _) in self._tpdo.items()
                if st.started and not (st.lost or st.silent)
            }  # fmt: skip
        self.net.send_message(0x080, b"")
        if self.realtime:
            self.sync_walls.append(time.perf_counter())
        with self._cond:
            ok = self._cond.wait_for(lambda: self._expect.issubset(self._got), self.sync_timeout)
            got = dict(self._got)
        if not ok:  # a node that did not answer is not waited for until it sends again
            self.sync_misses += 1
            for c in self._expect - set(got):
                self._tpdo[c][0].silent = True
        ai, di = self.image.ai, self.image.di
        idx = self.iomap._idx
        for cob, data in got.items():
            _, p = self._tpdo[cob]
            for ch, v in p.decode(data).items():
                if ch == "pump.statusword":  # CiA 402: running and fault from the statusword
                    self.drive.status = int(v)
                    di[idx[("di", "pump.running")]] = float(self.drive.running)
                    di[idx[("di", "pump.fault")]] = float(self.drive.fault)
                    continue
                k = idx.get(("ai", ch))
                if k is not None:
                    ai[k] = v
                    continue
                k = idx.get(("di", ch))
                if k is not None:
                    di[k] = v
        self.syncs += 1
        now = self.now()
        # wall clock: a master that did not run for half a consumer time (its process starved)
        # cannot tell silent nodes from heartbeats still queued for its own receive thread;
        # it judges them at the next cycle
        stalled = self.realtime and now - self._prev_cycle > 0.5 * self.miss_time
        self._prev_cycle = now
        if stalled:
            self.stalls += 1
        for st in self.status.values():
            if st.started and not st.confirmed and now - st.t_started > self.miss_time + 1e-9:
                with self._cond:  # started, but no heartbeat has shown OPERATIONAL since
                    st.started = False
                    st.state_fault = True
                    st.state_code = 127
                    st.t_state_fault = self.t
                    st.faults += 1
                    st.need_reset = True
                log.error("node %s did not enter OPERATIONAL", st.spec.name)
            if stalled:
                continue
            if not st.lost and st.last_hb >= 0 and now - st.last_hb > self.miss_time + 1e-9:
                st.lost = True
                st.started = False
                st.t_lost = self.t
                st.state = "LOST"
                log.error("node %s lost: no heartbeat for %.3f s", st.spec.name, now - st.last_hb)
        if self.link is not None:
            self.link.update(self.t)
        w = time.perf_counter() - w0
        self.wall_bus += w
        self.exchange_walls.append(w)

    def _pace(self) -> None:
        """Wait until the bus cycle's wall due time (wall0 + t); record how late it starts
        (its RPDOs and SYNC follow at once)."""
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now - self.t
        late = now - (self._wall0 + self.t)
        if late < 0:
            time.sleep(-late)
            now = time.perf_counter()
            late = now - (self._wall0 + self.t)
        self.sync_lateness.append(late)
        if late > self.sync_period:
            self.overruns += 1
            self._wall0 = now - self.t

    def _recover(self) -> None:
        """Nodes in a state fault: reset communication; nodes that booted (after a loss, a
        state fault or on their own): check and NMT start (the program keeps the fault
        latched)."""
        with self._cond:
            resets = [st for st in self.status.values() if st.need_reset]
            again = [self.status[n] for n in self._boot_pending
                     if self.status[n].rebooted and not self.status[n].started]  # fmt: skip
            for st in resets:
                st.need_reset = False
        for st in resets:
            self.net.send_message(0x000, bytes([_NMT_RESET_COMM, st.spec.node_id]))
        if not again:
            return
        if not self.realtime:  # rig time: at once, reproducibly
            self._restart(again)
        elif self._recovering is None or not self._recovering.is_alive():
            # wall clock: SDO round trips must not hold up the bus cycle and its heartbeat
            self._recovering = threading.Thread(
                target=self._restart, args=(again,), name="bus-recovery", daemon=True
            )
            self._recovering.start()

    def _restart(self, again: list[NodeStatus]) -> None:
        for st in again:
            try:
                self._check_and_start(st.spec)
            except BootUpError as e:
                log.error("%s", e)
                with self._cond:
                    st.rebooted = False  # refused: left as it is until it boots again
                continue
            st.lost = False
            st.state_fault = False
            st.restarts += 1
            st.last_hb = self.now()

    def node_views(self) -> list[dict[str, Any]]:
        """Every node's status (NodeStatus.view) now."""
        now = self.now()
        return [st.view(now) for st in self.status.values()]

    def close(self) -> None:
        """Safe outputs (RPDOs of a zero output image, unloading valve open, and a SYNC), NMT
        stop to every node, then stop the notifier, close the log, disconnect."""
        if self._recovering is not None:
            self._recovering.join(5.0)
        self._hb_stop.set()
        if self._hb_thread is not None:
            self._hb_thread.join(1.0)
        try:
            if self._running:
                with self._cond:
                    for st in self.status.values():
                        st.started = False  # their STOPPED heartbeats are no fault now
                safe = dict.fromkeys(self.iomap.ao + self.iomap.do, 0.0)
                safe["pump.unload"] = 1.0
                safe["pump.controlword"] = float(CW_DISABLE_VOLTAGE)
                self._send_rpdos(safe)
                self.net.send_message(0x080, b"")
                self.net.send_message(0x000, bytes([_NMT_STOP, 0]))
                self._running = False
                time.sleep(0.005)  # let the interface pass the last frames on
        finally:
            self.net.disconnect()
            if self._log_notifier is not None and self._log_bus is not None:
                self._log_notifier.stop()
                self._log_bus.shutdown()
            if self._log_writer is not None:
                self._log_writer.stop()


class BusLink:
    """Feeds the bus master's node status into the control program, once per SYNC.

    Node lost -> BUS_NODE_MISSING (source: node name); a started node's heartbeat in another
    NMT state than OPERATIONAL (stopped, pre-operational, a boot-up) -> BUS_NODE_STATE (value:
    the state). Both bring the same safe reaction: the node's joints to FAULT (valve to
    neutral: the fast task's FAULT mode) or, for a safety-relevant node, the rig's safe stop
    (RigProgram.request_safe_stop). EMCY -> BUS_NODE_EMCY (value: the code) and, except for a
    sensor EMCY (0x73xx: the program's own checks see the failure-band signal), the node's
    joints to FAULT. The alarms are latched, the joints stay in FAULT and the rig in SAFE_STOP
    until the program's reset, which succeeds once the node is back (the master restarts it).
    A state fault is seen even when the master restarts the node before the next SYNC (a
    count of faults per node). A memory event records each loss, state fault and EMCY.
    """

    def __init__(self, master: BusMaster, program: Any) -> None:
        from jumboctl.rig import _motion as mo

        self.master = master
        self.program = program
        self._mo = mo
        master.link = self
        names = list(program.names)
        self.joints: dict[str, list[int]] = {}
        guards = {e.joint: list(g) for (_, _, _, g, e) in program.encoders}
        for s in master.specs:
            if s.name.startswith("enc."):
                self.joints[s.name] = guards.get(s.name[4:], [])
            else:
                self.joints[s.name] = [names.index(a) for a in s.actuators]
        self._seen_lost: set[str] = set()
        self._seen_emcy: dict[str, int] = {}
        self._seen_faults: dict[str, int] = {}
        #: (node, rig time) of each safe reaction the link started (loss or state fault)
        self.reactions: list[tuple[str, str, float]] = []

    def update(self, t: float) -> None:
        """Alarms and safe reactions from the node status at rig time t (s)."""
        pg = self.program
        mo = self._mo
        for name, st in self.master.status.items():
            pg.alarms.update(t, "BUS_NODE_MISSING", name, st.lost)
            new_fault = st.faults != self._seen_faults.get(name, 0)
            self._seen_faults[name] = st.faults
            state_bad = st.state_fault or new_fault
            pg.alarms.update(t, "BUS_NODE_STATE", name, state_bad, float(st.state_code))
            emcy = st.emcy != EMCY_NONE
            pg.alarms.update(t, "BUS_NODE_EMCY", name, emcy, float(st.emcy))
            if st.lost and name not in self._seen_lost:
                self._seen_lost.add(name)
                self._event(t, name, "node lost: no heartbeat for 3 periods")
                self.reactions.append((name, "lost", t))
            elif not st.lost:
                self._seen_lost.discard(name)
            if new_fault:
                self._event(t, name, f"node left OPERATIONAL: NMT state {st.state_code}")
                self.reactions.append((name, "state", t))
            if emcy and self._seen_emcy.get(name) != st.emcy:
                self._event(t, name, f"EMCY 0x{st.emcy:04X}")
            self._seen_emcy[name] = st.emcy
            # a sensor EMCY (0x73xx) comes with a failure-band signal: the program's own
            # plausibility checks fault the joint (SENSOR_FAULT), so only the alarm here
            act = emcy and (st.emcy & 0xFF00) != 0x7300
            down = st.lost or state_bad
            if not (down or act):
                continue
            why = ("lost" if st.lost else f"not OPERATIONAL (NMT state {st.state_code})"
                   if down else f"EMCY 0x{st.emcy:04X}")  # fmt: skip
            if down and st.spec.safety:
                if pg.state != "safe_stop":
                    pg.request_safe_stop(f"bus node {name} {why}")
                continue
            if self.joints[name] and pg.move is not None:  # the move's reason names the node
                pg._abort_move(f"bus node {name} {why}")
            for i in self.joints[name]:
                c = pg.cs[i]
                if int(c[mo.CS_MODE]) != mo.MODE_FAULT:
                    c[mo.CS_MODE] = float(mo.MODE_FAULT)
                    c[mo.CS_FAULT] = float(mo.FAULT_NONE)
                    mo.reset_controller(c)

    def _event(self, t: float, name: str, text: str) -> None:
        if self.program.memory is not None:
            self.program.memory.event(t, "bus", name, text)
