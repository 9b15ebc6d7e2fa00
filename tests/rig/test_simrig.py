"""The simulated rig: geometry, loads that follow the pose, one pump for every valve."""

from __future__ import annotations

import numpy as np
import pytest

from jumboctl.boom import actuator_loads, joints_to_actuators
from jumboctl.hydraulics import S_X
from jumboctl.rig import SimulatedRig, rig_layout


def test_layout_centres_every_joint_range_in_its_stroke(cfg) -> None:
    lay = rig_layout(cfg)
    for i in range(lay.n):
        x_lo = (lay.s_min[i] - lay.s0[i]) / lay.ratio[i]
        x_hi = (lay.s_max[i] - lay.s0[i]) / lay.ratio[i]
        assert 0.0 < x_lo < x_hi < lay.stroke[i]
        assert x_lo == pytest.approx(lay.stroke[i] - x_hi, abs=1e-9)  # same margin both ends


def test_pose_round_trips_through_the_piston_coordinates(cfg) -> None:
    q = np.array([0.2, 0.5, 1.3, -0.4, 0.3, -0.2, 1.1])
    sim = SimulatedRig(cfg, q0=q)
    np.testing.assert_allclose(sim.truth().q, q, atol=1e-9)
    s = joints_to_actuators(sim.boom, q)
    np.testing.assert_allclose(sim.actuator_coords()[:7], s, atol=1e-12)


def test_loads_follow_the_pose(cfg) -> None:
    """Gravity force and equivalent mass per actuator are the boom model's at the true pose
    (the drill-feed rod sees twice the carriage force and four times its mass, 1:2 rope)."""
    for q in (np.zeros(7), np.array([0.3, 0.8, 2.0, 0.5, -0.6, 0.4, 1.5])):
        sim = SimulatedRig(cfg, q0=q)
        f, m = actuator_loads(sim.boom, q, sim.truth().travel)
        np.testing.assert_allclose(sim.f_ext[:7], f, rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(sim.m_eff[:7], m, rtol=1e-9)
        i = sim.i_travel
        assert sim.m_eff[i] == pytest.approx(4.0 * sim.boom.params.drill[0])
    low = SimulatedRig(cfg, q0=np.zeros(7))
    high = SimulatedRig(cfg, q0=np.array([0.0, 0.9, 0.0, 0.0, -0.9, 0.0, 0.0]))
    # lifting the boom to 52 deg moves the centre of mass in: less load on the lift cylinders
    assert abs(high.f_ext[0]) < abs(low.f_ext[0])


def test_valves_do_not_move_without_valve_enable(cfg) -> None:
    sim = SimulatedRig(cfg)
    out = sim.iomap.new_outputs()
    out.ao[:] = 10.0  # every valve fully open ...
    out.do[sim.iomap.index("do", "valve_enable")] = 0.0  # ... but de-energised
    x0 = sim.js[:, S_X].copy()
    for _ in range(200):
        sim.step(out)
    assert np.max(np.abs(sim.js[:, S_X] - x0)) < 1e-3  # only settling under the load


def test_one_pump_feeds_every_valve(cfg) -> None:
    """With the pump running at full speed and the valves closed the relief valve limits the
    pressure; opening valves draws from the same node and the pressure falls."""
    sim = SimulatedRig(cfg)
    out = sim.iomap.new_outputs()
    m = sim.iomap
    out.do[m.index("do", "pump.run")] = 1.0
    out.do[m.index("do", "valve_enable")] = 1.0
    out.ao[m.index("ao", "pump.frequency_set")] = 50.0
    for _ in range(3000):
        sim.step(out)
    p_closed = sim.truth().p_supply
    assert sim.pump.relief.p_set < p_closed < sim.pump.relief.p_full + 2e5
    for name in ("rear_left", "rear_right", "extension", "tilt"):
        out.ao[m.index("ao", f"valve.{name}")] = 10.0 if name != "tilt" else -10.0
    for _ in range(300):
        sim.step(out)
    tr = sim.truth()
    assert tr.p_supply < p_closed - 5e6  # four open valves draw more than the pump gives


def test_supply_line_drop_is_the_valve_flow_over_the_line_conductance(make_rig) -> None:
    """During a move (flow from pump to valves) the valve block sees p_pump - Q/G_line."""
    from jumboctl.rig._simrig import E_G_LINE, E_P_BLOCK, E_Q_VALVES

    rig = make_rig()
    rig.pg.set_operation("manual")
    rig.rt.run(0.5)
    rig.sim.set_panel(lever={"extension": 1.0})
    rig.rt.run(1.0)
    env = rig.sim.env.copy()
    p_pump = rig.sim.truth().p_supply
    q = env[E_Q_VALVES]
    assert q > 1e-4  # flow to the valves
    rig.sim.step(rig.rt.outputs)  # one more cycle: its block pressure uses that flow
    assert rig.sim.env[E_P_BLOCK] == pytest.approx(p_pump - q / env[E_G_LINE], rel=1e-12)


def test_unloading_valve_vents_the_supply(cfg) -> None:
    sim = SimulatedRig(cfg)
    out = sim.iomap.new_outputs()
    m = sim.iomap
    out.do[m.index("do", "pump.run")] = 1.0
    out.ao[m.index("ao", "pump.frequency_set")] = 30.0
    for _ in range(2000):
        sim.step(out)
    assert sim.truth().p_supply > 20e6
    out.do[m.index("do", "pump.run")] = 0.0
    out.do[m.index("do", "pump.unload")] = 1.0
    for _ in range(2000):
        sim.step(out)
    assert sim.truth().p_supply < 1e6


def test_injections_are_validated(cfg) -> None:
    from jumboctl.errors import ParameterError

    sim = SimulatedRig(cfg)
    with pytest.raises(ParameterError, match=r"fault\.joint"):
        sim.inject_fault("nose", "stuck", 1.0)
    with pytest.raises(ParameterError):
        sim.inject_fault("tilt", "melt", 1.0)
    with pytest.raises(ParameterError, match="factor"):
        sim.inject_valve_fault("tilt", 2.0)
    with pytest.raises(ParameterError, match="lever"):
        sim.set_panel(lever={"tilt": 3.0})


def test_plant_substeps_converge(cfg, q_short) -> None:
    """The data set's substeps resolve the boom's hydraulics: with ideal sensors, a move at the
    default n_sub and at 4 x n_sub stays within 0.5 mm|mrad (the joints' tolerances are 1.5-3 mm)
    and 0.05 MPa of supply pressure."""
    from jumboctl.rig import RigProgram, Runtime

    acts = [
        a.model_copy(update={"position_sensor": {**a.position_sensor, "noise_std": 0.0},
                             "pressure_sensor": {**a.pressure_sensor, "noise_std": 0.0}})
        for a in cfg.actuators
    ]  # fmt: skip
    base = cfg.model_copy(update={"actuators": acts})
    out = {}
    for n in (cfg.timing.n_sub, 4 * cfg.timing.n_sub):
        c = base.model_copy(update={"timing": base.timing.model_copy(update={"n_sub": n})})
        rt = Runtime(RigProgram(c), SimulatedRig(c))
        assert rt.start_up()
        rt.program.move_joints(q_short)
        rt.run(3.0)
        out[n] = rt.recorder.arrays()
    a, b = out.values()
    m = min(len(a["t"]), len(b["t"]))
    assert np.abs(a["q_true"][:m] - b["q_true"][:m]).max() < 5e-4
    assert np.abs(a["p_supply"][:m] - b["p_supply"][:m]).max() < 5e4


def test_plant_with_the_oil_viscosity_folded_in_equals_the_joint_kernel(cfg) -> None:
    """plant_cycle steps each actuator with jpe (viscous leakage at the oil temperature folded
    in, made again when the temperature or jp changes): bit for bit what the joint kernel gives
    from jp and the oil temperature."""
    from jumboctl.hydraulics import joint_step
    from jumboctl.rig._simrig import E_P_BLOCK, E_T_OIL

    sim = SimulatedRig(cfg)
    m = sim.iomap
    out = m.new_outputs()
    out.do[m.index("do", "valve_enable")] = 1.0
    out.ao[sim.valve_ch] = np.linspace(-3.0, 3.0, len(sim.names))
    for k in range(30):
        if k == 10:
            sim.set_oil(t_oil=350.0)
        if k == 20:
            sim.inject_valve_fault("tilt", 0.5)
        js = sim.js.copy()
        sim.step(out)
        p_block = sim.env[E_P_BLOCK]
        for i in range(len(sim.names)):
            st = js[i].copy()
            joint_step(
                st, out.ao[sim.valve_ch[i]], sim.f_ext[i], sim.m_eff[i], sim.jp[i], sim.dt,
                sim.n_sub, p_block, sim.env[E_T_OIL],
            )  # fmt: skip
            assert np.array_equal(st, sim.js[i]), (k, i)
