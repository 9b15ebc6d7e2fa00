"""The pump controller alone: its state machine, its speed law, its outputs."""

from __future__ import annotations

import numpy as np
import pytest

from jumboctl.hydraulics import load_joint, load_pump
from jumboctl.rig import PumpController
from jumboctl.rig._config import PumpControl

TS = 0.02


def _ctl(**kw: float) -> PumpController:
    return PumpController(PumpControl(**kw), load_pump("power_pack"), [load_joint("boom_rear")] * 2)


def _r(
    p: float = 21e6, t_oil: float = 313.15, level: float = 0.8, f: float = 20.0,
    fault: bool = False,
):  # fmt: skip
    from jumboctl.rig._pump import PumpReadings

    return PumpReadings(p, t_oil, level, f, True, fault, True, True)


def test_start_sequence_starts_unloaded_then_loads_and_runs() -> None:
    c = _ctl()
    assert c.start() is None
    u = np.zeros(2)
    states, unload = [], []
    t = 0.0
    p = 0.3e6
    while t < 3.0 and c.state != "running":
        c.tick(t, TS, _r(p=p), u)
        states.append(c.state)
        unload.append(c.unload)
        t += TS
        if not c.unload:
            p += 2e6  # the supply builds once loaded
    assert states[0] == "starting" and c.state == "running"
    assert unload[0] and not unload[-1]  # unloaded for the first 0.5 s only
    assert 0.5 - TS <= unload.index(False) * TS <= 0.5 + TS
    assert c.run and c.f_cmd >= load_pump("power_pack").inverter.f_min


def test_start_times_out_without_pressure() -> None:
    c = _ctl(start_time_limit=2.0)
    c.start()
    failures: list[str] = []
    t = 0.0
    while t < 3.0:
        failures += c.tick(t, TS, _r(p=5e6), np.zeros(2))
        t += TS
    assert c.state == "fault" and len(failures) == 1 and "within 2 s" in failures[0]
    assert not c.run and c.unload and c.f_cmd == 0.0
    assert c.start() is not None  # no restart while in fault
    c.reset()
    assert c.state == "off" and c.start() is None


@pytest.mark.parametrize(
    ("reading", "why"),
    [
        ({"level": 0.1}, "oil level"),
        ({"t_oil": 250.0}, "too cold"),
        ({"t_oil": 360.0}, "too hot"),
        ({"fault": True}, "inverter"),
    ],
)
def test_start_checks(reading: dict, why: str) -> None:
    c = _ctl()
    c.start()
    failures = c.tick(0.0, TS, _r(**reading), np.zeros(2))
    assert c.state == "fault" and why in failures[0]


def _running() -> PumpController:
    c = _ctl()
    c.start()
    t = 0.0
    while c.state != "running":
        c.tick(t, TS, _r(p=21e6), np.zeros(2))
        t += TS
    return c


def test_pi_raises_the_speed_when_the_pressure_sags_and_lowers_it_when_high() -> None:
    c = _ctl(feedforward=False)
    c.start()
    t = 0.0
    while c.state != "running":
        c.tick(t, TS, _r(p=21e6), np.zeros(2))
        t += TS
    assert c.f_cmd == c.pump.inverter.f_min  # at p_set with no demand: idling at f_min
    c.tick(t, TS, _r(p=17e6), np.zeros(2))
    assert c.f_cmd == pytest.approx(4e6 * c.ctl.kp)  # 4 MPa low: P action, I still 0
    i1 = c.integral
    assert i1 == pytest.approx(c.ctl.ki * TS * 4e6)
    c.tick(t + TS, TS, _r(p=17e6), np.zeros(2))
    assert c.f_cmd == pytest.approx(4e6 * c.ctl.kp + i1)  # and the integral builds
    i2 = c.integral
    for k in range(200):  # 4 s far above p_set, pinned at f_min: no integral wind-down
        c.tick(t + (k + 2) * TS, TS, _r(p=24e6), np.zeros(2))
    assert c.f_cmd == c.pump.inverter.f_min
    assert c.integral == i2  # conditional integration (clamping anti-windup)


def test_flow_demand_feedforward_from_the_valve_openings() -> None:
    c = _running()
    q_half = c.demand(np.array([5.0, 0.0]))
    q_full = c.demand(np.array([10.0, -10.0]))
    assert q_full == pytest.approx(4 * q_half)
    assert c.demand(np.array([30.0, 0.0])) == pytest.approx(2 * q_half)  # saturates at full
    c.tick(1.0, TS, _r(p=21e6), np.array([10.0, 10.0]))
    f_ff = c.f_cmd
    c.tick(1.0 + TS, TS, _r(p=21e6), np.zeros(2))
    assert f_ff > c.f_cmd + 10.0
    c.anticipate(1.5e-3)  # a move announces 90 L/min
    c.tick(1.0 + 2 * TS, TS, _r(p=21e6), np.zeros(2))
    assert c.f_cmd == pytest.approx(min(1.5e-3 * c._f_per_q + c.integral, 50.0), rel=1e-6)


def test_a_planned_move_spins_the_pump_up_even_with_the_relief_holding_the_supply_high():
    c = _running()
    for k in range(50):  # idle, the relief valve holding the supply 2 MPa above p_set
        c.tick(1.0 + k * TS, TS, _r(p=c.ctl.p_set + 2e6, f=c.pump.inverter.f_min), np.zeros(2))
    assert c.f_cmd == c.pump.inverter.f_min  # the P term alone keeps it at f_min
    c.anticipate(1.2e-3)
    c.tick(2.0, TS, _r(p=c.ctl.p_set + 2e6, f=c.pump.inverter.f_min), np.zeros(2))
    f_plan = 1.2e-3 * c._f_per_q
    assert c.f_cmd == pytest.approx(f_plan, rel=1e-9) and f_plan > c.pump.inverter.f_min + 10
    # the program waits for the inverter's ramp: (f_plan - f_now) / ramp
    inv = c.pump.inverter
    assert c.spin_up_time(1.2e-3, inv.f_min) == pytest.approx((f_plan - inv.f_min) / inv.ramp)
    assert c.spin_up_time(1.2e-3, f_plan + 1.0) == 0.0
    assert c.spin_up_time(1.0, inv.f_min) == pytest.approx((inv.f_max - inv.f_min) / inv.ramp)
    c.anticipate(0.0)  # the move ends: back to the speed law
    c.tick(2.0 + TS, TS, _r(p=c.ctl.p_set + 2e6, f=f_plan), np.zeros(2))
    assert c.f_cmd == c.pump.inverter.f_min


def test_stop_unloads_and_ends_off_when_the_inverter_stops() -> None:
    c = _running()
    c.stop()
    c.tick(2.0, TS, _r(f=30.0), np.zeros(2))
    assert c.state == "stopping" and not c.run and c.unload
    c.tick(2.0 + TS, TS, _r(f=0.2), np.zeros(2))
    assert c.state == "off"
