"""A round that drills on the rig (RoundSettings.drill_model 'rig', jumboctl.rig._drilling)."""

from __future__ import annotations

from pathlib import Path

import pytest

from jumboctl.hydraulics._drilling import load_rock_drill
from jumboctl.plan import example_plan
from jumboctl.plan._round import RoundSettings, run_round
from jumboctl.plan._runner import RoundRunner
from jumboctl.plan.rock import zoned_rock
from jumboctl.rig import MemoryReader


def test_a_round_drills_each_hole_on_the_rig(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One hole through a fractured zone: drilled to length on the rig with an anti-jam
    retract; its record, its MWD log and the drilling events are in the status memory."""
    p = example_plan()
    h = next(x for x in p.holes if x.hole_type == "stoping")
    plan = p.with_holes([h])
    jam = load_rock_drill().rock.jam_torque
    rock = {h.hole_id: zoned_rock(h.length, 200e6, [(2.0, 2.2, {"jam": jam})])}
    init = RoundRunner.__init__

    def with_rock(self, *a, **kw):  # type: ignore[no-untyped-def]
        init(self, *a, rock=rock, **kw)

    monkeypatch.setattr(RoundRunner, "__init__", with_rock)
    res = run_round(plan, RoundSettings(seed=1), tmp_path / "r.db")
    assert res.state == "done" and res.settings.drill_model == "rig"
    g = res.holes[0]
    assert g.status == "drilled" and not g.reason
    assert g.depth == pytest.approx(h.length, abs=0.01)
    assert g.anti_jams >= 1
    assert 10.0 < g.t_collar < 40.0 and g.t_drill > 60.0 and g.t_retract > 1.0
    rate = (g.depth - 0.3) / g.t_drill * 60.0
    assert 1.0 <= rate <= 3.0  # m/min, hard rock
    assert len(g.mwd) > 4 * (g.t_collar + g.t_drill) * 0.9  # the 4 Hz hole log
    assert res.rig_time > g.t_position + g.t_collar + g.t_drill  # drilling took rig time
    with MemoryReader(tmp_path / "r.db") as r:
        ev = [e["text"] for e in r.query("events") if e["kind"] == "drilling"]
        holes = [row for row in r.query("rounds") if row["phase"] == "hole"]
    assert any("anti-jam retract" in x for x in ev) and any("retract -> idle" in x for x in ev)
    assert holes[0]["data"]["depth"] == pytest.approx(g.depth)
