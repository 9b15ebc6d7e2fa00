"""The N-boom rig: one boom == today's rig, a shared pump station, collision avoidance (a
planted conflict ends with both booms stopped short), collision-free replanned moves."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from jumboctl.boom import RigPose
from jumboctl.hydraulics import PS_QP, PS_QR
from jumboctl.plan import TunnelProfile
from jumboctl.rig import MemoryReader, RigProgram, Runtime, SimulatedRig, StatusMemory, load_carrier
from jumboctl.rig import _motion as mo
from jumboctl.rig._carrier_rig import CarrierRig
from jumboctl.rig._simrig import E_Q_VALVES


def test_one_boom_carrier_is_todays_rig() -> None:
    """A carrier of one boom steps exactly as Runtime(RigProgram, SimulatedRig) does."""
    c, _ = load_carrier("one_boom")
    cfg = c.rig_config(0)
    q = np.array(cfg.motion.q_park)
    q[0], q[1] = 0.2, 0.15
    # one after the other: the sensors' noise stream is seeded by each SimulatedRig
    cr = CarrierRig(c, seed=3)
    assert cr.start_up()
    assert cr.move_joints(0, q).accepted
    for _ in range(60):
        cr.step()
    sim = SimulatedRig(cfg, seed=3)
    rt = Runtime(RigProgram(cfg), sim, record=False)
    assert rt.start_up()
    assert rt.program.move_joints(q).accepted
    for _ in range(60):
        rt.tick()
    assert cr.t == pytest.approx(rt.t)
    assert np.array_equal(cr.rigs[0].js, sim.js)
    assert np.array_equal(cr.programs[0].cs, rt.program.cs)
    assert cr.programs[0].gs[mo.GS_OVR] == 0.0


def test_shared_station_sums_the_booms_flows() -> None:
    """Two booms on one power pack: one pressure node; the pump's flow serves both booms'
    valves (mass balance of the node), each boom plans its moves into half the station's flow
    budget (this move is flow-limited: twice the time of a boom with a station of its own),
    and both moves finish."""
    c, _ = load_carrier("two_boom_shared")
    cr = CarrierRig(c)
    assert cr.rigs[0].ps is cr.rigs[1].ps
    assert cr.start_up()
    q = np.array(c.rig_config(0).motion.q_park)
    q[2], q[1] = 0.45, 0.06
    assert all(cr.move_joints(i, q).accepted for i in range(2))
    pg = cr.programs[0]
    own = load_carrier("two_boom")[0].rig_config(0).motion.flow_share
    assert pg.cfg.motion.flow_share == pytest.approx(own / 2)
    x_from = pg.cs[:, mo.CS_R].copy()
    idx = list(range(pg.layout.n))
    t_shared = pg._durations(idx, x_from, pg.move.x_target)
    pg.q_budget *= 2.0  # the budget of a boom with a station of its own
    t_own = pg._durations(idx, x_from, pg.move.x_target)
    pg.q_budget /= 2.0
    assert t_shared == pytest.approx(2.0 * t_own, rel=0.02)
    flows = []
    for _ in range(120):
        cr.step()
        a, b = cr.rigs
        flows.append((a.ps[PS_QP] - a.ps[PS_QR], a.env[E_Q_VALVES], b.env[E_Q_VALVES]))
    f = np.array(flows)
    both = (f[:, 1] > 1e-4) & (f[:, 2] > 1e-4)
    assert both.sum() > 20  # both booms drew from the station at once
    # the pump's net delivery equals the two booms' draw (the residual is the node's storage
    # C dp/dt in pressure transients); one boom's draw alone would be half of it
    err = np.abs(f[both, 0] - f[both, 1] - f[both, 2]) / (f[both, 1] + f[both, 2])
    assert np.median(err) < 0.03 and err.max() < 0.2
    p = cr.programs
    assert abs(p[0].readings.p_supply - p[1].readings.p_supply) < 0.2e6
    assert cr.run_until(lambda r: r.idle(), 12.0)
    assert [pg.moves[-1].state for pg in p] == ["done", "done"]


@pytest.fixture
def conflict(tmp_path: Path) -> Iterator[tuple[CarrierRig, float, list[Path]]]:
    """Two booms sent through each other (the commands go straight to the programs, past the
    path check): run until both are held, recording the true minimum distance."""
    c, _ = load_carrier("two_boom")
    dbs = [tmp_path / "left.sqlite", tmp_path / "right.sqlite"]
    mems = [StatusMemory(p, rig=p.stem, snapshot_period=1.0) for p in dbs]
    cr = CarrierRig(c, memories=mems, wait_limit=0.5)
    assert cr.start_up()
    qa = cr.programs[0].q_meas.copy()
    qb = cr.programs[1].q_meas.copy()
    qa[0], qb[0] = -0.6, 0.6  # left boom swings right, right boom swings left
    assert cr.programs[0].move_joints(qa).accepted
    assert cr.programs[1].move_joints(qb).accepted
    d_min = np.inf
    for _ in range(300):
        cr.step()
        d_min = min(d_min, cr.true_proximity().boom_boom_m)
        if all(pg.move is None for pg in cr.programs):
            break
    for m in mems:
        m.commit()
    yield cr, d_min, dbs
    for m in mems:
        m.close()


def test_conflict_ends_with_both_booms_stopped_short(
    conflict: tuple[CarrierRig, float, list[Path]],
) -> None:
    """Both booms end held short of each other (never closer than the stop distance), with
    the alarm and the memory record; from there each may move away at once, at full speed."""
    cr, d_min, dbs = conflict
    stop = cr.carrier.proximity.stop_distance_m
    assert d_min >= stop  # never closer than the stop distance (true poses)
    assert cr.min_seen["boom_boom_m"] >= stop
    assert d_min < stop + 0.15  # and it did get close: stopped short, not far away
    for i, pg in enumerate(cr.programs):
        assert pg.moves[-1].state == "aborted" and "proximity" in pg.moves[-1].reason
        assert pg.gs[mo.GS_OVR] == 1.0  # held at zero speed
        assert abs(pg.q_meas[0]) < 0.3  # far from its target of +-0.6 rad
        assert pg.alarms.any_active("BOOM_PROXIMITY")
        with MemoryReader(dbs[i]) as rd:
            ev = rd.query("events", kind="safety")
        assert any("stopped short" in e["text"] for e in ev)
    # held: the booms stay where they are
    q0 = [q.copy() for q in cr.true_joints()]
    cr.run(0.3)
    for a, b in zip(q0, cr.true_joints(), strict=True):
        assert np.max(np.abs(a - b)) < 2e-3
    # from the stopped pose each boom may move away at once, at full speed
    for pg in cr.programs:
        pg.reset()
    cr.step()
    for i in range(2):
        assert cr.move_joints(i, np.array(cr.cfgs[i].motion.q_park)).accepted
    cr.run(0.6)
    for pg in cr.programs:
        assert pg.gs[mo.GS_OVR_SET] == 0.0
    assert cr.run_until(lambda r: r.idle(), 15.0)
    assert all(pg.moves[-1].state == "done" for pg in cr.programs)


def test_blocked_move_is_replanned_and_checked() -> None:
    """A move whose direct path crosses the other boom is replanned (OMPL RRT-Connect), the
    plan is clear before it starts, and the boom gets there without entering the stop zone."""
    c, _ = load_carrier("two_boom")
    q_park = np.array(c.rig_config(0).motion.q_park)
    qr = q_park.copy()
    qr[0] = -0.15  # the right boom swung to the right, at rest
    cr = CarrierRig(c, q0=[None, qr])
    assert cr.start_up()
    target = np.array([-0.5, 0.201, 0.229, 0.0, -0.323, 0.0, 0.1])  # over it, to the right
    ok, m = cr.path_clear(0, cr.direct_path(0, target))
    assert not ok and m < c.proximity.stop_distance_m
    ack = cr.move_joints(0, target, replan=False)
    assert not ack.accepted and "blocked" in ack.reason
    ack = cr.move_joints(0, target)
    assert ack.accepted and "replanned" in ack.reason, ack.reason
    plan = cr.plans[0]
    assert plan is not None and len(plan.waypoints) >= 2
    d_min = np.inf
    while not cr.idle(0) and cr.t < 60.0:
        cr.step()
        d_min = min(d_min, cr.true_proximity().boom_boom_m)
    assert plan.done and not plan.failed
    assert cr.programs[0].moves[-1].state == "done"
    assert np.max(np.abs(cr.programs[0].q_meas - target)) < 0.02
    assert d_min >= c.proximity.stop_distance_m


def test_a_boom_stops_short_of_the_tunnel_wall() -> None:
    """One boom in a narrow tunnel swung into the wall: it stops at >= the tunnel stop distance
    (the true pose), with BOOM_PROXIMITY."""
    c, _ = load_carrier("one_boom")
    cr = CarrierRig(c, tunnel=TunnelProfile("horseshoe", 5.5, 5.0), rig_pose=RigPose(x=-7.0))
    assert cr.start_up()
    q = cr.programs[0].q_meas.copy()
    q[0] = 0.6  # the feed would swing 1 m into the left wall
    assert cr.programs[0].move_joints(q).accepted
    d_min = np.inf
    for _ in range(280):
        cr.step()
        d_min = min(d_min, cr.true_proximity().boom_tunnel_m)
    stop = c.proximity.tunnel_stop_distance_m
    assert stop <= d_min < stop + 0.1
    assert cr.guards[0].stopped and cr.programs[0].alarms.any_active("BOOM_PROXIMITY")
    assert cr.proximity.boom_tunnel_part == (0, "feed")
    # the collision-checked command refuses the same move outright (its goal is in the wall)
    ack = cr.move_joints(0, q)
    assert not ack.accepted and "goal pose" in ack.reason


def test_planner_reaches_a_goal_inside_the_margin_not_inside_the_stop_zone() -> None:
    """A goal between the tunnel stop distance and stop + the planner's margin (a contour hole's
    feed sits there) is planned to, and the plan as run is clear; a goal inside the bare stop
    zone is refused."""
    from jumboctl.rig._planner import TUNNEL_MARGIN, plan_path

    c, _ = load_carrier("one_boom")
    cr = CarrierRig(c, tunnel=TunnelProfile("horseshoe", 5.5, 5.0), rig_pose=RigPose(x=-7.0))
    q0 = cr.programs[0].q_meas.copy()
    stop = c.proximity.tunnel_stop_distance_m

    def swung(s: float) -> tuple[np.ndarray, float]:
        q = q0.copy()
        q[0] = s
        return q, float(cr.geometry.part_tunnel_distances(0, q).min())

    lo, hi = 0.0, 0.6  # bisect the swing toward the left wall to stop + TUNNEL_MARGIN / 2
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if swung(mid)[1] > stop + 0.5 * TUNNEL_MARGIN else (lo, mid)
    goal, d_goal = swung(lo)
    assert stop < d_goal < stop + TUNNEL_MARGIN
    res = plan_path(cr, 0, q0, goal, time_limit=1.0)
    assert res.path is not None, res.reason
    ok, _m = cr.path_clear(0, cr.direct_path(0, res.path[1:], "chain"))
    assert ok
    inside, d_in = swung(hi + 0.02)
    assert d_in < stop
    assert plan_path(cr, 0, q0, inside, time_limit=1.0).reason.startswith("the goal pose")


def test_speed_override_keeps_the_path_and_halves_the_speed() -> None:
    """GS_OVR_SET = 0.5: the compiled fast task equals its reference with the override, and a
    move takes twice its plan and ends at its target."""
    c, _ = load_carrier("one_boom")
    cfg = c.rig_config(0)
    runs = []
    for compiled in (True, False):
        sim = SimulatedRig(cfg, seed=5)
        pg = RigProgram(cfg)
        rt = Runtime(pg, sim, record=False, compiled=compiled)
        assert rt.start_up()
        pg.gs[mo.GS_OVR_SET] = 0.5
        q = pg.q_meas.copy()
        q[2] = 0.5
        assert pg.move_joints(q).accepted
        rt.run(0.3)
        runs.append(pg.cs.copy())
        if compiled:
            ok = rt.run_move(timeout=30.0)
            mv = pg.moves[-1]
            assert ok and mv.t_end - mv.t_start > 1.8 * mv.planned
            assert abs(pg.q_meas[2] - 0.5) < 0.01
    assert np.allclose(runs[0], runs[1], rtol=1e-9, atol=1e-9)


def test_move_to_hole_in_the_tunnel_frame() -> None:
    """A tunnel-frame hole is placed by the rig pose and boom i's mount before the IK."""
    from jumboctl.boom import fk
    from jumboctl.boom._placement import base_in_tunnel, transform_holes

    c, _ = load_carrier("two_boom")
    pose = RigPose(x=-8.0, y=0.2, heading=0.03)
    cr = CarrierRig(c, rig_pose=pose)
    assert cr.start_up()
    collar, direction = np.array([0.0, -1.2, 2.0]), np.array([1.0, 0.0, 0.0])
    ack = cr.move_to_hole(1, collar, direction, frame="tunnel")
    assert ack.accepted, ack.reason
    mv = cr.programs[1].move
    p = fk(cr.programs[1].layout.boom, mv.q_target)
    c_n, d_n = transform_holes(base_in_tunnel(pose, c.booms[1].mount), p.collar, p.direction)
    assert np.allclose(c_n, collar, atol=1e-4) and np.allclose(d_n, direction, atol=1e-4)
    assert not cr.move_to_hole(0, collar, direction, frame="face").accepted
