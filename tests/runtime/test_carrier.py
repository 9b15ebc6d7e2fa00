"""The runtime host in carrier mode: N booms on one carrier (jumboctl.rig.CarrierRig) through
the client: the per-boom snapshot, boom-indexed moves, stops and injected faults, the e-stop,
the carrier round (its pause and resume, each boom's MWD on file). One runtime does it all (a
carrier runtime takes seconds to start)."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from jumboctl.errors import ParameterError
from jumboctl.plan import example_plan, plan_json_text
from jumboctl.runtime import CommandError, RuntimeClient, RuntimeConfig, RuntimeHandle

from .conftest import OP, activate, wait

Factory = Callable[..., tuple[RuntimeHandle, RuntimeClient]]


def small_plan_file(d: Path, k: int = 8) -> str:
    """Every k-th hole of the example plan (6 holes at k = 8), as a JSON plan file."""
    p = example_plan()
    small = p.with_holes([h for i, h in enumerate(p.holes) if i % k == 0])
    f = d / "small.json"
    f.write_text(plan_json_text(small), encoding="utf-8")
    return str(f)


def test_a_carrier_config_names_its_data_set_and_refuses_what_it_lacks() -> None:
    with pytest.raises(ParameterError) as ei:
        RuntimeConfig(carrier="four_wheels", drill_model="side")
    assert ei.value.key == "carrier" and "two_boom" in str(ei.value)
    for kw, key in (({"bus": "virtual"}, "bus"), ({"drill_model": "rig"}, "drill_model"),
                    ({"controller": "pid"}, "controller")):  # fmt: skip
        with pytest.raises(ParameterError) as ei:
            RuntimeConfig(carrier="two_boom", **{"drill_model": "side", **kw})
        assert ei.value.key == key, kw
    with pytest.raises(ParameterError) as ei:
        RuntimeConfig(allocation="greedy")
    assert ei.value.key == "allocation"
    assert RuntimeConfig().carrier is None  # the single boom stays the default


def test_the_carrier_runtime_drives_each_boom_and_stops_them_all(
    runtime: Factory, tmp_path: Path
) -> None:
    h, c = runtime(carrier="two_boom", plan=small_plan_file(tmp_path), speed=8.0, deadman=2.0,
                   drill_model="side", drill_time_scale=0.01, allocation="split")  # fmt: skip
    d = c.snapshot_data
    booms = d["booms"]
    assert [b["name"] for b in booms] == ["left", "right"]
    assert [b["mount"]["y"] for b in booms] == [0.8, -0.8]
    for b in booms:
        assert len(b["q_measured"]) == 7 and all(math.isfinite(x) for x in b["q_measured"])
        assert b["stopped_by_proximity"] is False and b["speed_override"] == 1.0
    assert d["q_measured"] == booms[0]["q_measured"]  # the top level: boom 0's
    assert d["carrier"]["name"] == "two_boom" and d["carrier"]["proximity"]["boom_boom_m"] > 0.3
    # the tunnel zones of the plan's profile are on (the park poses keep off the wall)
    d_t = d["carrier"]["proximity"]["boom_tunnel_m"]
    assert d_t is not None and 0.3 < d_t < 5.0
    assert [b["name"] for b in c.info()["carrier"]["booms"]] == ["left", "right"]
    # each boom's actuators in info's carrier block, its joints in full in booms[i]
    info = c.info()["carrier"]["booms"]
    assert [a["name"] for a in info[1]["actuators"]] == [a["name"] for a in c.info()["actuators"]]
    ext1 = next(j for j in booms[1]["joints"] if j["name"] == "extension")
    assert {"p_a_Pa", "target_m", "fault", "sensor_status"} <= set(ext1)
    assert d["round"]["state"] == "prepared" and d["round"]["counts"]["planned"] > 0
    # a boom index outside the carrier: named, with the allowed range
    for name, args in (("move_joints", {"q": booms[1]["q_measured"], "boom": 2}),
                       ("stop", {"boom": 5})):  # fmt: skip
        with pytest.raises(CommandError) as ei:
            c.execute(name, args, OP)
        assert ei.value.status == 422 and "allowed 0..1" in ei.value.detail, ei.value.detail
    activate(c)
    assert wait(lambda: all(b["state"] == "active" for b in c.snapshot_data["booms"]))
    # a move of boom 1 (the right boom swings right, away from the left one) moves boom 1 only
    q0 = [np.asarray(b["q_measured"]) for b in c.snapshot_data["booms"]]
    target = q0[1].copy()
    target[0] -= 0.1
    ack = c.execute("move_joints", {"q": target.tolist(), "boom": 1}, OP)
    assert ack["accepted"], ack
    assert wait(lambda: (c.snapshot_data["booms"][1]["last_move"] or {}).get("state") == "done",
                20.0), c.snapshot_data["booms"][1]  # fmt: skip
    q1 = [np.asarray(b["q_measured"]) for b in c.snapshot_data["booms"]]
    assert abs(q1[1][0] - q0[1][0] + 0.1) < 0.01, (q0[1], q1[1])
    assert np.max(np.abs(q1[0] - q0[0])) < 0.005, (q0[0], q1[0])
    # a move to a hole (the round's joint target of that boom), then a stop of that boom only
    view = c.plan_view()
    hole = next(h["hole_id"] for h in view["holes"] if h["boom"] == 1)
    ack = c.execute("move_to_hole", {"hole_id": hole, "boom": 1, "mode": "sync"}, OP)
    assert ack["accepted"], ack
    assert wait(lambda: (c.snapshot_data["booms"][1]["move"] or {}).get("state") == "running")
    assert c.execute("stop", {"boom": 1}, OP)["accepted"]
    assert wait(lambda: c.snapshot_data["booms"][1]["move"] is None, 10.0)
    b = c.snapshot_data["booms"]
    assert b[1]["last_move"]["state"] == "aborted" and b[0]["last_move"] is None, b  # no move
    # a jog of boom 1 (manual mode; swing to the right, away from boom 0; its dead-man 2 s of
    # wall time here): that boom's actuator only, ended by its jog stop
    assert c.execute("operation", {"mode": "manual"}, OP)["accepted"]
    ack = c.execute("jog", {"actuator": "swing", "lever": -0.3, "boom": 1}, OP)
    assert ack["accepted"], ack
    assert wait(lambda: "swing" in c.snapshot_data["booms"][1]["jog"], 10.0), c.snapshot_data
    assert c.snapshot_data["booms"][0]["jog"] == {} and c.snapshot_data["jog"] == {}
    assert c.execute("jog_stop", {"actuator": "swing", "boom": 1}, OP)["accepted"]
    assert wait(lambda: c.snapshot_data["booms"][1]["jog"] == {}, 10.0)
    assert c.execute("operation", {"mode": "auto"}, OP)["accepted"]
    # the round: allocated among the booms, started, ticked by the host loop
    ack = c.execute("round_start", {}, OP)
    assert ack["accepted"] and "2 booms" in ack["reason"], ack
    assert wait(lambda: any(b["state"] == "moving" for b in c.snapshot_data["round"]["booms"]),
                20.0), c.snapshot_data["round"]  # fmt: skip
    assert c.snapshot_data["round"]["state"] == "running"
    # a pause: every boom's move stopped, the round clock stands still, no move is taken
    ack = c.execute("round_pause", {}, OP)
    assert ack["accepted"], ack
    assert wait(lambda: all(b["move"] is None for b in c.snapshot_data["booms"]), 10.0)
    t_el = c.snapshot_data["round"]["t_elapsed_s"]
    ack = c.execute("move_joints", {"q": booms[0]["q_measured"], "boom": 0}, OP)
    assert not ack["accepted"] and "paused" in ack["reason"], ack
    assert wait(lambda: c.snapshot_data["t_s"] > d["t_s"] + 1.0)  # rig time goes on
    assert c.snapshot_data["round"]["t_elapsed_s"] == t_el  # the round's clock does not
    assert c.snapshot_data["round"]["state"] == "paused"
    ack = c.execute("round_resume", {}, OP)
    assert ack["accepted"], ack
    assert wait(lambda: c.snapshot_data["round"]["t_elapsed_s"] > t_el), c.snapshot_data["round"]
    # the e-stop: every boom safe-stopped, the round paused
    assert c.execute("estop", {}, OP)["accepted"]
    assert wait(lambda: all(b["state"] == "safe_stop" for b in c.snapshot_data["booms"]), 10.0)
    r = c.snapshot_data["round"]
    assert r["state"] == "paused" and "e-stop" in r["reason"] and r["pauses"] == 2, r
    ack = c.execute("round_resume", {}, OP)  # a resume needs every boom active
    assert not ack["accepted"] and "every boom must be active" in ack["reason"], ack
    assert not c.execute("round_start", {}, OP)["accepted"]  # the round is paused
    first = r["round_id"]
    activate(c)  # then it resumes; aborted, a new round starts on the same plan and allocation
    assert wait(lambda: all(b["state"] == "active" for b in c.snapshot_data["booms"]))
    assert c.execute("round_resume", {}, OP)["accepted"]
    assert c.snapshot_data["round"]["round_id"] == first
    assert c.execute("round_abort", {}, OP)["accepted"]
    assert wait(lambda: c.snapshot_data["round"]["state"] == "aborted", 10.0)
    acks: list[dict[str, Any]] = []  # refused while the next round is still being prepared
    assert wait(lambda: acks.append(c.execute("round_start", {}, OP)) or acks[-1]["accepted"],
                10.0), acks  # fmt: skip
    assert all("being prepared" in k["reason"] for k in acks[:-1]), acks
    ack = acks[-1]
    assert wait(lambda: c.snapshot_data["round"]["round_id"] != first, 10.0), (
        first, ack, {k: v for k, v in c.snapshot_data["round"].items() if k != "holes"})
    assert c.snapshot_data["round"]["state"] == "running"
    # measure while drilling: each boom's drilled holes have their MWD log on file (one Parquet
    # file a hole, listed with the boom that drilled it); a pause and resume at the start of the
    # round (a move stopped mid-way is taken up again) loses no hole
    assert wait(lambda: any(b["state"] == "moving" for b in c.snapshot_data["round"]["booms"]),
                20.0)  # fmt: skip
    assert c.execute("round_pause", {}, OP)["accepted"]
    assert c.execute("round_resume", {}, OP)["accepted"]

    def booms_on_file() -> set[str]:
        return {h.get("boom") for h in c.mwd_index()["holes"]}

    assert wait(lambda: booms_on_file() >= {"left", "right"}, 60.0), (
        c.mwd_index(), c.snapshot_data["round"]["booms"])
    r = c.snapshot_data["round"]
    assert r["pauses"] == 1 and r["counts"]["skipped"] == 0, r
    assert c.execute("round_abort", {}, OP)["accepted"]
    assert wait(lambda: c.snapshot_data["round"]["state"] == "aborted", 10.0)
    idx = c.mwd_index()
    assert idx["round_id"] == c.snapshot_data["round"]["round_id"]
    for row in idx["holes"]:
        hm = c.mwd_hole(row["hole_id"])
        assert hm is not None and hm.status == "drilled" and hm.n > 10, row
        assert row["depth_max_m"] == pytest.approx(float(np.nanmax(hm.columns["depth_m"])))
        assert row["depth_max_m"] > 1.0 and row["end_point_m"] is not None
        assert np.all(np.diff(hm.columns["t_s"]) > 0)

    # every boom's alarms are in the one list, each naming its boom: an alarm raised on boom 1
    # (on the loop's thread, by a stand-in round) is there

    class Probe:
        state, ended = "idle", True

        def on_tick(self) -> None:
            h.host.programs[1].alarms.update(h.host.crig.t, "BOOM_PROXIMITY", "probe", True, 0.2)

        def status(self) -> dict[str, Any]:
            return {}

        def boom_status(self, i: int) -> dict[str, Any]:
            return {"state": None, "hole": None}

    h.host.runner = Probe()

    def raised() -> bool:
        return any(a["boom"] == "right" and a["source"] == "probe" and a["state"] == "UNACK"
                   for a in c.snapshot_data["alarms"])  # fmt: skip

    assert wait(raised, 10.0), c.snapshot_data["alarms"]
    # inject_fault / clear_fault take a boom index: the fault is on that boom's plant (its
    # alarm names the boom, its joint reads the fault), not on boom 0
    with pytest.raises(CommandError) as ei:
        c.execute("inject_fault", {"actuator": "extension", "kind": "open_wire", "boom": 2}, OP)
    assert ei.value.status == 422 and "allowed 0..1" in ei.value.detail, ei.value.detail
    ack = c.execute("inject_fault", {"actuator": "extension", "kind": "open_wire", "boom": 1}, OP)
    assert ack["accepted"] and "boom 1 (right)" in ack["reason"], ack

    def faulted() -> bool:
        return any(a["code"] == "SENSOR_FAULT" and a["source"] == "extension"
                   and a["boom"] == "right" for a in c.snapshot_data["alarms"])  # fmt: skip

    assert wait(faulted, 10.0), c.snapshot_data["alarms"]
    d = c.snapshot_data
    assert {j["name"]: j for j in d["booms"][1]["joints"]}["extension"]["sensor_status"] != "OK"
    assert not any(a["boom"] == "left" and a["source"] == "extension" for a in d["alarms"])
    assert {j["name"]: j for j in d["booms"][0]["joints"]}["extension"]["sensor_status"] == "OK"
    ack = c.execute("clear_fault", {"actuator": "extension", "boom": 1}, OP)
    assert ack["accepted"] and "on boom 1 (right): pos.extension" in ack["reason"], ack
