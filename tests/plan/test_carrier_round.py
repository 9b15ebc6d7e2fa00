"""A round on the booms of a carrier (jumboctl.plan._carrier_round) through CarrierRig."""

from __future__ import annotations

from pathlib import Path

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
    res = run_carrier_round(small, carrier, s, tmp_path / "r.db", allocation=alloc)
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
