"""Our simulated nodes against canopen's own master side (RemoteNode: SDO client, NMT master,
heartbeat and EMCY consumer, PDO maps read by SDO): CiA 301 behaviour (issue 20, D4-D6, D8).

The nodes run on the rig clock here, advanced by the test, so that counts of heartbeats in a
stretch of rig time are exact; frames still travel through python-can's virtual bus and the
notifier threads of both ends, so every check waits for the frames it needs."""

from __future__ import annotations

import itertools
import struct
import time
from pathlib import Path

import canopen
import pytest
from canopen.sdo.exceptions import SdoAbortedError, SdoCommunicationError

from jumboctl.bus import SimulatedNodes, bus_profile, export_eds
from jumboctl.bus._nodes import (
    ABORT_NOT_MAPPABLE,
    ABORT_STATE,
    ABORT_UNSUPPORTED,
    ABORT_VALUE,
    EMCY_HEARTBEAT,
    EMCY_OVERCURRENT,
)
from jumboctl.bus._profile import MASTER_ID, to_raw
from jumboctl.rig import RigConfig, load_rig

_ch = itertools.count()


@pytest.fixture(scope="module")
def cfg() -> RigConfig:
    return load_rig()[0]


@pytest.fixture
def rig(cfg, tmp_path: Path):
    """(nodes, network, {name: RemoteNode from our EDS file}) on a fresh virtual channel."""
    bus = {"interface": "virtual", "channel": f"cia301-{next(_ch)}"}
    nodes = SimulatedNodes(cfg, bus=bus)
    net = canopen.Network()
    net.connect(**bus)
    remote = {}
    for s in bus_profile(cfg):
        if s.name in ("valve.tilt", "pos.tilt", "pump"):
            p = tmp_path / f"{s.name}.eds"
            p.write_text(export_eds(s, 50))
            remote[s.name] = net.add_node(s.node_id, str(p))
    nodes.power_on()
    try:
        yield nodes, net, remote
    finally:
        net.disconnect()
        nodes.close()


def _advance(nodes: SimulatedNodes, seconds: float) -> None:
    """Rig time on by ``seconds`` in fast periods (heartbeats and consumer checks included)."""
    dt = nodes.cfg.timing.fast_period
    for _ in range(round(seconds / dt)):
        nodes.advance(dt)


def _until(pred, timeout: float = 2.0) -> bool:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.002)
    return bool(pred())


def _emcy_after(v, n0: int, code: int, timeout: float = 2.0):
    """The first EMCY of ``code`` that node ``v`` sent after its log held n0 entries, or None
    (polled: canopen's EmcyConsumer.wait sees only an EMCY that comes after it is called)."""
    found: list = []

    def seen() -> bool:
        found[:] = [e for e in v.emcy.log[n0:] if e.code == code]
        return bool(found)

    return found[0] if _until(seen, timeout) else None


def test_sdo_identity_and_abort_codes(rig) -> None:
    _nodes, _net, r = rig
    v = r["valve.tilt"]
    assert v.sdo[0x1000].raw == 408
    assert v.sdo[0x1018][1].raw == 0x00000A5B
    assert v.sdo[0x1018][2].raw == 408000 + 5
    assert v.sdo[0x1016][1].raw >> 16 == MASTER_ID
    with pytest.raises(SdoAbortedError) as e:
        v.sdo[0x1000].raw = 5
    assert e.value.code == 0x06010002  # attempt to write a read-only object
    with pytest.raises(SdoAbortedError) as e:
        v.sdo.upload(0x5555, 0)
    assert e.value.code == 0x06020000  # object does not exist
    with pytest.raises(SdoAbortedError) as e:
        v.sdo[0x1003][0].raw = 3
    assert e.value.code == ABORT_VALUE


def test_nmt_services_per_state_and_resets(rig) -> None:
    """STOPPED answers no SDO; PRE-OPERATIONAL does but drops RPDOs; reset node and reset
    communication send a boot-up and restore their areas."""
    nodes, net, r = rig
    v = r["valve.tilt"]
    n = nodes.node("valve.tilt")
    v.sdo[0x2000][1].raw = 650
    v.sdo[0x1017].raw = 20
    v.nmt.state = "STOPPED"
    assert _until(lambda: n.state == 4)
    with pytest.raises(SdoCommunicationError):
        v.sdo[0x1000].raw  # noqa: B018 -- no answer in STOPPED
    v.nmt.state = "PRE-OPERATIONAL"
    assert _until(lambda: n.state == 127)
    assert v.sdo[0x2000][1].raw == 650
    rp = next(p for p in n.spec.pdos if p.direction == "rpdo")
    net.send_message(rp.cob_id(5), rp.encode({"valve.tilt": 4.0, "valve_enable": 1.0}))
    time.sleep(0.05)
    assert n.pending == {}  # an RPDO in PRE-OPERATIONAL is dropped, not kept for the start
    v.nmt.state = "OPERATIONAL"
    assert _until(lambda: n.state == 5)
    net.send_message(0x080, b"")
    time.sleep(0.05)
    assert n.held.get("valve.tilt", 0.0) == 0.0
    # reset communication: 0x1017 back to 50 ms, the application value stays
    v.nmt.state = "RESET COMMUNICATION"
    v.nmt.wait_for_bootup(2.0)
    assert _until(lambda: n.state == 127)
    assert v.sdo[0x1017].raw == 50
    assert v.sdo[0x2000][1].raw == 650
    # reset node: the application value too
    v.nmt.state = "RESET"
    v.nmt.wait_for_bootup(2.0)
    assert _until(lambda: n.state == 127)
    assert v.sdo[0x2000][1].raw == 800


def test_heartbeat_producer_follows_0x1017(rig) -> None:
    """One producer whatever is written: 50 ms -> 20 per rig second, 20 ms -> 50, 0 -> none."""
    nodes, net, r = rig
    v = r["pos.tilt"]
    seen: list[int] = []
    net.subscribe(0x700 + 25, lambda cid, data, ts: seen.append(data[0]))

    def count(seconds: float) -> int:
        time.sleep(0.05)
        k0 = len(seen)
        _advance(nodes, seconds)
        time.sleep(0.1)
        return len(seen) - k0

    # windows of 1.005 s: the first heartbeat one period after the boot-up or the write
    assert count(1.005) == 20
    v.sdo[0x1017].raw = 20
    assert count(1.005) == 50
    v.sdo[0x1017].raw = 20  # written again: still one producer
    assert count(1.005) == 50
    v.sdo[0x1017].raw = 0
    assert count(1.005) == 0
    assert set(seen) == {127}


def test_pdo_parameters_take_effect_in_pre_operational(rig) -> None:
    """canopen's own PDO configuration (RemoteNode.tpdo, CiA 301's procedure) remaps TPDO1 of
    the position transducer to the position alone; the frame after the start has that layout
    and the live value. In OPERATIONAL, and against the procedure, the writes are refused."""
    nodes, net, r = rig
    v = r["pos.tilt"]
    n = nodes.node("pos.tilt")
    v.nmt.state = "OPERATIONAL"
    assert _until(lambda: n.state == 5)
    with pytest.raises(SdoAbortedError) as e:
        v.sdo[0x1A00][1].raw = 0x60040020
    assert e.value.code == ABORT_STATE
    v.nmt.state = "PRE-OPERATIONAL"
    assert _until(lambda: n.state == 127)
    with pytest.raises(SdoAbortedError) as e:  # the PDO is valid: no remapping
        v.sdo[0x1A00][0].raw = 0
    assert e.value.code == ABORT_UNSUPPORTED
    v.sdo[0x1800][1].raw = 0x80000000 | 0x180 + 25
    v.sdo[0x1A00][0].raw = 0
    with pytest.raises(SdoAbortedError) as e:  # device type is no process object
        v.sdo[0x1A00][1].raw = 0x10000020
    assert e.value.code == ABORT_NOT_MAPPABLE
    v.sdo[0x1800][1].raw = 0x180 + 25  # valid again, as it was
    v.tpdo.read()
    t1 = v.tpdo[1]
    t1.clear()
    t1.add_variable(0x6004, 0)
    t1.trans_type = 2  # every second SYNC
    t1.enabled = True
    t1.save()
    assert v.sdo[0x1A00][0].raw == 1 and v.sdo[0x1800][2].raw == 2
    v.nmt.state = "OPERATIONAL"
    assert _until(lambda: n.state == 5)
    frames: list[bytes] = []
    net.subscribe(0x180 + 25, lambda cid, data, ts: frames.append(bytes(data)))
    for _ in range(4):
        net.send_message(0x080, b"")
        time.sleep(0.02)
    assert _until(lambda: len(frames) == 2)
    time.sleep(0.05)
    assert len(frames) == 2  # every second of 4 SYNCs
    sc = n.fields[(0x6004, 0)][1][0].scale
    want = to_raw(nodes.sim.inputs.get("pos.tilt"), sc, "i")
    assert frames[-1] == struct.pack("<i", want)


def test_process_values_by_sdo_are_live(rig) -> None:
    nodes, _net, r = rig
    v = r["pos.tilt"]
    x = nodes.sim.inputs.get("pos.tilt")
    sc = nodes.node("pos.tilt").fields[(0x6004, 0)][1][0].scale
    assert v.sdo[0x6004].raw == to_raw(x, sc, "i") != 0


def test_emcy_sets_the_error_register_and_history(rig) -> None:
    nodes, net, r = rig
    v = r["valve.tilt"]
    v.nmt.state = "OPERATIONAL"
    assert _until(lambda: nodes.node("valve.tilt").state == 5)
    n0 = len(v.emcy.log)
    nodes.inject_overcurrent("valve.tilt")
    net.send_message(0x080, b"")
    err = _emcy_after(v, n0, EMCY_OVERCURRENT)
    assert err is not None and err.register == 0x03
    assert v.sdo[0x1001].raw == 0x03
    assert v.sdo[0x1003][0].raw == 1 and v.sdo[0x1003][1].raw == EMCY_OVERCURRENT
    n0 = len(v.emcy.log)
    nodes.inject_overcurrent("valve.tilt", False)
    net.send_message(0x080, b"")
    assert _emcy_after(v, n0, 0x0000) is not None
    assert v.sdo[0x1001].raw == 0 and v.sdo[0x1003][0].raw == 1  # the history stays
    v.sdo[0x1003][0].raw = 0
    assert v.sdo[0x1003][0].raw == 0


def test_master_heartbeat_loss_drops_the_outputs(rig) -> None:
    """The master's heartbeat (0x77F) is consumed per 0x1016: after it stops for longer than
    the consumer time the valve amplifier sends EMCY 0x8130, leaves OPERATIONAL and its coil
    current goes to zero."""
    nodes, net, r = rig
    v = r["valve.tilt"]
    n = nodes.node("valve.tilt")
    v.nmt.state = "OPERATIONAL"
    net.send_message(0x700 + MASTER_ID, bytes([5]))
    assert _until(lambda: n.state == 5 and n.last_master is not None)
    rp = next(p for p in n.spec.pdos if p.direction == "rpdo")
    net.send_message(rp.cob_id(5), rp.encode({"valve.tilt": 4.0, "valve_enable": 1.0}))
    time.sleep(0.02)
    net.send_message(0x080, b"")
    k = nodes.sim.iomap.index("ao", "valve.tilt")
    assert _until(lambda: nodes.outputs.ao[k] == pytest.approx(4.0, abs=1e-3))
    consumer = (v.sdo[0x1016][1].raw & 0xFFFF) / 1000
    n0 = len(v.emcy.log)
    _advance(nodes, consumer * 0.9)
    assert n.state == 5  # not yet
    _advance(nodes, consumer * 0.2)
    assert n.state == 127
    assert _emcy_after(v, n0, EMCY_HEARTBEAT) is not None
    net.send_message(0x080, b"")
    assert _until(lambda: nodes.outputs.ao[k] == 0.0)
