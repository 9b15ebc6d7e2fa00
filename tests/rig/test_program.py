"""The rig control program on the simulated rig: start-up, moves, safety reactions, alarms."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from jumboctl.boom import fk
from jumboctl.rig import MemoryReader
from jumboctl.rig import _motion as mo


def _collar_error_true(rig, mv) -> float:
    pose = fk(rig.pg.layout.boom, rig.sim.truth().q)
    return float(np.linalg.norm(pose.collar - mv.collar_target))


# ---- start-up and the supervisor state machine ---------------------------------------------


def test_no_motion_and_no_pump_without_an_explicit_reset(make_rig) -> None:
    rig = make_rig(start=False)
    rig.rt.tick()
    assert rig.pg.state == "safe_stop"
    ack = rig.pg.pump_start()
    assert not ack.accepted and "reset" in ack.reason
    rig.rt.run(1.0)
    assert rig.pg.pump.state == "off"
    assert np.all(rig.rt.outputs.ao[rig.pg.valve_idx] == 0.0)
    assert all(int(m) == mo.MODE_OFF for m in rig.pg.cs[:, mo.CS_MODE])
    assert rig.pg.reset().accepted
    assert rig.pg.pump_start().accepted
    assert rig.rt.run_until(lambda rt: rt.program.state == "active", 5.0)
    assert all(int(m) == mo.MODE_HOLD for m in rig.pg.cs[:, mo.CS_MODE])
    # the pump established its pressure within the start time limit
    assert rig.pg.readings.p_supply >= rig.pg.cfg.pump.control.p_ready


def test_moves_are_refused_unless_active_in_auto(make_rig, q_short) -> None:
    rig = make_rig(start=False)
    rig.rt.tick()
    ack = rig.pg.move_joints(q_short)
    assert not ack.accepted and "not active" in ack.reason
    rig.start()
    assert rig.pg.set_operation("manual").accepted
    ack = rig.pg.move_joints(q_short)
    assert not ack.accepted and "manual" in ack.reason
    assert rig.pg.set_operation("auto").accepted
    bad = q_short.copy()
    bad[0] = math.radians(80.0)  # beyond the swing limit of 45 deg
    ack = rig.pg.move_joints(bad)
    assert not ack.accepted and "boom_swing" in ack.reason
    assert not rig.pg.set_operation("fast").accepted
    assert not rig.pg.move_joints(q_short, mode="teleport").accepted
    assert rig.pg.move_joints(q_short).accepted


def test_enable_released_drops_to_ready_with_valves_neutral(make_rig, q_short) -> None:
    rig = make_rig(trace=2000)
    rig.pg.move_joints(q_short)
    rig.rt.run(1.0)
    t0 = rig.rt.t
    rig.sim.set_panel(enable=False)
    rig.rt.run(0.1)
    tr = rig.rt.trace[: rig.rt.k_trace]
    after = tr[tr[:, 0] >= t0]
    assert np.all(after[:, 1] == 0.0) and np.all(after[:, 2:] == 0.0)
    assert rig.pg.state == "ready" and rig.pg.moves[-1].state == "aborted"
    rig.sim.set_panel(enable=True)
    assert rig.rt.run_until(lambda rt: rt.program.state == "active", 1.0)


# ---- coordinated moves --------------------------------------------------------------------


@pytest.mark.parametrize("mode", ["sync", "sequenced"])
def test_coordinated_move_reaches_the_collar_tolerance(make_rig, q_short, mode) -> None:
    rig = make_rig()
    assert rig.pg.move_joints(q_short, mode=mode).accepted
    mv = rig.pg.move
    assert rig.rt.run_move()
    tol = rig.pg.cfg.motion.collar_tolerance
    assert mv.state == "done"
    assert mv.collar_error <= tol  # measured, through forward kinematics
    assert _collar_error_true(rig, mv) <= tol  # and the true boom
    assert mv.direction_error <= rig.pg.cfg.motion.direction_tolerance
    # the move took about what was planned (not the timeout)
    assert mv.t_end - mv.t_start < 1.5 * mv.planned + 1.0


def test_sync_move_profiles_end_together(make_rig, q_short) -> None:
    rig = make_rig()
    rig.pg.move_joints(q_short, mode="sync")
    t_end = {}
    while rig.pg.move is not None:
        rig.rt.tick()
        for i, n in enumerate(rig.pg.names):
            if n not in t_end and rig.pg.cs[i, mo.CS_PROF_ON] == 0.0:
                t_end[n] = rig.rt.t
    moved = [n for n in rig.pg.names if n != "drill_travel"]
    ends = [t_end[n] for n in moved]
    assert max(ends) - min(ends) <= 2 * rig.pg.ts  # all profiles end in the same tick or two


def _progress(profs, x0, t) -> np.ndarray:
    """Each actuator's progress (x - x0) / d along its move at times t: rows per actuator."""
    return np.array([(p.sample(t)[0] - x0[i]) / p.distance for i, p in profs.items()])


def test_straight_sync_profiles_keep_one_progress_and_the_time_scaled_do_not(cfg, q_short):
    from jumboctl.boom import joints_to_actuators
    from jumboctl.rig import RigProgram

    straight = cfg.model_copy(
        update={"motion": cfg.motion.model_copy(update={"sync_path": "straight"})}
    )
    lay = RigProgram(cfg).layout
    nb = lay.n_boom
    s0, ratio = lay.s0[:nb], lay.ratio[:nb]
    x0 = (joints_to_actuators(lay.boom, np.asarray(cfg.motion.q_park)) - s0) / ratio
    x1 = (joints_to_actuators(lay.boom, q_short) - s0) / ratio
    idx = list(range(nb))
    t_ts, p_ts, _q = RigProgram(cfg)._phase_profiles(idx, x0, x1)
    t_st, p_st, q_st = RigProgram(straight)._phase_profiles(idx, x0, x1)
    assert len(p_st) == len(p_ts) == nb
    t = np.linspace(0.0, t_st, 400)
    g = _progress(p_st, x0, t)
    assert np.ptp(g, axis=0).max() < 1e-9  # one progress s(t) for all: a straight line
    assert np.allclose(g[:, -1], 1.0) and np.allclose(g[:, 0], 0.0)
    # each actuator within its own speed limit, the planned flow within the budget
    for i, p in p_st.items():
        assert p.peak_speed <= cfg.actuators[i].drive.v_max * (1 + 1e-12)
    budget = RigProgram(straight).q_budget
    assert q_st <= budget * (1 + 1e-12)
    # the time-scaled profiles end together but keep their own shapes: not straight
    assert max(abs(p.duration - t_ts) for p in p_ts.values()) < 1e-9
    assert np.ptp(_progress(p_ts, x0, np.linspace(0.0, t_ts, 400)), axis=0).max() > 0.02
    # no actuator runs faster than its own profile allows
    pg = RigProgram(straight)
    own = max(pg._profile(i, float(x1[i] - x0[i]), 1.0).duration for i in idx)
    assert t_st >= own - 1e-9


def test_a_straight_sync_move_runs_on_its_line_and_arrives(cfg, q_short) -> None:
    from .conftest import Rig

    straight = cfg.model_copy(
        update={"motion": cfg.motion.model_copy(update={"sync_path": "straight"})}
    )
    rig = Rig(straight).start()
    nb = rig.pg.layout.n_boom
    assert rig.pg.move_joints(q_short, mode="sync").accepted
    mv = rig.pg.move
    r0 = rig.pg.cs[:nb, mo.CS_R].copy()
    d = rig.pg.cs[:nb, mo.CS_TARGET] - r0
    off = 0.0
    while rig.pg.move is not None:
        rig.rt.tick()
        r = rig.pg.cs[:nb, mo.CS_R] - r0
        s = float(r @ d / (d @ d))
        off = max(off, float(np.abs(r - s * d).max()))
    assert off < 1e-6  # the fast task's reference stays on the line in actuator space
    assert mv.state == "done" and _collar_error_true(rig, mv) <= cfg.motion.collar_tolerance


def test_a_move_from_idle_waits_for_the_pump_and_keeps_the_supply(make_rig, cfg) -> None:
    """Extension and feed out by about 1 m from an idling pump (15 Hz): the profiles start once
    the inverter's ramp can deliver the planned flow, and the supply holds (without the wait
    and the pump's floor it sagged to 7 MPa and the extension faulted on its following error)."""
    from jumboctl.control.profile import PR_T0

    rig = make_rig()
    rig.rt.run(3.0)
    pg = rig.pg
    assert pg.readings.frequency < 20.0  # idling (f_min 15 Hz)
    q = np.array(cfg.motion.q_park)
    q[2], q[6] = 1.2, 1.0
    assert pg.move_joints(q, mode="sync").accepted
    on = [i for i in range(pg.layout.n) if pg.cs[i, mo.CS_PROF_ON]]
    delay = {round(float(pg.pr[i, PR_T0] - pg.t), 9) for i in on}
    assert len(delay) == 1 and 0.2 < delay.pop() < 1.5  # one wait for all, the ramp's
    p_min = math.inf
    while pg.move is not None:
        rig.rt.tick()
        p_min = min(p_min, pg.readings.p_supply)
    assert pg.moves[-1].state == "done"
    assert p_min > 0.9 * cfg.pump.control.p_set


def test_sequenced_move_retracts_the_feed_before_the_boom_moves(make_rig, q_short) -> None:
    rig = make_rig()
    i_feed = rig.pg.names.index("feed_extension")
    i_lift = rig.pg.names.index("rear_left")
    rig.pg.move_joints(q_short, mode="sequenced")
    x_feed0 = rig.sim.js[i_feed, 3]
    x_lift0 = rig.sim.js[i_lift, 3]
    feed_min = x_feed0
    while rig.pg.move is not None and rig.pg.move.phase == 0:
        rig.rt.tick()
        feed_min = min(feed_min, rig.sim.js[i_feed, 3])
        assert abs(rig.sim.js[i_lift, 3] - x_lift0) < 2e-3  # the boom waits
    assert feed_min < x_feed0 - 0.05  # the feed went in first
    assert rig.rt.run_move()


def test_move_to_hole_goes_through_ik(make_rig) -> None:
    rig = make_rig()
    collar = np.array([7.2, 0.6, 1.2])
    ack = rig.pg.move_to_hole(collar, [1.0, 0.0, 0.0], mode="sync")
    assert ack.accepted, ack.reason
    assert rig.rt.run_move()
    pose = fk(rig.pg.layout.boom, rig.sim.truth().q)
    assert np.linalg.norm(pose.collar - collar) <= rig.pg.cfg.motion.collar_tolerance
    unreachable = rig.pg.move_to_hole([40.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    assert not unreachable.accepted and unreachable.reason


def test_flow_sharing_stretches_a_move_to_the_pump(make_rig, cfg, q_short) -> None:
    from jumboctl.rig import RigProgram

    narrow = cfg.model_copy(update={"motion": cfg.motion.model_copy(update={"flow_share": 0.2})})
    rig = make_rig()
    p_narrow = RigProgram(narrow)
    p_narrow.cs[:] = rig.pg.cs
    x0 = rig.pg.cs[:, mo.CS_R].copy()
    x1 = x0.copy()
    x1[:3] += 0.2
    idx = [0, 1, 2]
    t_wide = rig.pg._durations(idx, x0, x1)
    t_narrow = p_narrow._durations(idx, x0, x1)
    # the pump's 80 % vs 20 % share: the narrow budget stretches the move by the flow ratio
    assert t_narrow == pytest.approx(t_wide * 4.0, rel=0.02) or t_narrow > 3.5 * t_wide


def test_stop_command_holds_every_joint(make_rig, q_short) -> None:
    rig = make_rig()
    rig.pg.move_joints(q_short)
    rig.rt.run(1.5)
    assert rig.pg.stop().accepted
    rig.rt.tick()
    assert rig.pg.move is None and rig.pg.moves[-1].state == "aborted"
    x = rig.sim.js[:, 3].copy()
    rig.rt.run(1.0)
    assert np.max(np.abs(rig.sim.js[:, 3] - x)) < 5e-3  # held (stopping distance only)
    assert all(int(m) == mo.MODE_HOLD for m in rig.pg.cs[:, mo.CS_MODE])


# ---- manual jog ---------------------------------------------------------------------------


def test_manual_jog_moves_at_the_lever_rate_and_holds_on_release(make_rig) -> None:
    rig = make_rig()
    i = rig.pg.names.index("extension")
    assert rig.pg.set_operation("manual").accepted
    rig.rt.tick()
    assert rig.mode("extension") == "manual"
    x0 = rig.sim.js[i, 3]
    rig.sim.set_panel(lever={"extension": 0.5})
    rig.rt.run(2.0)
    jog = rig.pg.cfg.actuators[i].drive.jog_speed
    v = (rig.sim.js[i, 3] - x0) / 2.0
    assert 0.5 * jog * 0.7 < v < 0.5 * jog * 1.1  # ramped start costs a little
    rig.sim.set_panel(lever={"extension": 0.0})
    rig.rt.run(0.5)
    x1 = rig.sim.js[i, 3]
    rig.rt.run(1.0)
    assert abs(rig.sim.js[i, 3] - x1) < 1e-3


def test_remote_jog_is_a_dead_man_and_gives_way_to_the_cab_lever(make_rig) -> None:
    rig = make_rig()
    pg = rig.pg
    i = pg.names.index("swing")
    assert not pg.jog("swing", 0.5).accepted  # auto operation: refused
    assert "manual" in pg.jog("swing", 0.5).reason
    assert pg.set_operation("manual").accepted
    rig.rt.tick()
    for bad in (("nose", 0.5, 0.5), ("swing", 1.5, 0.5), ("swing", math.nan, 0.5),
                ("swing", 0.5, 0.0), ("swing", 0.5, 100.0)):  # fmt: skip
        assert not pg.jog(*bad).accepted, bad
    x0 = rig.sim.js[i, 3]
    assert pg.jog("swing", 1.0, hold=0.5).accepted
    rig.rt.run(0.3)
    assert pg.jog("swing", 1.0, hold=0.5).accepted  # a refresh within the hold keeps it
    rig.rt.run(0.3)
    assert pg.jogging() == {"swing": 1.0}
    assert rig.sim.js[i, 3] > x0 + 0.01
    rig.rt.run(0.3)  # no refresh for 0.5 s of rig time: the program stops the jog
    assert pg.jogging() == {}
    rig.rt.run(1.0)
    x1 = rig.sim.js[i, 3]
    rig.rt.run(0.5)
    assert abs(rig.sim.js[i, 3] - x1) < 1e-3  # holds where it stopped
    # the cab lever, when moved, has priority over the remote jog
    assert pg.jog("swing", 1.0, hold=2.0).accepted
    rig.sim.set_panel(lever={"swing": -1.0})
    x2 = rig.sim.js[i, 3]
    rig.rt.run(1.0)
    assert rig.sim.js[i, 3] < x2 - 0.01
    rig.sim.set_panel(lever={"swing": 0.0})
    # leaving manual operation ends a remote jog
    assert pg.jog("swing", 1.0, hold=2.0).accepted
    assert pg.set_operation("auto").accepted
    assert pg.jogging() == {} and rig.mode("swing") == "hold"


def test_switch_manual_to_auto_is_bumpless(make_rig) -> None:
    rig = make_rig()
    rig.pg.set_operation("manual")
    rig.rt.tick()
    rig.sim.set_panel(lever={"extension": 0.8})
    rig.rt.run(1.0)
    rig.sim.set_panel(lever={"extension": 0.0})
    rig.rt.run(0.3)
    i = rig.pg.names.index("extension")
    r_before = rig.pg.cs[i, mo.CS_R]
    rig.pg.set_operation("auto")
    assert rig.mode("extension") == "hold"
    assert rig.pg.cs[i, mo.CS_R] == r_before  # the reference did not jump
    x = rig.sim.js[i, 3]
    rig.rt.run(0.5)
    assert abs(rig.sim.js[i, 3] - x) < 2e-3


# ---- safety --------------------------------------------------------------------------------


def test_estop_neutralises_every_valve_within_one_fast_period(
    make_rig, q_short, tmp_path: Path
) -> None:
    rig = make_rig(trace=20000, db=tmp_path / "m.db")
    rig.pg.move_joints(q_short)
    rig.rt.run(2.0)
    u_before = rig.rt.outputs.ao[rig.pg.valve_idx].copy()
    assert np.max(np.abs(u_before)) > 0.5  # valves were open
    t_e = rig.rt.t
    rig.sim.set_panel(estop_ok=False)
    rig.rt.run(0.2)
    tr = rig.rt.trace[: rig.rt.k_trace]
    first = tr[tr[:, 0] >= t_e][0]
    assert first[0] - t_e <= rig.pg.dt + 1e-12
    assert first[1] == 0.0 and np.all(first[2:] == 0.0)  # valve enable off, all commands 0 V
    assert rig.pg.state == "safe_stop"
    assert rig.pg.pump.unload and not rig.pg.pump.run
    assert ("ESTOP", "rig") in rig.alarm_codes()
    assert rig.pg.moves[-1].state == "aborted"
    # no restart while pressed, nor without a reset once released
    assert not rig.pg.reset().accepted
    rig.sim.set_panel(estop_ok=True)
    rig.rt.run(0.5)
    assert rig.pg.state == "safe_stop"
    assert rig.pg.reset().accepted
    rig.memory.commit()
    with MemoryReader(tmp_path / "m.db") as rd:
        safety = rd.query("events", kind="safety")
        assert any("e-stop" in e["text"] for e in safety)
        assert any(a["code"] == "ESTOP" for a in rd.query("alarms"))
        assert any(m["new"] == "safe_stop" for m in rd.query("modes"))
        assert any(m["phase"] == "aborted" for m in rd.query("moves"))


def test_watchdog_stops_everything_when_supervision_stalls(make_rig, q_short) -> None:
    rig = make_rig(trace=5000)
    rig.pg.move_joints(q_short)
    rig.rt.run(1.0)
    t_last = rig.rt.t - rig.pg.ts  # the last supervision tick ran at the start of that period
    rig.rt.stall(0.3)
    tr = rig.rt.trace[: rig.rt.k_trace]
    deadline = t_last + rig.pg.cfg.timing.watchdog_factor * rig.pg.ts
    late = tr[tr[:, 0] > deadline + 1e-9]
    early = tr[(tr[:, 0] > t_last + rig.pg.ts) & (tr[:, 0] < deadline - 1e-9)]
    assert np.all(early[:, 1] == 1.0)  # running normally until the deadline
    assert np.all(late[:, 1] == 0.0) and np.all(late[:, 2:] == 0.0)
    rig.rt.tick()
    assert rig.pg.state == "safe_stop" and "watchdog" in rig.pg.state_reason
    assert ("WATCHDOG", "rig") in rig.alarm_codes()
    # the alarm carries the measured lateness: the last stalled cycle ran 0.3 s - dt after
    # the tick that never came was due
    wd = next(a for a in rig.pg.alarms.alarms() if a.code == "WATCHDOG")
    due = t_last + rig.pg.ts
    assert wd.value == pytest.approx(tr[-1, 0] - due, abs=1e-9)
    assert wd.value == pytest.approx(0.3 - rig.pg.dt, abs=1e-9)
    assert f"{wd.value:.4g} s late" in wd.text
    assert rig.pg.reset().accepted and rig.pg.gs[mo.GS_LATE] == 0.0


@pytest.mark.parametrize(
    ("joint", "kind", "limit_s", "fault"),
    [
        ("extension", "open_wire", 0.001, "sensor"),  # NE 43 band: the same fast cycle
        ("rear_left", "open_wire", 0.001, "sensor"),
        ("rotation_motor", "open_wire", 0.001, "sensor"),  # an encoder's line break (NaN)
        ("extension", "spikes", 0.5, "rate"),  # 5 rejections in about a second
        # a stuck reading: the valve opens without measured motion (stuck check, 1 s windows)
        # or the reference runs away from the frozen reading (following error), whichever first
        ("extension", "stuck", 2.0, "stuck|following_error"),
        ("rear_left", "drift", 2.0, "disagreement"),  # encoder cross-check on q1, q2
    ],
)
def test_injected_sensor_fault_stops_that_joint(
    make_rig, q_short, joint, kind, limit_s, fault
) -> None:
    rig = make_rig(trace=30000)
    rig.pg.move_joints(q_short)
    rig.rt.run(0.5)
    t_f = rig.rt.t + 0.5
    rig.sim.inject_fault(joint, kind, t_f)
    i = rig.pg.names.index(joint)
    t_fault = None
    while rig.rt.t < t_f + 4.0 and t_fault is None:
        rig.rt.tick()
        if rig.pg.cs[i, mo.CS_MODE] == mo.MODE_FAULT:
            tr = rig.rt.trace[: rig.rt.k_trace]
            zero = tr[(tr[:, 0] >= t_f) & (tr[:, 2 + i] == 0.0)]
            t_fault = zero[0, 0]
    assert t_fault is not None, "no safe reaction"
    assert t_fault - t_f <= limit_s + 1e-9
    rig.rt.tick()  # the supervision task sees the fault at its next tick
    assert mo.FAULT_NAMES[int(rig.pg.cs[i, mo.CS_FAULT])] in fault.split("|")
    assert rig.pg.moves[-1].state == "aborted"
    rig.rt.run(0.2)
    code = "FOLLOWING_ERROR" if rig.pg.cs[i, mo.CS_FAULT] == mo.FAULT_FOLLOWING else "SENSOR_FAULT"
    assert (code, joint) in rig.alarm_codes()
    # the joints that are not guarded by the faulty sensor hold where they are
    others = [n for n in rig.pg.names if n not in (joint, "rear_left", "rear_right")]
    assert all(rig.mode(n) == "hold" for n in others)
    assert rig.pg.state == "active"  # a joint fault does not stop the rig
    # a faulted joint needs a reset; then it can move again
    assert not rig.pg.move_joints(q_short).accepted
    rig.sim.inject_fault(joint, "none", 0.0)
    rig.rt.tick()  # the sensor is healthy again in the input image
    rig.pg.reset()
    rig.rt.run(0.2)
    assert rig.mode(joint) == "hold"


@pytest.mark.parametrize(
    ("factor", "fault", "alarm"),
    [
        (0.15, "following_error", "FOLLOWING_ERROR"),  # the joint moves, too slowly: it lags
        # hardly any motion for an open valve: valve failure (no motion, or the lag first)
        (0.03, "stuck|following_error", "SENSOR_FAULT|FOLLOWING_ERROR"),
    ],
)
def test_partly_blocked_valve_stops_the_joint(make_rig, q_short, factor, fault, alarm) -> None:
    rig = make_rig()
    rig.sim.inject_valve_fault("extension", factor)
    rig.pg.move_joints(q_short)
    i = rig.pg.names.index("extension")
    assert rig.rt.run_until(lambda rt: rt.program.cs[i, mo.CS_MODE] == mo.MODE_FAULT, 10.0)
    got = mo.FAULT_NAMES[int(rig.pg.cs[i, mo.CS_FAULT])]
    assert got in fault.split("|")
    rig.rt.run(0.2)  # the alarm's on-delay
    alarm = "FOLLOWING_ERROR" if got == "following_error" else "SENSOR_FAULT"
    assert (alarm, "extension") in rig.alarm_codes()
    assert "extension" in rig.pg.moves[-1].reason


# ---- pump station ----------------------------------------------------------------------------


def test_pump_start_refused_on_low_oil_level(make_rig) -> None:
    rig = make_rig(start=False)
    rig.sim.set_oil(level=0.1)
    rig.rt.tick()
    rig.pg.reset()
    rig.pg.pump_start()
    rig.rt.run(3.0)  # OIL_LEVEL_LOW has a 2 s on-delay against sloshing
    assert rig.pg.pump.state == "fault" and "oil level" in rig.pg.pump.reason
    codes = {c for c, _s in rig.alarm_codes()}
    assert {"PUMP_START_FAILED", "OIL_LEVEL_LOW"} <= codes
    assert rig.pg.state == "ready"


def test_pump_start_fails_when_pressure_is_not_established(make_rig) -> None:
    rig = make_rig(start=False)
    rig.sim.inject_leak(5e-9)  # a burst hose: 100 L/min at 0.3 MPa
    rig.rt.tick()
    rig.pg.reset()
    rig.pg.pump_start()
    limit = rig.pg.cfg.pump.control.start_time_limit
    rig.rt.run(limit + 0.5)
    assert rig.pg.pump.state == "fault" and "not established" in rig.pg.pump.reason
    assert ("PUMP_START_FAILED", "pump") in rig.alarm_codes()
    assert rig.rt.outputs.do[rig.pg._do["pump.run"]] == 0.0


def test_pressure_high_and_low_alarms(make_rig) -> None:
    rig = make_rig()
    rig.sim.set_relief(30e6, 31e6)  # a relief valve set far too high
    rig.rt.run(3.0)
    assert ("PUMP_PRESSURE_HIGH", "pump") in rig.alarm_codes()
    rig2 = make_rig()
    rig2.sim.inject_leak(2e-8)  # the pump cannot hold pressure
    rig2.rt.run(3.0)
    assert ("PUMP_PRESSURE_LOW", "pump") in rig2.alarm_codes()


def test_oil_overtemperature_warns_then_trips(make_rig) -> None:
    rig = make_rig()
    rig.sim.set_oil(t_oil=273.15 + 75.0)
    rig.rt.run(20.0)  # the PT100's 3 s thermowell lag, then the warning's 5 s on-delay
    assert ("OIL_TEMP_HIGH", "pump") in rig.alarm_codes()
    assert rig.pg.state == "active"
    rig.sim.set_oil(t_oil=273.15 + 85.0)
    rig.rt.run(10.0)
    assert rig.pg.state == "safe_stop" and "temperature" in rig.pg.state_reason
    assert ("OIL_TEMP_TRIP", "pump") in rig.alarm_codes()


def test_supply_sags_when_several_joints_move_and_the_pump_responds(make_rig) -> None:
    def jog(levers: dict[str, float]) -> tuple[float, float]:
        rig = make_rig()
        rig.pg.set_operation("manual")
        rig.rt.run(1.0)
        f0 = rig.pg.pump.f_cmd
        rig.sim.set_panel(lever=levers)
        t0 = rig.rt.t
        rig.rt.run(2.0)
        rec = rig.rt.recorder.arrays()
        m = rec["t"] > t0
        assert rec["f_set"][m].max() > f0 + 5.0  # the inverter speeds up
        return float(rec["p_block"][m].min()), float(rec["f_set"][m].max())

    p_one, _f_one = jog({"extension": 1.0})
    p_all, f_all = jog(
        {"rear_left": 1.0, "rear_right": 1.0, "extension": 1.0, "tilt": -1.0, "swing": -1.0,
         "feed_extension": 1.0}
    )  # fmt: skip
    assert p_all < p_one - 2e6  # several joints draw more than the pump gives
    assert f_all == pytest.approx(50.0, abs=0.5)  # the pump at its maximum speed


# ---- status ---------------------------------------------------------------------------------


def test_status_is_json_and_names_every_joint(make_rig) -> None:
    from jumboctl._json import dump_json

    rig = make_rig()
    st = rig.pg.status()
    assert [j["name"] for j in st["joints"]] == list(rig.pg.names)
    assert st["state"] == "active" and st["pump"]["state"] == "running"
    dump_json(st)  # strict JSON


def test_an_injected_fault_is_cleared_and_the_joint_returns_after_a_reset(make_rig, q_short):
    rig = make_rig()
    i = rig.pg.names.index("extension")
    rig.pg.move_joints(q_short)
    rig.rt.run(0.3)
    rig.sim.inject_fault("extension", "open_wire", rig.rt.t)
    rig.rt.run(0.1)
    assert rig.mode("extension") == "fault" and rig.pg.moves[-1].state == "aborted"
    # a reset while the wire is still open leaves the joint in fault and says so
    ack = rig.pg.reset()
    assert ack.accepted and "extension" in ack.reason and "implausible" in ack.reason
    rig.rt.run(0.1)
    assert rig.mode("extension") == "fault"
    assert ("SENSOR_FAULT", "extension") in rig.alarm_codes()
    assert not rig.pg.move_joints(q_short).accepted
    # repaired: the simulator's sensor is the configured one again
    assert rig.sim.clear_faults("extension") == ["pos.extension"]
    assert rig.sim.clear_faults("extension") == []  # nothing left to repair
    rig.rt.tick()  # the healthy signal in the input image
    assert rig.mode("extension") == "fault"  # no restart without a reset
    ack = rig.pg.reset()
    assert ack.accepted and ack.reason == ""
    rig.rt.tick()
    assert rig.mode("extension") == "hold" and rig.pg.cs[i, mo.CS_FAULT] == 0.0
    rig.pg.acknowledge()
    rig.rt.tick()
    assert ("SENSOR_FAULT", "extension") not in rig.alarm_codes()
    assert rig.pg.move_joints(q_short).accepted
    assert rig.rt.run_move()
    assert rig.pg.moves[-1].state == "done"


def test_clear_faults_of_every_channel(make_rig, q_short) -> None:
    from jumboctl.errors import ParameterError

    rig = make_rig()
    sim = rig.sim
    jp0 = sim.jp.copy()
    sp0 = sim.sp.copy()
    sim.inject_fault("tilt", "stuck", 0.0)
    sim.inject_fault("enc.boom_lift", "drift", 0.0)
    sim.inject_valve_fault("swing", 0.2)
    sim.inject_leak(1e-9)
    sim.inject_pump_fault(True)
    with pytest.raises(ParameterError, match=r"fault\.joint"):
        sim.clear_faults("nose")
    assert sorted(sim.clear_faults()) == sorted(
        ["pos.tilt", "enc.boom_lift", "valve.swing", "leak", "pump.fault"]
    )
    assert np.array_equal(sim.jp, jp0) and np.array_equal(sim.sp, sp0)
    assert sim.clear_faults() == []


def _scan_args(pg, ai, di):
    return [
        ai, di, pg.cs.copy(), pg.layout.n_boom, pg.layout.s0, pg.layout.ratio, pg.layout.cyl,
        pg._q_guess.copy(), pg.q_meas.copy(), pg._have_all, pg._i_travel, pg._enc_i, pg._enc_f,
        pg._disagree_t.copy(), pg.ts, pg._sig_i, pg._sig_f, pg.pump._q_nom, pg.pump._u_full,
        np.zeros_like(pg._scan),
    ]  # fmt: skip


def test_compiled_supervision_scan_equals_the_reference(make_rig, q_short) -> None:
    """supervision_scan and joint_status (compiled) against their Python references on the
    states of a move with an encoder drifting, a wire breaking and an e-stop: equal bit for bit;
    the scan's demand is the pump controller's."""
    from jumboctl.rig import _program as prog

    rig = make_rig()
    pg, sim = rig.pg, rig.sim
    pg.move_joints(q_short)
    sim.inject_fault("rear_left", "drift", rig.rt.t + 0.3, drift_rate=0.2)
    sim.inject_fault("tilt", "open_wire", rig.rt.t + 0.8)
    seen = {"disagree": False, "fault": False, "estop": False, "q_ok": False}
    seen |= {"work": False, "no work": False}
    for k in range(150):
        if k == 120:
            sim.set_panel(estop_ok=False)
        rig.rt.tick()
        ai, di = rig.rt.inputs.ai.copy(), rig.rt.inputs.di.copy()
        a, b = _scan_args(pg, ai, di), _scan_args(pg, ai, di)
        ra = prog.supervision_scan(*a)
        rb = prog.supervision_scan_ref(*b)
        assert ra == rb
        for x, y in zip(a, b, strict=True):
            if isinstance(x, np.ndarray):
                assert np.array_equal(x, y, equal_nan=True)
        out = a[-1]
        assert out[prog.SC_DEMAND] == pg.pump.demand(pg.cs[:, mo.CS_U])
        ja, jb = np.zeros((pg.layout.n, 6)), np.zeros((pg.layout.n, 6))
        last, prev = pg._jcond.copy(), pg._modes_prev.copy()
        wa = prog.joint_status(pg.cs, ja, last, prev)
        assert wa == prog.joint_status_ref(pg.cs, jb, last, prev)
        assert np.array_equal(ja, jb)
        # work: exactly when a condition is set or changed, or a mode changed, since the last tick
        code, mode = ja[:, 2], ja[:, 0]
        assert wa == bool(np.any(code != 0) or np.any(code != last) or np.any(mode != prev))
        seen["work"] |= wa
        seen["no work"] |= not wa
        seen["disagree"] |= bool(out[prog.SC_ENC + 1])
        seen["fault"] |= bool(np.any(ja[:, 2].astype(int) & prog.JC_SENSOR))
        seen["estop"] |= bool(out[prog.SC_ESTOP])
        seen["q_ok"] |= bool(out[prog.SC_Q_OK])
    assert all(seen.values()), seen


def test_a_rig_without_encoders_starts_and_moves(cfg, q_short) -> None:
    """The supervision scan with no redundant encoder (an empty cross-check table)."""
    from jumboctl.rig import RigProgram, Runtime, SimulatedRig

    c = cfg.model_copy(update={"encoders": []})
    pg = RigProgram(c)
    rt = Runtime(pg, SimulatedRig(c))
    assert rt.start_up()
    assert pg.move_joints(q_short).accepted
    assert rt.run_move()


def test_fine_positioning_tightens_the_joints_until_the_collar_is_in(cfg) -> None:
    """A move whose joints are all in their tolerances while its collar is not (a 3 mm collar
    tolerance here) holds the joints to FINE_TOL of their tolerances, and gives them back when
    it ends."""
    from jumboctl.rig import AlarmManager, RigProgram, Runtime, SimulatedRig
    from jumboctl.rig._program import FINE_TOL

    tight = cfg.model_copy(update={"motion": cfg.motion.model_copy(
        update={"collar_tolerance": 0.003})})  # fmt: skip
    sim = SimulatedRig(tight, seed=0)
    pg = RigProgram(tight, alarms=AlarmManager())
    rt = Runtime(pg, sim)
    assert rt.start_up()
    tol0 = pg.mp[:, mo.MP_TOL].copy()
    q = pg.q_meas.copy()
    q[:3] += [0.05, 0.05, 0.1]
    assert pg.move_joints(q).accepted
    mv = pg.move
    fine_seen = False
    while pg.move is not None and rt.t < 60.0:
        rt.run(0.1)
        if mv.fine and pg.move is not None:
            fine_seen = True
            assert np.all(pg.mp[:7, mo.MP_TOL] <= FINE_TOL * tol0[:7] + 1e-15)
    assert fine_seen and mv.state in ("done", "aborted")
    np.testing.assert_array_equal(pg.mp[:, mo.MP_TOL], tol0)
