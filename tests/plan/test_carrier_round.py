"""A round on the booms of a carrier (jumboctl.plan._carrier_round) through CarrierRig."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jumboctl.plan import DrillPlan, example_plan
from jumboctl.plan._allocation import given_allocation
from jumboctl.plan._carrier_round import CarrierRoundResult, run_carrier_round, true_pose
from jumboctl.plan._report import write_carrier_outputs
from jumboctl.plan._round import RoundSettings
from jumboctl.rig import MemoryReader, load_carrier

IDS = ["CUT01", "CUT02", "STO01", "STO06", "CON03", "CON17"]
#: CUT01 and CUT02 lie 0.38 m apart (their poses clash): the right boom must wait until the
#: left one has left CUT02 for STO06, whatever the drilling times
GIVEN = [["CUT02", "STO06", "CON17"], ["CUT01", "STO01", "CON03"]]


@pytest.fixture(scope="module")
def small() -> DrillPlan:
    p = example_plan()
    return p.with_holes([p.hole(i) for i in IDS])


def test_two_booms_round_through_carrier_rig(small: DrillPlan, tmp_path: Path) -> None:
    """One short round (6 holes, two booms): every hole once, 0 collisions, the keep-apart rule
    held on the rig, the records and the report (one test: the round runs once per worker)."""
    carrier = load_carrier("two_boom")[0]
    s = RoundSettings(seed=2, round_id="c2")
    alloc = given_allocation(small, carrier, GIVEN, true_pose(small, s)[0])
    res = run_carrier_round(small, carrier, s, tmp_path / "r.db", allocation=alloc,
                            feed_roll=False, tunnel_check=False)  # the keep-apart case
    _every_hole_without_collision(res)
    _keep_apart(res, small)
    _records_and_report(res, tmp_path)


def _every_hole_without_collision(res: CarrierRoundResult) -> None:
    s = res.summary()
    c = s["carrier"]
    assert s["state"] == "done" and s["holes_drilled"] == len(IDS)
    assert sorted(h.hole_id for h in res.round.holes) == sorted(IDS)  # each hole once
    assert c["collision_samples"] == 0 and c["distance_samples"] > 100
    assert c["min_distance_true_m"]["boom_boom_m"] >= c["stop_distance_m"]
    assert c["min_distance_measured_m"]["boom_boom_m"] >= c["stop_distance_m"]
    # both booms worked, in the allocation's order
    for b, order in zip(c["per_boom"], res.allocation.per_boom, strict=True):
        assert b["holes_drilled"] == len(order) >= 2
        drilled = [o[1] for o in res.occupations if res.booms[o[0]].name == b["name"]]
        assert drilled == order
        assert 0.0 < b["utilisation"] <= 1.0
    # in parallel: the round is shorter than the booms' work one after the other
    work = sum(b["positioning_s"] + b["drilling_s"] for b in c["per_boom"])
    assert res.round_time < 0.8 * work


def _keep_apart(res: CarrierRoundResult, small: DrillPlan) -> None:
    """The pose rule held on the rig (no two clashing holes occupied at once), and the round
    kept the schedule's order of the booms that interact (`Allocation.order`)."""
    prob = res.allocation.problem
    pos = {small.holes[i].hole_id: k for k, i in enumerate(prob.holes)}
    occ = res.occupations
    for b1, h1, s1, e1 in occ:
        for b2, h2, s2, e2 in occ:
            if b1 < b2 and prob.clash(pos[h1], b1, pos[h2], b2):
                assert e1 <= s2 + 1e-6 or e2 <= s1 + 1e-6, (h1, h2)
    assert res.allocation.order["CUT01"] == {0: 2}  # after the left boom reached STO06
    start = {(b, h): s for b, h, s, _e in occ}
    by_boom = [[h for b, h, _s, _e in occ if b == i] for i in range(len(res.booms))]
    for b, order in enumerate(res.allocation.per_boom):
        for h in order:
            for ob, v in res.allocation.order.get(h, {}).items():
                assert start[(b, h)] >= start[(ob, by_boom[ob][v - 1])] - 1e-6, (h, ob, v)
    right = res.summary()["carrier"]["per_boom"][1]
    assert right["waits_s"]["plan order"] > 100.0  # it waited for CUT02's drilling
    for b in res.summary()["carrier"]["per_boom"]:
        assert set(b["waits_s"]) <= {"plan order", "keep-apart", "path blocked"}
        assert sum(b["waits_s"].values()) == pytest.approx(b["waiting_s"], abs=0.1)


def _records_and_report(res: CarrierRoundResult, d: Path) -> None:
    with MemoryReader(d / "r.db") as r:
        rows = [x for x in r.query("rounds") if x["round_id"] == "c2"]
    holes = [x for x in rows if x["phase"] == "hole"]
    assert sorted(x["hole"] for x in holes) == sorted(IDS)
    assert {x["data"]["boom"] for x in holes} == {"left", "right"}
    assert rows[0]["phase"] == "start" and rows[-1]["phase"] == "done"
    files = write_carrier_outputs(res, d / "out")
    text = Path(files["report"]).read_text()
    assert "## Booms: carrier two\\_boom, 2 booms" in text and "| left |" in text
    assert "simple split" in text


def test_contour_moves_through_approach_poses_keep_off_the_wall(tmp_path: Path) -> None:
    """With the feed roll and the tunnel zones on, the right boom drills a right-wall, a roof and
    a left-roof contour hole (the roll unwinding from about -90 via -130 to +115 deg): each hole
    near the wall has an approach pose clearer of it, a move leaves and arrives through them, and
    the round keeps every part >= the tunnel stop distance from the wall (true joints)."""
    from jumboctl.plan import face_step
    from jumboctl.plan._carrier_round import APPROACH_GAIN_M, CarrierRoundRunner
    from jumboctl.rig import CarrierRig

    p = example_plan()
    plan = p.with_holes([p.hole(i) for i in ("CON03", "CON10", "CON12")])
    carrier = load_carrier("two_boom")[0]
    s = RoundSettings(seed=3, round_id="c3")
    tp = true_pose(plan, s)[0]
    alloc = given_allocation(plan, carrier, [[], ["CON03", "CON10", "CON12"]], tp)
    rig = CarrierRig(carrier, rig_pose=tp, tunnel=plan.profile, face_step=face_step(plan))
    run = CarrierRoundRunner(plan, s, rig, allocation=alloc, feed_roll=True)
    assert rig.start_up()
    run.prepare()
    geo = run.geometry
    for h in ("CON03", "CON10", "CON12"):
        d_hole = geo.part_tunnel_distances(0, run.q[0][h]).min()
        assert d_hole < carrier.proximity.tunnel_slow_distance_m
        assert geo.part_tunnel_distances(0, run.q_in[0][h]).min() >= d_hole + APPROACH_GAIN_M
    bm = run.booms[0]
    bm.at, bm.hole = "CON03", "CON10"
    rig.programs[0].q_meas = run.q[0]["CON03"].copy()
    legs = run._legs(bm)
    assert len(legs) == 3
    for a, b in zip(legs, (run.q_in[0]["CON03"], run.q_in[0]["CON10"], run.q[0]["CON10"]),
                    strict=True):  # fmt: skip
        np.testing.assert_array_equal(a, b)
    res = run_carrier_round(plan, carrier, s, None, allocation=alloc, feed_roll=True,
                            tunnel_check=True, drill_time_scale=0.05)  # fmt: skip
    assert res.round.summary()["holes_drilled"] == 3
    assert res.min_true["boom_tunnel_m"] >= carrier.proximity.tunnel_stop_distance_m
    assert res.tunnel_contact_samples == 0 and res.collision_samples == 0


def test_a_faulted_boom_is_recovered_by_the_operator_and_the_booms_park() -> None:
    """A sensor fault on the left boom's move: the simulated operator resets it after
    pause_time and the hole is retried and drilled; the right boom goes on meanwhile; at the end
    both booms stand at their park poses."""
    from jumboctl.plan._carrier_round import CarrierRoundRunner
    from jumboctl.rig import CarrierRig

    p = example_plan()
    plan = p.with_holes([p.hole(i) for i in ("STO06", "STO01")])
    carrier = load_carrier("two_boom")[0]
    s = RoundSettings(seed=4, round_id="c4", pause_time=2.0)
    tp = true_pose(plan, s)[0]
    alloc = given_allocation(plan, carrier, [["STO06"], ["STO01"]], tp)
    rig = CarrierRig(carrier, rig_pose=tp)
    run = CarrierRoundRunner(plan, s, rig, allocation=alloc, drill_time_scale=0.02)
    assert rig.start_up()
    run.prepare()
    run.start()
    injected = cleared = False
    states = set()
    while not run.ended and rig.t < 200.0:
        if run.skip_holds() <= 0.0:
            rig.step()
        run.on_tick()
        left = run.booms[0]
        states.add(left.state)
        if not injected and left.state == "moving" and rig.t > 1.0:
            rig.rigs[0].inject_fault("extension", "open_wire", rig.t)
            injected = True
        if injected and not cleared and left.state == "recovering":
            rig.rigs[0].inject_fault("extension", "none", 0.0)  # the wire repaired
            cleared = True
    assert run.ended and cleared and "recovering" in states
    res = run.result()
    st = {b["name"]: b for b in res.summary()["carrier"]["per_boom"]}
    assert st["left"]["recoveries"] == 1 and st["left"]["holes_drilled"] == 1
    assert st["right"]["recoveries"] == 0 and st["right"]["holes_drilled"] == 1
    for k, sim in enumerate(rig.rigs):
        q_park = np.asarray(rig.programs[k].cfg.motion.q_park)
        assert np.max(np.abs(sim.truth().q - q_park)) < 0.02  # parked
