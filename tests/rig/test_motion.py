"""The fast motion task: compiled == reference, conversions, compensation, modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jumboctl import sensors as s
from jumboctl.rig import _motion as mo


def _run(make_rig, q, compiled: bool):
    rig = make_rig(compiled=compiled, trace=6000, seed=7)
    rig.pg.move_joints(q)
    rig.rt.run(4.0)
    rig.sim.inject_fault("tilt", "spikes", rig.rt.t + 0.2, spike_probability=0.05)
    rig.rt.run(1.0)
    return rig


def test_compiled_fast_task_equals_the_reference(make_rig, q_short) -> None:
    """The fused compiled chunk and the Python reference of motion_cycle, on the same plant
    (compiled) and the same seeded noise stream, over a move with noise, spikes and faults."""
    a = _run(make_rig, q_short, compiled=True)
    b = _run(make_rig, q_short, compiled=False)
    assert a.rt.fused and not b.rt.fused
    np.testing.assert_allclose(a.rt.trace, b.rt.trace, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.pg.cs, b.pg.cs, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.sim.js, b.sim.js, rtol=1e-9, atol=1e-9)
    assert a.pg.moves[-1].state == b.pg.moves[-1].state
    # the run exercised the fault path (spikes on tilt are rejected, counted, then fault)
    i = a.pg.names.index("tilt")
    assert a.pg.cs[i, mo.CS_MODE] == mo.MODE_FAULT


@pytest.mark.parametrize(
    "sensor",
    [
        {"sensor": "draw_wire", "range_max": 2.0, "adc_bits": 16},
        {"sensor": "draw_wire", "range_max": 2.0, "output": "0-10V"},
        {"sensor": "encoder", "range_min": 0.0, "range_max": 6.6},
        {"sensor": "pressure"},
    ],
)
def test_engineering_inverts_the_transmitter(sensor) -> None:
    """signal = sig_lo + (x - range_min) k_sig (the simulated card) and back (the program)."""
    sen = s.load_sensor({**sensor, "noise_std": 0.0})
    p = sen.pack()
    st = s.sensor_state()
    for x in np.linspace(sen.range_min, sen.range_max, 7)[1:-1]:
        reading = s.sensor_measure(float(x), 0.0, st, p)
        st = s.sensor_state()
        if p[s.P_OUTPUT] == s.OUT_DIGITAL:
            sig = reading / p[s.P_RESOLUTION]
        else:
            sig = p[s.P_SIG_LO] + (reading - p[s.P_RANGE_MIN]) * p[s.P_K_SIG]
        assert mo._engineering(sig, p) == pytest.approx(reading, abs=1e-12 * sen.range_max)
        assert mo._engineering_nb(sig, p) == mo._engineering(sig, p)


def test_open_wire_signal_is_a_fault_status() -> None:
    p = s.load_sensor({"sensor": "draw_wire", "range_max": 2.0}).pack()
    assert s.reading_status(mo._engineering(0.0, p), p) == s.STATUS_FAULT_LOW  # 0 mA
    assert s.reading_status(mo._engineering(12.0, p), p) == s.STATUS_OK


def test_deadband_compensation_is_continuous_odd_and_limited() -> None:
    db, u_max = 0.7, 10.0
    u = np.linspace(-12, 12, 24001)
    c = np.array([mo._compensate(x, db, u_max, 0.1 * db) for x in u])
    assert np.all(np.abs(np.diff(c)) <= (1 + db / (0.1 * db)) * np.diff(u).max() + 1e-12)
    np.testing.assert_allclose(c, -c[::-1], atol=1e-12)  # odd
    assert np.all(np.abs(c) <= u_max)
    big = np.abs(u) >= 0.1 * db
    np.testing.assert_allclose(np.abs(c[big & (np.abs(u) < u_max - db)]),
                               np.abs(u[big & (np.abs(u) < u_max - db)]) + db)  # fmt: skip
    assert mo._compensate(0.3, 0.0, u_max, 0.0) == 0.3  # no deadband: identity


def _cycle_setup(n: int = 1):
    """A minimal one-actuator fast task (ideal draw-wire, PID, no profile)."""
    from jumboctl.control import FuzzyPIDParams, PIDParams
    from jumboctl.control.profile import profile_param_size
    from jumboctl.fuzzy._lookup import to_lookup_table
    from jumboctl.fuzzy.paper import paper_fuzzy_pid

    fis = paper_fuzzy_pid()
    lut = to_lookup_table(fis, 21).packed
    pid = PIDParams(ts=1e-3, kp=100.0, ki=0.0, u_min=-10, u_max=10)
    fz = np.stack([FuzzyPIDParams(pid=pid).pack(fis)] * n)
    mp = np.zeros((n, mo.N_MP))
    mp[:, mo.MP_X_MIN], mp[:, mo.MP_X_MAX] = 0.05, 1.0
    mp[:, mo.MP_U_MAX] = 10.0
    mp[:, mo.MP_FERR], mp[:, mo.MP_FERR_T] = 0.05, 0.2
    mp[:, mo.MP_SAT_T], mp[:, mo.MP_STUCK_T], mp[:, mo.MP_STUCK_DX] = 1.0, 1.0, 1e-3
    mp[:, mo.MP_STUCK_U], mp[:, mo.MP_TOL], mp[:, mo.MP_CTRL] = 0.02, 1e-3, mo.CTRL_PID
    mp[:, mo.MP_KP0], mp[:, mo.MP_JOG], mp[:, mo.MP_AMAX] = 100.0, 0.1, 1.0
    mp[:, mo.MP_HARD_MIN], mp[:, mo.MP_HARD_MAX] = 0.0, 1.1
    mp[:, mo.MP_RATE] = 1.0
    mp[:, mo.MP_EPS] = 0.0  # no deadband in this setup
    ideal = {"sensor": "draw_wire", "noise_std": 0.0, "adc_bits": 0}
    sp = np.stack([s.load_sensor(ideal).pack()] * n)
    cs = np.zeros((n, mo.N_CS))
    pr = np.zeros((n, profile_param_size))
    gs = np.zeros(mo.N_GS)
    gs[mo.GS_DEADLINE] = math.inf
    gs[mo.GS_SUPPLY_OK] = 1.0
    ai = np.zeros(1 + n)  # pos + lever
    di = np.array([1.0, 1.0])
    ao = np.zeros(n)
    do = np.zeros(1)
    idx = np.arange(n, dtype=np.int64)
    args = (mp, sp, cs, pr, fz, lut, gs, idx, idx, idx + n, np.zeros(3))
    return ai, di, ao, do, args


def _sig(x: float, sp: np.ndarray) -> float:
    return sp[s.P_SIG_LO] + (x - sp[s.P_RANGE_MIN]) * sp[s.P_K_SIG]


def test_modes_off_hold_fault_and_the_valve() -> None:
    ai, di, ao, do, args = _cycle_setup()
    mp, sp, cs = args[0], args[1], args[2]
    ai[0] = _sig(0.5, sp[0])
    mo.motion_cycle(0.0, 1e-3, ai, di, ao, do, *args)
    assert ao[0] == 0.0 and do[0] == 1.0  # OFF: neutral, but enabled
    cs[0, mo.CS_MODE] = mo.MODE_HOLD
    cs[0, mo.CS_R] = 0.51  # 10 mm to go
    mo.motion_cycle(1e-3, 1e-3, ai, di, ao, do, *args)
    assert ao[0] == pytest.approx(100.0 * 0.01, rel=1e-6)  # P action, kp = 100 V/m
    # the reference is clamped to the software limits
    cs[0, mo.CS_R] = 2.0
    mo.motion_cycle(2e-3, 1e-3, ai, di, ao, do, *args)
    assert cs[0, mo.CS_R] == mp[0, mo.MP_X_MAX]
    # an open wire: FAULT in the same cycle, valve neutral
    ai[0] = 0.0
    mo.motion_cycle(3e-3, 1e-3, ai, di, ao, do, *args)
    assert cs[0, mo.CS_MODE] == mo.MODE_FAULT and cs[0, mo.CS_FAULT] == mo.FAULT_SENSOR
    assert ao[0] == 0.0


def test_estop_latches_until_cleared() -> None:
    ai, di, ao, do, args = _cycle_setup()
    sp, cs, gs = args[1], args[2], args[6]
    ai[0] = _sig(0.5, sp[0])
    cs[0, mo.CS_MODE] = mo.MODE_HOLD
    mo.motion_cycle(0.0, 1e-3, ai, di, ao, do, *args)
    cs[0, mo.CS_R] = 0.6
    di[0] = 0.0  # e-stop pressed
    mo.motion_cycle(1e-3, 1e-3, ai, di, ao, do, *args)
    assert ao[0] == 0.0 and do[0] == 0.0 and gs[mo.GS_ESTOP] == 1.0
    di[0] = 1.0  # released: still latched
    mo.motion_cycle(2e-3, 1e-3, ai, di, ao, do, *args)
    assert ao[0] == 0.0 and do[0] == 0.0
    gs[mo.GS_ESTOP] = 0.0  # the supervisor's reset
    cs[0, mo.CS_R] = 0.6
    mo.motion_cycle(3e-3, 1e-3, ai, di, ao, do, *args)
    assert do[0] == 1.0 and ao[0] > 0.0


def test_a_spike_is_rejected_and_five_are_a_fault() -> None:
    ai, di, ao, do, args = _cycle_setup()
    sp, cs = args[1], args[2]
    cs[0, mo.CS_MODE] = mo.MODE_HOLD
    ai[0] = _sig(0.5, sp[0])
    t = 0.0
    mo.motion_cycle(t, 1e-3, ai, di, ao, do, *args)
    cs[0, mo.CS_R] = 0.5
    for k in range(4):
        t += 1e-3
        ai[0] = _sig(0.5 + (0.1 if k % 2 == 0 else 0.0), sp[0])  # 100 mm in 1 ms: impossible
        mo.motion_cycle(t, 1e-3, ai, di, ao, do, *args)
        assert cs[0, mo.CS_Y] == pytest.approx(0.5)  # the spike never reaches the controller
    assert cs[0, mo.CS_MODE] == mo.MODE_HOLD
    for _ in range(4):
        t += 1e-3
        ai[0] = _sig(0.65, sp[0])
        mo.motion_cycle(t, 1e-3, ai, di, ao, do, *args)
    assert cs[0, mo.CS_MODE] == mo.MODE_FAULT and cs[0, mo.CS_FAULT] == mo.FAULT_RATE


def test_manual_mode_integrates_the_lever_with_a_ramp() -> None:
    ai, di, ao, do, args = _cycle_setup()
    sp, cs = args[1], args[2]
    ai[0] = _sig(0.5, sp[0])
    mo.motion_cycle(0.0, 1e-3, ai, di, ao, do, *args)
    cs[0, mo.CS_MODE] = mo.MODE_MANUAL
    ai[1] = 1.0  # full lever: jog 0.1 m/s, a_max 1 m/s^2
    r0 = cs[0, mo.CS_R]
    for k in range(1, 301):
        mo.motion_cycle(k * 1e-3, 1e-3, ai, di, ao, do, *args)
    # 0.1 s ramp to 0.1 m/s (5 mm), then 0.2 s at 0.1 m/s (20 mm)
    assert cs[0, mo.CS_R] - r0 == pytest.approx(0.025, abs=2e-4)
    assert cs[0, mo.CS_V] == pytest.approx(0.1)


def test_hold_parks_the_valve_in_position() -> None:
    ai, di, ao, do, args = _cycle_setup()
    sp, cs = args[1], args[2]
    ai[0] = _sig(0.5, sp[0])
    mo.motion_cycle(0.0, 1e-3, ai, di, ao, do, *args)
    cs[0, mo.CS_MODE] = mo.MODE_HOLD
    cs[0, mo.CS_R] = 0.5 + 2e-4  # inside half the 1 mm tolerance
    for k in range(1, 150):
        mo.motion_cycle(k * 1e-3, 1e-3, ai, di, ao, do, *args)
    assert cs[0, mo.CS_PARK] == 1.0 and ao[0] == 0.0
    cs[0, mo.CS_R] = 0.5 + 2e-3  # disturbed beyond the tolerance: control resumes
    mo.motion_cycle(0.2, 1e-3, ai, di, ao, do, *args)
    assert cs[0, mo.CS_PARK] == 0.0 and ao[0] > 0.0


def test_a_kicked_rear_arm_at_a_far_reach_settles(make_rig) -> None:
    """The rear arm at a heavy, far-reaching pose, kicked (a 30 mrad swing move stopped after
    0.4 s), comes to rest within 10 s: the rear arm's gains are scheduled by the mass it moves
    (Drive.mass_ref). With the fixed gains the swing grew into a 1.6 Hz limit cycle of about
    45 mrad peak to peak (benchmarks/carrier_swing_study.py)."""
    rig = make_rig()
    q = np.array([-0.638, 0.211, 0.799, -0.215, -0.064, 0.599, 0.53])  # far right, feed low
    assert rig.pg.move_joints(q).accepted
    rig.rt.run(30.0)
    assert rig.pg.moves[-1].state == "done"
    qk = q.copy()
    qk[0] += 0.03
    assert rig.pg.move_joints(qk).accepted
    rig.rt.run(0.4)
    rig.pg.stop()
    rig.rt.run(10.0)
    sw = []
    for _ in range(50):  # the eleventh second after the stop
        rig.rt.run(0.02)
        sw.append(float(rig.sim.truth().q[0]))
    assert np.ptp(sw) < 1e-3


def test_the_gain_schedule_scales_the_feedback() -> None:
    """CS_GRED = 1 - g scales the controller's output by g (reference and compiled paths)."""
    out = []
    for fn in (mo.motion_cycle, mo.motion_cycle_ref):
        for red in (0.0, 0.6):
            ai, di, ao, do, args = _cycle_setup()
            sp, cs = args[1], args[2]
            ai[0] = _sig(0.5, sp[0])
            fn(0.0, 1e-3, ai, di, ao, do, *args)
            cs[0, mo.CS_MODE] = mo.MODE_HOLD
            cs[0, mo.CS_R] = 0.5 + 3e-3
            cs[0, mo.CS_GRED] = red
            fn(1e-3, 1e-3, ai, di, ao, do, *args)
            out.append(float(ao[0]))
    assert out[0] == pytest.approx(100.0 * 3e-3) and out[1] == pytest.approx(0.4 * out[0])
    assert out[2:] == pytest.approx(out[:2])


def test_the_rear_arm_gains_follow_the_moved_mass(cfg) -> None:
    """Drive.mass_ref: the supervision sets g = min(1, mass_ref / m_eff) at the measured pose
    for the scheduled actuators (the rear arm in the default rig) and leaves the others at 1."""
    from jumboctl.boom._loads import actuator_loads
    from jumboctl.rig import RigProgram

    pg = RigProgram(cfg)
    q = np.array([-0.638, 0.211, 0.799, -0.215, -0.064, 0.599, 0.53])  # far right, feed low
    pg.q_meas = q.copy()
    pg.travel_meas = 0.1
    pg._schedule_gains()
    m_eff = actuator_loads(pg.layout.boom, q, 0.1)[1]
    for i, a in enumerate(cfg.actuators[:7]):
        g = 1.0 - pg.cs[i, mo.CS_GRED]
        if a.drive.mass_ref is None:
            assert g == 1.0
        else:
            assert g == pytest.approx(min(1.0, a.drive.mass_ref / m_eff[i]))
            assert g < 0.5  # the heavy pose: m_eff above twice the reference
    assert cfg.actuators[0].drive.mass_ref is not None
