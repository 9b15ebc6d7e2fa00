"""The CANopen communication module on python-can's virtual bus (issue 11's tests)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import can
import canopen
import numpy as np
import pytest

from jumboctl.bus import (
    EMCY_OVERCURRENT,
    EMCY_SENSOR,
    BootUpError,
    BusMaster,
    SimulatedNodes,
    bus_profile,
    decode_log,
    export_eds,
    open_bus_rig,
)
from jumboctl.bus._profile import HEARTBEAT_PERIOD, INT16, INT32, from_raw, to_raw
from jumboctl.errors import ConfigFormatError
from jumboctl.rig import (
    AlarmState,
    MemoryReader,
    RigConfig,
    RigProgram,
    Runtime,
    SimulatedRig,
    StatusMemory,
    load_rig,
)
from jumboctl.rig import _motion as mo

_ch = itertools.count()


@pytest.fixture(scope="module")
def cfg() -> RigConfig:
    return load_rig()[0]


@pytest.fixture
def q_short() -> np.ndarray:
    """The short move of tests/rig (every boom joint, rad|m)."""
    return np.array(
        [np.radians(4), np.radians(8), 0.5, np.radians(3), np.radians(-8), np.radians(-4), 0.4]
    )


def _bus() -> dict[str, str]:
    return {"interface": "virtual", "channel": f"test-bus-{next(_ch)}"}


def _started(cfg: RigConfig, **kw):
    pg, rt, m = open_bus_rig(cfg, bus=_bus(), **kw)
    assert rt.start_up(), (pg.state, pg.pump.state)
    return pg, rt, m


def _alarm(pg: RigProgram, code: str, source: str):
    return next((a for a in pg.alarms.alarms() if (a.code, a.source) == (code, source)), None)


def _close(m: BusMaster) -> None:
    m.close()
    if m.nodes is not None:
        m.nodes.close()


# ---- profile, EDS, encoding -------------------------------------------------------------------
@pytest.mark.parametrize("layout", ["devices", "axis"])
def test_profile_covers_the_process_image_once(cfg, layout: str) -> None:
    """Every ai/di channel is sent by exactly one TPDO, every ao/do channel reaches a node."""
    from jumboctl.rig import build_iomap

    m = build_iomap(cfg)
    nodes = bus_profile(cfg, layout)
    assert len(nodes) == (30 if layout == "devices" else 13)
    ids = [n.node_id for n in nodes]
    assert len(set(ids)) == len(ids) and all(1 <= i <= 127 for i in ids)
    sent = [s.channel for n in nodes for p in n.pdos if p.direction == "tpdo" for s in p.signals
            if s.kind in ("ai", "di")]  # fmt: skip
    # the pump inverter's statusword (CiA 402) carries pump.running and pump.fault
    assert sorted([*sent, "pump.running", "pump.fault"]) == sorted(m.ai + m.di)
    words = [s.channel for n in nodes for p in n.pdos for s in p.signals if "word" in s.channel]
    assert words.count("pump.statusword") == words.count("pump.controlword") == 1
    recv = {s.channel for n in nodes for p in n.pdos if p.direction == "rpdo" for s in p.signals}
    # ... and its controlword is formed from pump.run
    assert recv - {"pump.controlword"} | {"pump.run"} == set(m.ao + m.do)
    for n in nodes:
        for p in n.pdos:
            assert p.struct.size <= 8, (n.name, p.number)


@pytest.mark.parametrize("layout", ["devices", "axis"])
def test_eds_files_load_in_canopen(cfg, tmp_path: Path, layout: str) -> None:
    """Each generated EDS parses with canopen's EDS reader and gives back the node's device
    type, identity, heartbeat time and PDO mapping."""
    for n in bus_profile(cfg, layout):
        p = tmp_path / f"{n.name}.eds"
        p.write_text(export_eds(n, 50))
        d = canopen.import_od(str(p), n.node_id)
        assert d[0x1000].default == n.profile
        assert d[0x1018][1].default == 0x00000A5B
        assert d[0x1018][2].default == n.product_code
        assert d[0x1017].default == 50
        for q in n.pdos:
            mapi = (0x1A00 if q.direction == "tpdo" else 0x1600) + q.number - 1
            flds = q.fields()
            assert d[mapi][0].default == len(flds)
            for k, (idx, sub, _fmt, _sigs) in enumerate(flds):
                assert d[mapi][k + 1].default >> 8 == (idx << 8) | sub
                assert (idx in d) and (sub == 0 or sub in d[idx])


def test_scaled_integers_round_trip_and_nan() -> None:
    assert from_raw(to_raw(12.3456, 1000.0, INT32), 1000.0, INT32) == pytest.approx(12.346)
    assert math.isnan(from_raw(to_raw(math.nan, 1.0, INT32), 1.0, INT32))
    assert from_raw(to_raw(1e9, 1000.0, INT16), 1000.0, INT16) == pytest.approx(32.767)
    assert from_raw(to_raw(-1e9, 1000.0, INT16), 1000.0, INT16) == pytest.approx(-32.767)


# ---- boot-up ----------------------------------------------------------------------------------
def test_boot_up_with_a_wrong_device_type_is_refused(cfg) -> None:
    bus = _bus()
    nodes = SimulatedNodes(cfg, bus=bus, device_type_override={"valve.tilt": 401})
    master = BusMaster(cfg, nodes, bus=bus)
    try:
        with pytest.raises(BootUpError, match=r"valve\.tilt.*device type.*0x00000191.*0x00000198"):
            master.start_up()
        # identity is checked before any node is started, and a refusal stops them all
        import time

        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end and any(n.state != 4 for n in nodes.nodes.values()):
            time.sleep(0.01)
        assert {n.local.nmt.state for n in nodes.nodes.values()} == {"STOPPED"}
    finally:
        _close(master)


def test_boot_up_without_nodes_names_the_missing(cfg) -> None:
    master = BusMaster(cfg, None, bus=_bus())
    try:
        with pytest.raises(BootUpError, match=r"no boot-up message or heartbeat from node.*valve"):
            master.start_up(timeout=0.2)
    finally:
        master.close()


def test_start_up_brings_every_node_operational(cfg) -> None:
    _pg, _rt, m = open_bus_rig(cfg, bus=_bus())
    try:
        assert all(n.local.nmt.state == "OPERATIONAL" for n in m.nodes.nodes.values())
        assert all(v["state"] == "OPERATIONAL" for v in m.node_views())
        # the first exchange filled the input image: the panel's e-stop and enable are closed
        img = m.iomap.new_inputs()
        m.read_inputs(img)
        assert img.get("estop_ok") == 1.0 and img.get("enable") == 1.0
        assert img.get("pos.tilt") == pytest.approx(m.nodes.sim.inputs.get("pos.tilt"), abs=1e-3)
    finally:
        _close(m)


# ---- SDO --------------------------------------------------------------------------------------
def test_sdo_parameter_read_and_write(cfg) -> None:
    _pg, _rt, m = open_bus_rig(cfg, bus=_bus())
    try:
        assert m.read_param("valve.tilt", 0x2000, 1) == 800
        m.write_param("valve.tilt", 0x2000, 1, 650)
        assert m.read_param("valve.tilt", 0x2000, 1) == 650
        local = m.nodes.node("valve.tilt").local
        assert int.from_bytes(local.get_data(0x2000, 1), "little") == 650
        assert m.read_param("pump", 0x1000) == 402
        with pytest.raises(canopen.SdoAbortedError):
            m.write_param("pump", 0x1000, 0, 5)  # device type is read-only
    finally:
        _close(m)


# ---- the move: bus against direct I/O ---------------------------------------------------------
@pytest.mark.parametrize("layout", ["devices", "axis"])
def test_a_move_over_the_bus_matches_the_direct_move(cfg, q_short, layout: str) -> None:
    """Same move, same seed: on the bus (100 Hz SYNC, scaled-integer PDOs) and on the direct
    simulated rig. Both finish; the measured joints along the move differ by at most what one
    bus period of delay at the drives' top speed gives (v_max·T_sync) plus the PDO quanta, and
    the final poses by less than the drives' position tolerance."""
    sim = SimulatedRig(cfg, seed=3)
    pg = RigProgram(cfg)
    rt = Runtime(pg, sim)
    assert rt.start_up()
    assert pg.move_joints(q_short).accepted
    assert rt.run_move()
    sim_b = SimulatedRig(cfg, seed=3)
    pg_b, rt_b, m = _started(cfg, sim=sim_b, layout=layout)
    try:
        assert pg_b.move_joints(q_short).accepted
        assert rt_b.run_move()
        assert m.sync_misses == 0 and m.bad_frames == 0 and m.monitor.unknown == 0
        a, b = pg.moves[-1], pg_b.moves[-1]
        assert abs(a.t_end - b.t_end) <= 0.5
        tol = max(d.drive.tolerance for d in cfg.actuators)
        np.testing.assert_allclose(sim_b.truth().q, sim.truth().q, atol=tol)
        ra, rb = rt.recorder.arrays(), rt_b.recorder.arrays()
        n = min(len(ra["t"]), len(rb["t"]))
        dx = np.abs(ra["x"][:n] - rb["x"][:n]).max(axis=0)
        vmax = np.array([d.drive.v_max for d in cfg.actuators])
        assert np.all(dx <= 5 * vmax * m.sync_period + 2 * tol), dx
    finally:
        _close(m)


# ---- node loss ----------------------------------------------------------------------------------
def test_loss_of_a_valve_node_stops_its_joint_within_three_heartbeats(cfg, q_short, tmp_path):
    db = tmp_path / "m.sqlite"
    mem = StatusMemory(db, rig=cfg.name, snapshot_period=0.5)
    pg = RigProgram(cfg, memory=mem)
    pg, rt, m = _started(cfg, program=pg)
    try:
        pg.move_joints(q_short)
        rt.run(1.0)
        t_kill = rt.t
        m.nodes.kill("valve.tilt")
        i = pg.names.index("tilt")
        budget = 3 * HEARTBEAT_PERIOD + m.sync_period + pg.ts
        assert rt.run_until(lambda r: int(pg.cs[i, mo.CS_MODE]) == mo.MODE_FAULT, budget + 0.1)
        assert rt.t - t_kill <= budget + 1e-9
        st = m.status["valve.tilt"]
        assert st.lost and st.t_lost - t_kill <= 3 * HEARTBEAT_PERIOD + m.sync_period + 1e-9
        assert st.t_lost - t_kill > 2 * HEARTBEAT_PERIOD  # not earlier than the rule says
        rt.run(0.2)
        al = _alarm(pg, "BUS_NODE_MISSING", "valve.tilt")
        assert al is not None and al.state != AlarmState.NORMAL
        assert pg.moves[-1].state == "aborted"
        assert pg.moves[-1].reason == "bus node valve.tilt lost"  # not "tilt: none fault"
        assert pg.state == "active"  # a joint's node: that joint stops, not the rig
        others = [int(pg.cs[k, mo.CS_MODE]) for k in range(len(pg.names)) if k != i]
        assert mo.MODE_FAULT not in others
        mem.commit()
        ev = MemoryReader(db).query("events", source="valve.tilt")
        assert any("node lost" in e["text"] for e in ev)
        al_rows = MemoryReader(db).query("alarms", kind="BUS_NODE_MISSING")
        assert al_rows and al_rows[0]["source"] == "valve.tilt"
        # recovery: the node boots again and is restarted, but the loss stays latched ...
        m.nodes.revive("valve.tilt")
        rt.run(0.2)
        assert not st.lost and m.nodes.node("valve.tilt").local.nmt.state == "OPERATIONAL"
        assert int(pg.cs[i, mo.CS_MODE]) == mo.MODE_FAULT
        assert _alarm(pg, "BUS_NODE_MISSING", "valve.tilt") is not None
        # ... until the reset
        assert pg.reset().accepted
        pg.acknowledge()
        rt.run(0.2)
        assert int(pg.cs[i, mo.CS_MODE]) == mo.MODE_HOLD
        assert _alarm(pg, "BUS_NODE_MISSING", "valve.tilt") is None
    finally:
        _close(m)
        mem.close()


@pytest.mark.parametrize("layout", ["devices", "axis"])
def test_loss_of_the_pump_node_stops_the_whole_rig(cfg, layout: str) -> None:
    pg, rt, m = _started(cfg, layout=layout)
    try:
        rt.run(0.5)
        t_kill = rt.t
        m.nodes.kill("pump")
        budget = 3 * HEARTBEAT_PERIOD + m.sync_period + pg.ts
        assert rt.run_until(lambda r: pg.state == "safe_stop", budget + 0.1)
        assert rt.t - t_kill <= budget + 1e-9
        assert "pump" in pg.state_reason
        assert all(int(x) in (mo.MODE_OFF, mo.MODE_FAULT) for x in pg.cs[:, mo.CS_MODE])
        rt.run(0.1)
        assert pg.state == "safe_stop"
        pg.reset()  # the node is still gone:
        rt.run(0.1)
        assert pg.state == "safe_stop"  # the link keeps the rig stopped while the node is lost
        m.nodes.revive("pump")
        rt.run(0.2)
        assert pg.reset().accepted
        rt.run(0.1)
        assert pg.state == "ready"
        assert pg.pump_start().accepted
        assert rt.run_until(lambda r: pg.state == "active", 10.0)
    finally:
        _close(m)


# ---- EMCY ---------------------------------------------------------------------------------------
def test_emcy_over_current_raises_the_node_alarm_and_stops_the_joint(cfg) -> None:
    pg, rt, m = _started(cfg)
    try:
        rt.run(0.2)
        m.nodes.inject_overcurrent("valve.swing")
        rt.run(0.1)
        assert m.status["valve.swing"].emcy == EMCY_OVERCURRENT
        al = _alarm(pg, "BUS_NODE_EMCY", "valve.swing")
        assert al is not None and al.value == EMCY_OVERCURRENT
        i = pg.names.index("swing")
        assert int(pg.cs[i, mo.CS_MODE]) == mo.MODE_FAULT
        assert _alarm(pg, "BUS_NODE_EMCY", "valve.tilt") is None
        m.nodes.inject_overcurrent("valve.swing", False)
        rt.run(0.1)
        assert m.status["valve.swing"].emcy == 0  # EMCY 0x0000: error reset
        assert pg.reset().accepted
        pg.acknowledge()
        rt.run(0.1)
        assert _alarm(pg, "BUS_NODE_EMCY", "valve.swing") is None
    finally:
        _close(m)


def test_emcy_sensor_fault_from_an_open_draw_wire(cfg) -> None:
    pg, rt, m = _started(cfg)
    try:
        m.nodes.sim.inject_fault("extension", "open_wire", rt.t + 0.05)
        rt.run(0.3)
        assert m.status["pos.extension"].emcy == EMCY_SENSOR
        assert _alarm(pg, "BUS_NODE_EMCY", "pos.extension") is not None
        assert _alarm(pg, "SENSOR_FAULT", "extension") is not None  # the program's own check
    finally:
        _close(m)


# ---- malformed and unexpected frames ------------------------------------------------------------
def test_wrong_dlc_and_unknown_cob_id_are_counted_not_raised(cfg) -> None:
    pg, rt, m = _started(cfg)
    bus = can.Bus(**m.bus_kw)
    try:
        rt.run(0.1)
        u0, b0 = m.monitor.unknown, m.bad_frames
        tp = next(p for p in m.specs[0].pdos if p.direction == "tpdo")
        bus.send(can.Message(arbitration_id=tp.cob_id(m.specs[0].node_id), data=b"\x01",
                             is_extended_id=False))  # fmt: skip
        bus.send(can.Message(arbitration_id=0x3FF, data=b"\x00" * 8, is_extended_id=False))
        bus.send(can.Message(arbitration_id=0x700 + 110, data=b"\x05\x00", is_extended_id=False))
        rt.run(0.1)
        assert m.monitor.unknown == u0 + 1
        assert m.bad_frames == b0 + 2
        assert pg.state == "active"
    finally:
        bus.shutdown()
        _close(m)


# ---- bus log ------------------------------------------------------------------------------------
def test_candump_log_is_written_and_decoded(cfg, tmp_path: Path) -> None:
    path = tmp_path / "bus.log"
    _pg, rt, m = _started(cfg, log_file=str(path))
    rt.run(0.1)
    _close(m)
    out = decode_log(path, cfg)
    kinds = {f["kind"] for f in out["frames"]}
    assert {"sync", "tpdo", "rpdo", "heartbeat", "sdo", "nmt"} <= kinds
    assert out["unknown"] == 0 and out["malformed"] == 0
    lv = [f for f in out["frames"] if f.get("node") == "panel" and f["kind"] == "tpdo"
          and "estop_ok" in f["signals"]]  # fmt: skip
    assert lv and lv[-1]["signals"]["estop_ok"] == 1.0


def test_a_malformed_log_names_file_and_line(cfg, tmp_path: Path) -> None:
    p = tmp_path / "bad.log"
    p.write_text("(1.0) vcan0 080#\n(1.1) vcan0 garbage\n")
    with pytest.raises(ConfigFormatError, match=r"bad\.log:2"):
        decode_log(p, cfg)


def test_axis_layout_loss_of_an_axis_valve_stops_its_joint(cfg) -> None:
    pg, rt, m = _started(cfg, layout="axis")
    try:
        rt.run(0.2)
        m.nodes.kill("axis.tilt")
        rt.run(3 * HEARTBEAT_PERIOD + m.sync_period + pg.ts)
        i = pg.names.index("tilt")
        assert int(pg.cs[i, mo.CS_MODE]) == mo.MODE_FAULT
        assert _alarm(pg, "BUS_NODE_MISSING", "axis.tilt") is not None
        assert pg.state == "active"
        assert m.nodes.outputs.ao[m.iomap.index("ao", "valve.tilt")] == 0.0  # coil dead
    finally:
        _close(m)


def test_bus_load_of_the_cyclic_traffic(cfg) -> None:
    """The SYNC frame is 47 bits; the whole image at 1 kHz cannot fit classic CAN at 1 Mbit/s
    (the reason for the 100 Hz bus cycle), at 100 Hz it fits."""
    from jumboctl.bus._profile import bus_load, frame_bits

    assert frame_bits(0) == 47 and frame_bits(8) == 111
    nodes = bus_profile(cfg)
    n_pdo = sum(len(n.pdos) for n in nodes)
    bits = 47 + sum(frame_bits(p.struct.size) for n in nodes for p in n.pdos)
    assert bits > 47 * (n_pdo + 1)
    assert bus_load(nodes, 100.0, 1e6, 0.05) == pytest.approx(
        (bits * 100 + len(nodes) * 55 / 0.05) / 1e6
    )
    assert bus_load(nodes, 1000.0, 1e6, 0.05) > 1.0
    assert bus_load(nodes, 100.0, 1e6, 0.05) < 0.5
    assert bus_load(bus_profile(cfg, "axis"), 100.0, 5e5, 0.05) < bus_load(nodes, 100.0, 5e5, 0.05)
