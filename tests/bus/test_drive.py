"""The pump inverter's CiA 402 state machine (issue 20): the drive's transitions, the master's
controlword sequence, and both ends on the bus with the rig's inverter fault."""

from __future__ import annotations

import itertools

import pytest
from canopen.sdo.exceptions import SdoAbortedError

from jumboctl.bus import open_bus_rig
from jumboctl.bus._drive import (
    ENABLED,
    FAULT,
    QUICK_STOP,
    READY,
    SOD,
    SWITCHED_ON,
    Drive,
    DriveMaster,
    state_of,
    statusword,
)
from jumboctl.rig import load_rig

_ch = itertools.count()


def test_statuswords_read_back_as_their_states() -> None:
    for s in (SOD, READY, SWITCHED_ON, ENABLED, QUICK_STOP, FAULT):
        assert state_of(statusword(s)) == s
    assert statusword(ENABLED) & 0x6F == 0x27  # CiA 402: operation enabled
    assert statusword(FAULT) & 0x4F == 0x08


def test_drive_transitions() -> None:
    d = Drive()
    assert d.state == SOD
    assert d.command(0x0F, False) == SOD  # enable operation is not allowed from SOD
    assert d.command(0x06, False) == READY
    assert d.command(0x0F, False) == READY  # nor from READY (switch on first)
    assert d.command(0x07, False) == SWITCHED_ON
    assert d.command(0x0F, False) == ENABLED
    assert d.command(0x07, False) == SWITCHED_ON  # disable operation
    assert d.command(0x0F, False) == ENABLED
    assert d.command(0x0B, False) == QUICK_STOP  # quick stop: bit 2 low
    assert d.command(0x06, False) == READY  # the quick stop ended: SOD, then shutdown
    assert d.command(0x00, False) == SOD  # disable voltage
    assert d.command(0x0F, True) == FAULT
    assert d.command(0x80, True) == FAULT  # no reset while the cause is there
    assert d.command(0x00, False) == FAULT
    assert d.command(0x80, False) == SOD  # rising bit 7: fault reset
    d.command(0x06, False)
    d.command(0x80, False)  # bit 7 outside FAULT: no state change
    assert d.state == SOD  # (0x80: bits 1, 2 low = disable voltage)


def test_the_master_leads_the_drive_to_operation_enabled_and_resets_a_fault() -> None:
    d, m = Drive(), DriveMaster()
    for _ in range(4):
        m.status = statusword(d.command(m.controlword(run=True), False))
    assert m.running and d.state == ENABLED
    m.status = statusword(d.command(m.controlword(run=True), True))
    assert m.fault and not m.running
    for _ in range(3):  # the program still asks to run: no reset
        m.status = statusword(d.command(m.controlword(run=True), False))
    assert m.fault
    for _ in range(2):  # run dropped: a rising bit 7
        m.status = statusword(d.command(m.controlword(run=False), False))
    assert not m.fault
    for _ in range(4):
        m.status = statusword(d.command(m.controlword(run=True), False))
    assert m.running


def test_inverter_fault_over_the_bus() -> None:
    """The rig's inverter faults: the drive reports FAULT in its statusword, the program sees
    pump.fault and stops the pump; once the cause is gone and the operator resets, the master's
    fault reset and start sequence bring the pump back."""
    cfg = load_rig()[0]
    pg, rt, m = open_bus_rig(cfg, bus={"interface": "virtual", "channel": f"drv-{next(_ch)}"})
    try:
        assert rt.start_up()
        pump = m.nodes.node("pump")
        assert pump.drive.state == ENABLED and pump.local.sdo[0x6061].raw == 3
        m.nodes.sim.inject_pump_fault(True)
        rt.run(0.2)
        assert pump.drive.state == FAULT and m.drive.fault
        assert pg.pump.state == "fault"
        m.nodes.sim.inject_pump_fault(False)
        rt.run(0.2)
        pg.reset()
        pg.acknowledge()
        assert rt.run_until(lambda r: pg.state == "ready", 2.0)
        assert pg.pump_start().accepted
        assert rt.run_until(lambda r: pg.state == "active", 10.0)
        assert pump.drive.state == ENABLED
        with pytest.raises(SdoAbortedError) as e:
            m.write_param("pump", 0x6060, 0, 1, size=1)  # profile position: not supported
        assert e.value.code == 0x06090030
    finally:
        m.close()
        m.nodes.close()
