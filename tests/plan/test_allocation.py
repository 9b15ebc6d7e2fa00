"""Hole allocation among the booms of a carrier (jumboctl.plan._allocation)."""

from __future__ import annotations

import numpy as np
import pytest

from jumboctl.boom import RigPose
from jumboctl.boom.geometry import CarrierGeometry
from jumboctl.errors import ParameterError
from jumboctl.plan import DrillPlan, Hole, allocate_holes, drill_estimate, example_plan
from jumboctl.plan._allocation import (
    allocation_problem,
    boom_sites,
    improve_routes,
    plan_order,
    pose_conflicts,
    schedule,
    simulate,
    split_routes,
)
from jumboctl.plan._drilling import DrillParams, drill_hole
from jumboctl.plan._model import TYPE_RANK
from jumboctl.plan._sequence import sequence
from jumboctl.rig import load_carrier

POSE = RigPose(x=-7.5)


@pytest.fixture(scope="module")
def plan() -> DrillPlan:
    return example_plan()


@pytest.fixture(scope="module")
def two(plan: DrillPlan) -> dict:
    carrier = load_carrier("two_boom")[0]
    sites = boom_sites(plan, carrier, POSE)
    kw = {"sites": sites, "time_limit": 1.0, "solution_limit": 60, "polish": 1500}
    return {
        "carrier": carrier, "sites": sites,
        "ortools": allocate_holes(plan, carrier, POSE, **kw),
        "split": allocate_holes(plan, carrier, POSE, method="split", **kw),
    }  # fmt: skip


def _ids(plan: DrillPlan) -> dict[str, object]:
    return {h.hole_id: h for h in plan.holes}


def test_two_boom_allocation(two: dict, plan: DrillPlan) -> None:
    """Coverage, reach, ranks per boom, the split beaten, the keep-apart rule (one test: the
    fixture's IK and searches run once per worker)."""
    for method in ("ortools", "split"):
        _covers_reachable_once(two, plan, method)
        _cut_first_contour_last(two, plan, method)
        _keep_apart(two[method], plan)
    _beats_split(two)
    _schedule_waits(two, plan)
    _polish_keeps_the_rules(two)


def _covers_reachable_once(two: dict, plan: DrillPlan, method: str) -> None:
    a = two[method]
    flat = [h for r in a.per_boom for h in r]
    assert len(flat) == len(set(flat))
    assert set(flat) | set(a.unreachable) == {h.hole_id for h in plan.holes}
    assert not set(flat) & set(a.unreachable)
    for b, ids in enumerate(a.per_boom):
        reach = {plan.holes[i].hole_id for i in two["sites"][b].targets.index}
        assert set(ids) <= reach  # a boom only drills what its IK (soft limits) reaches


def _cut_first_contour_last(two: dict, plan: DrillPlan, method: str) -> None:
    holes = _ids(plan)
    for ids in two[method].per_boom:
        ranks = [TYPE_RANK[holes[h].hole_type] for h in ids]  # type: ignore[attr-defined]
        assert ranks == sorted(ranks)


def _beats_split(two: dict) -> None:
    a, s = two["ortools"], two["split"]
    assert a.method == "ortools" and s.method == "split"
    # the search's routes are kept only if they beat its start (the better of the split and
    # the cut-on-one-boom start) in the common schedule
    assert a.makespan_s <= s.makespan_s
    assert isinstance(a.improved, bool)
    assert all(len(r) >= 10 for r in a.per_boom)  # both booms work


def _keep_apart(a: object, plan: DrillPlan) -> None:
    """No two booms stand at clashing poses at once: a boom holds its hole from the start of
    its move there until it starts its next move (it stays at its last hole)."""
    prob = a.problem  # type: ignore[attr-defined]
    assert a.separation_m == 0.0  # type: ignore[attr-defined]  # the poses' rule alone
    pos = {plan.holes[i].hole_id: k for k, i in enumerate(prob.holes)}
    occ = []
    for b, sch in enumerate(a.schedule):  # type: ignore[attr-defined]
        for p, s in enumerate(sch):
            leave = sch[p + 1].t_move if p + 1 < len(sch) else np.inf
            occ.append((pos[s.hole_id], s.t_move, leave, b))
    n_clash = 0
    for k1, s1, e1, b1 in occ:
        for k2, s2, e2, b2 in occ:
            if b1 < b2 and prob.clash(k1, b1, k2, b2):
                n_clash += 1
                assert e1 <= s2 + 1e-6 or e2 <= s1 + 1e-6, (k1, k2)
    assert n_clash > 20  # the rule had work to do


def _polish_keeps_the_rules(two: dict) -> None:
    """The local search on the simulated round: never worse than its start, every hole once,
    ranks non-decreasing, each hole on a boom allowed to take it."""
    prob = two["split"].problem
    start = split_routes(prob)
    routes, n_eval = improve_routes(prob, start, evaluations=300, seed=3)
    assert n_eval == 300
    assert schedule(prob, routes)[1] < schedule(prob, start)[1]  # the split's waits are cut
    assert sorted(k for r in routes for k in r) == list(range(len(prob.holes)))
    for b, r in enumerate(routes):
        assert list(prob.ranks[r]) == sorted(prob.ranks[r])
        assert all(b in prob.allowed[k] for k in r)


def _schedule_waits(two: dict, plan: DrillPlan) -> None:
    car = two["carrier"]
    prob = allocation_problem(plan, two["sites"], carrier=car, separation=0.0)
    k1 = prob.holes.index(next(i for i, h in enumerate(plan.holes) if h.hole_id == "CUT01"))
    k2 = prob.holes.index(next(i for i, h in enumerate(plan.holes) if h.hole_id == "CUT02"))
    k3 = prob.holes.index(next(i for i, h in enumerate(plan.holes) if h.hole_id == "CON10"))
    assert prob.clash(k1, 0, k2, 1)  # 0.38 m apart: the drills' capsules overlap
    # boom 0 drills CUT01 and goes on to CON10; boom 1 waits until boom 0 has LEFT CUT01
    sch, _mk, skipped = simulate(prob, [[k1, k3], [k2]])
    assert not skipped and sch[1][0].wait > 100.0
    assert sch[1][0].t_move >= sch[0][1].t_drill - 1e-9  # and has arrived at CON10
    order = plan_order(prob, sch)
    assert order["CUT02"] == {0: 2}  # on the rig: after boom 0 has arrived at its 2nd hole
    # boom 0 ends at CUT01 and parks: boom 1 goes to CUT02 once it is at its park pose
    sch, _mk, skipped = simulate(prob, [[k1], [k2]])
    assert not skipped and len(sch[1]) == 1
    park = sch[0][0].t_end + float(prob.travel[0][k1 + 1, 0])
    assert sch[1][0].t_move == pytest.approx(park)
    far = schedule(allocation_problem(plan, two["sites"], separation=0.0), [[k1], [k2]])[0]
    assert far[1][0].wait == 0.0  # without the carrier: no poses, no rule


def test_swept_pose_rule_holds_at_every_drill_travel(plan: DrillPlan) -> None:
    """The pose rule takes each drill anywhere on its feed: every pair of poses the compiled
    distance query (the supervision's) finds closer than the clearance, with the drills at
    0, half or full travel, is a clash."""
    car = load_carrier("three_boom")[0]
    sites = boom_sites(plan, car, POSE)
    holes = list(range(0, plan.n_holes, 3))
    pc = pose_conflicts(car, sites, holes)
    geo = CarrierGeometry(car, None)
    clr = car.proximity.stop_distance_m + 0.1
    t_max = geo.booms[0].spec.drill.travel_max_m
    rng = np.random.default_rng(4)
    checked = hits = 0
    for _ in range(150):
        k, h = (int(x) for x in rng.integers(len(holes), size=2))
        ta, tb = (float(x) for x in rng.choice([0.0, 0.5 * t_max, t_max], size=2))
        qa, qb = sites[0].reach.get(holes[k]), sites[2].reach.get(holes[h])
        if qa is None or qb is None:
            continue
        qc = sites[1].q_start
        d = geo.distances([qa, qc, qb], [ta, 0.0, tb])
        d02 = geo._bb[0, 2]
        checked += 1
        if d02 < clr:
            hits += 1
            assert pc[(0, 2)][k + 1, h + 1], (holes[k], holes[h], ta, tb, d02)
        del d
    assert checked > 100 and hits > 5


def test_one_boom_allocation_is_the_single_boom_order(plan: DrillPlan) -> None:
    carrier = load_carrier("one_boom")[0]
    a = allocate_holes(plan, carrier, POSE)
    site = boom_sites(plan, carrier, POSE)[0]
    seq = sequence(site.targets, site.limits, "lkh", q_start=site.q_start)
    service = sum(drill_estimate(plan.holes[i]) for i in seq.order)
    assert a.method == "lkh"
    assert a.per_boom[0] == seq.hole_ids(plan)
    assert a.makespan_s == pytest.approx(seq.total_time + service, rel=1e-9)


def test_unreachable_holes_are_reported() -> None:
    far = Hole("FAR", "stoping", [0.0, 9.0, 2.0], [4.5, 9.0, 2.0])  # type: ignore[arg-type]
    near = Hole("N1", "cut", [0.0, 0.3, 2.0], [4.5, 0.3, 2.0])  # type: ignore[arg-type]
    p = DrillPlan((far, near), round_length=4.5)
    carrier = load_carrier("two_boom")[0]
    a = allocate_holes(p, carrier, POSE, time_limit=1.0)
    assert list(a.unreachable) == ["FAR"] and "no boom reaches it" in a.unreachable["FAR"]
    assert [h for r in a.per_boom for h in r] == ["N1"]


def test_drill_estimate_is_the_models_mean(plan: DrillPlan) -> None:
    h = plan.hole("STO01")
    p = DrillParams(jam_probability=0.0, drillability_spread=0.0, dt=1.0)
    t = drill_hole(h.length, h.diameter, p, np.random.default_rng(3)).total
    # the model collars for the whole step that crosses collar_depth: a step of 1 s longer
    assert drill_estimate(h, p) == pytest.approx(t, rel=5e-3)


def test_bad_arguments(plan: DrillPlan) -> None:
    carrier = load_carrier("two_boom")[0]
    with pytest.raises(ParameterError, match="method"):
        allocate_holes(plan, carrier, POSE, method="greedy")
    with pytest.raises(ParameterError, match="separation"):
        allocate_holes(plan, carrier, POSE, separation=-1.0)


def test_feed_roll_keeps_every_hole_pose_inside_the_tunnel(plan: DrillPlan) -> None:
    """The rolled hole poses (boom inside the feed) keep every part of every boom of the
    three-boom carrier at least the tunnel stop distance from the wall (the profile, with the
    previous round's step at the face), the drill retracted; without the roll the boom head of
    the roof holes lies outside the profile."""
    from jumboctl.plan import face_step

    carrier = load_carrier("three_boom")[0]
    fs = face_step(plan)
    assert fs is not None and fs.zone > 0.5 and fs.toes[:, 2].min() > 0.05
    geo = CarrierGeometry(carrier, plan.profile, POSE, face_step=fs)
    stop = carrier.proximity.tunnel_stop_distance_m
    rolled = boom_sites(plan, carrier, POSE, feed_roll=True)
    plain = boom_sites(plan, carrier, POSE)
    for b in range(carrier.n):
        assert len(rolled[b].reach) == plan.n_holes
        d = np.array([geo.part_tunnel_distances(b, q) for q in rolled[b].reach.values()])
        assert d.min() >= stop
        d0 = np.array([geo.part_tunnel_distances(b, q) for q in plain[b].reach.values()])
        assert d0[:, 0].min() < 0.0  # the boom part, at the roof
