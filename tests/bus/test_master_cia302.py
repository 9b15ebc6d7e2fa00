"""The master as CiA 302 has an NMT master behave (issue 20, D1-D3, D9): state faults of started
nodes, restarts, the refusal and the shutdown; against our simulated nodes on the rig clock
(exact timing in heartbeat periods) and against canopen's own LocalNodes, built from our EDS
files, in a process of their own on a bus shared over loopback (python-can-remote), paced by the
wall clock."""

from __future__ import annotations

import itertools
import time

import can
import canopen
import numpy as np
import pytest

from jumboctl.bus import BusMaster, open_bus_rig
from jumboctl.bus._profile import HEARTBEAT_PERIOD
from jumboctl.bus._remote import NodeProcess
from jumboctl.rig import RigConfig, RigProgram, load_rig
from jumboctl.rig import _motion as mo

_ch = itertools.count()
#: heartbeat period of the wall-clock tests: short, but with 300 ms consumer times so that a
#: busy shared test machine does not starve a process past them (the benchmark measures 50 ms)
WALL_HB = 0.1


@pytest.fixture(scope="module")
def cfg() -> RigConfig:
    return load_rig()[0]


def _alarm(pg: RigProgram, code: str, source: str):
    return next((a for a in pg.alarms.alarms() if (a.code, a.source) == (code, source)), None)


def _until(pred, timeout: float = 2.0) -> bool:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.002)
    return bool(pred())


def _close(m: BusMaster) -> None:
    m.close()
    if m.nodes is not None:
        m.nodes.close()


@pytest.fixture
def q_short() -> np.ndarray:
    return np.array(
        [np.radians(4), np.radians(8), 0.5, np.radians(3), np.radians(-8), np.radians(-4), 0.4]
    )


def _rig(cfg: RigConfig, **kw):
    bus = {"interface": "virtual", "channel": f"cia302-{next(_ch)}"}
    pg, rt, m = open_bus_rig(cfg, bus=bus, **kw)
    assert rt.start_up(), (pg.state, pg.state_reason)
    return pg, rt, m, bus


@pytest.mark.parametrize("cmd", [0x02, 0x80])
def test_third_party_nmt_stop_or_pre_op_faults_the_joint_within_one_heartbeat(
    cfg, q_short, cmd: int
) -> None:
    """D1: a tool on the bus stops (or sends to PRE-OPERATIONAL) the tilt valve amplifier
    during a move. Its heartbeat goes on; the first one that shows the state raises
    BUS_NODE_STATE and faults the joint: within one heartbeat period and one bus cycle. The
    master resets and restarts the node; the fault stays latched until the operator's reset."""
    pg, rt, m, bus = _rig(cfg)
    tool = can.Bus(**bus)
    try:
        assert pg.move_joints(q_short).accepted
        rt.run(0.5)
        tool.send(can.Message(arbitration_id=0x000, data=[cmd, 5], is_extended_id=False))
        n = m.nodes.node("valve.tilt")
        assert _until(lambda: n.state != 5)
        t0 = rt.t
        i = pg.names.index("tilt")
        budget = HEARTBEAT_PERIOD + m.sync_period + pg.ts
        assert rt.run_until(lambda r: int(pg.cs[i, mo.CS_MODE]) == mo.MODE_FAULT, budget + 0.2)
        assert rt.t - t0 <= budget + 1e-9
        al = _alarm(pg, "BUS_NODE_STATE", "valve.tilt")
        assert al is not None and al.value == (4 if cmd == 0x02 else 127)
        assert pg.moves[-1].state == "aborted"
        assert pg.moves[-1].reason.startswith("bus node valve.tilt not OPERATIONAL")
        assert pg.state == "active"  # a joint's node: that joint stops, not the rig
        k = m.nodes.sim.iomap.index("ao", "valve.tilt")
        assert m.nodes.outputs.ao[k] == 0.0
        rt.run(0.3)  # reset communication, boot-up, check, start
        st = m.status["valve.tilt"]
        assert n.state == 5 and st.restarts == 1 and not st.state_fault
        assert int(pg.cs[i, mo.CS_MODE]) == mo.MODE_FAULT  # latched
        assert pg.reset().accepted
        pg.acknowledge()
        rt.run(0.2)
        assert int(pg.cs[i, mo.CS_MODE]) == mo.MODE_HOLD
        assert _alarm(pg, "BUS_NODE_STATE", "valve.tilt") is None
    finally:
        tool.shutdown()
        _close(m)


def test_a_fast_reboot_is_a_state_fault(cfg) -> None:
    """D1: a node that reboots faster than the consumer time (boot-up, heartbeat on) is seen
    at its boot-up, although it is never missing; the safety node's fault stops the rig."""
    pg, rt, m, _bus = _rig(cfg)
    try:
        rt.run(0.3)
        m.nodes.revive("pump")  # boot-up now, PRE-OPERATIONAL
        assert rt.run_until(lambda r: pg.state == "safe_stop", HEARTBEAT_PERIOD)
        assert "pump not OPERATIONAL (NMT state 0)" in pg.state_reason
        assert not m.status["pump"].lost
        rt.run(0.2)
        assert m.nodes.node("pump").state == 5 and m.status["pump"].restarts == 1
        assert pg.reset().accepted
        rt.run(0.1)
        assert pg.state == "ready"
    finally:
        _close(m)


def test_close_leaves_safe_outputs_and_every_node_stopped(cfg) -> None:
    _pg, rt, m, _bus = _rig(cfg)
    nodes = m.nodes
    try:
        rt.run(0.2)
        assert nodes.outputs.do[nodes.sim.iomap.index("do", "valve_enable")] == 1.0
        m.close()
        assert _until(lambda: all(n.state == 4 for n in nodes.nodes.values()))
        assert nodes.outputs.do[nodes.sim.iomap.index("do", "valve_enable")] == 0.0
        assert nodes.outputs.do[nodes.sim.iomap.index("do", "pump.unload")] == 1.0
        assert not any(nodes.outputs.ao)
    finally:
        nodes.close()


# ---- against canopen's LocalNodes in another process -------------------------------------------
@pytest.fixture(scope="module")
def peers():
    """30 canopen LocalNodes from our EDS files (heartbeats every WALL_HB, wall clock), booted
    when their process starts: before any master of these tests exists."""
    with NodeProcess("eds", heartbeat_ms=round(WALL_HB * 1000)) as p:
        yield p


def test_master_starts_canopen_nodes_that_booted_before_it(cfg, peers) -> None:
    """D2, D3: nodes that booted long before the master; canopen's slave answers the reset
    communication with no boot-up message, only its heartbeat (state 0): the master finds them
    by it, checks them, writes their PDO parameters and starts them; paced by the wall clock,
    no node is lost over 1 s."""
    _pg, rt, m = open_bus_rig(cfg, bus=peers.bus, simulate_nodes=False, heartbeat_period=WALL_HB)
    try:
        assert m.realtime and m.configure_pdos
        assert all(st.started for st in m.status.values())
        w0 = time.perf_counter()
        rt.run(1.0)
        assert time.perf_counter() - w0 >= 0.9  # paced: rig time cannot run ahead of the wall
        assert not [st.spec.name for st in m.status.values() if st.lost or st.faults]
        assert {v["state"] for v in m.node_views()} == {"OPERATIONAL"}
        assert m.syncs >= 90 and m.monitor.unknown == 0
    finally:
        m.close()
    # the master's close stopped them: canopen's own heartbeats say so
    tool = canopen.Network()
    tool.connect(**peers.bus)
    try:
        node = tool.add_node(5, canopen.ObjectDictionary())
        assert node.nmt.wait_for_heartbeat(1.0) == "STOPPED"
    finally:
        tool.disconnect()


def test_third_party_stop_and_reboot_of_canopen_nodes(cfg, peers) -> None:
    """D1, D3 against canopen's slaves: a third party's NMT stop of the tilt valve, then the
    swing valve rebooting by itself (boot-up, PRE-OPERATIONAL); each is an alarm and a joint
    fault, and the master brings each node back to OPERATIONAL."""
    pg, rt, m = open_bus_rig(cfg, bus=peers.bus, simulate_nodes=False, heartbeat_period=WALL_HB)
    tool = canopen.Network()
    tool.connect(**peers.bus)
    try:
        rt.run(0.3)
        # (the joints are already in FAULT here: these nodes send zeros, sensor faults)
        tool.send_message(0x000, bytes([0x02, 5]))  # NMT stop, node 5 (valve.tilt)
        assert rt.run_until(lambda r: _alarm(pg, "BUS_NODE_STATE", "valve.tilt"), 1.0)
        assert ("valve.tilt", "state") in [(n, k) for n, k, _ in m.link.reactions]
        assert rt.run_until(lambda r: m.status["valve.tilt"].restarts == 1, 2.0)
        peers.command("boot valve.swing")
        assert rt.run_until(lambda r: _alarm(pg, "BUS_NODE_STATE", "valve.swing"), 1.0)
        assert _alarm(pg, "BUS_NODE_STATE", "valve.swing").value == 0  # a boot-up
        assert rt.run_until(lambda r: m.status["valve.swing"].restarts == 1, 2.0)
        rt.run(0.3)
        assert m.status["valve.tilt"].state == m.status["valve.swing"].state == "OPERATIONAL"
        assert not any(st.lost for st in m.status.values())
    finally:
        tool.disconnect()
        m.close()


def test_the_rig_over_a_bus_shared_between_processes(cfg) -> None:
    """D2, deliverable 1: our simulated nodes in a process of their own on the wall clock, the
    master in this one, paced: the rig starts (the pump through CiA 402), holds without a loss,
    and a node that goes silent there is lost here."""
    with NodeProcess("sim", heartbeat_ms=round(WALL_HB * 1000)) as p:
        pg, rt, m = open_bus_rig(cfg, bus=p.bus, simulate_nodes=False, heartbeat_period=WALL_HB)
        try:
            assert m.realtime
            assert rt.start_up(10.0), (pg.state, pg.state_reason)
            rt.run(0.5)
            assert pg.state == "active" and not any(st.lost for st in m.status.values())
            assert m.drive.running
            p.command("kill valve.tilt")
            assert rt.run_until(lambda r: m.status["valve.tilt"].lost, 2.0)
            i = pg.names.index("tilt")
            assert rt.run_until(lambda r: int(pg.cs[i, mo.CS_MODE]) == mo.MODE_FAULT, 0.1)
            assert _alarm(pg, "BUS_NODE_MISSING", "valve.tilt") is not None
        finally:
            m.close()
