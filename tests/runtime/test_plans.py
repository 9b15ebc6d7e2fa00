"""Plans prepared in the worker process: the same round as prepared in place; installed by
frame; refused with the reason."""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from jumboctl.plan import (
    PreparedRound,
    RoundRunner,
    RoundSettings,
    example_plan,
    iredes_bytes,
    plan_from_dict,
    plan_json_text,
)
from jumboctl.runtime import CommandError, RuntimeClient, RuntimeHandle
from jumboctl.runtime._plans import PlanRefusedError, prepare_upload

from .conftest import OP, VIEWER, wait

Factory = Callable[..., tuple[RuntimeHandle, RuntimeClient]]


def test_a_worker_prepared_round_equals_one_prepared_in_place(tmp_path: Path) -> None:
    """prepare_upload (the worker's function) and RoundRunner.prepare give the same targets,
    order and random state, so the round drills the same after the crossing."""
    import json

    from jumboctl.rig import RigProgram, Runtime, SimulatedRig, load_rig

    cfg, _ = load_rig()
    sim = SimulatedRig(cfg, seed=0)
    pg = RigProgram(cfg)
    rt = Runtime(pg, sim, record=False)
    for _ in range(3):
        rt.tick()
    plan = example_plan()
    here = RoundRunner(plan, RoundSettings(seed=0), program=pg, runtime=rt, sim=sim,
                       memory=None, operator="hmi")  # fmt: skip
    assert here.prepare() == (True, "")
    out = prepare_upload(iredes_bytes(plan), "xml", "default", None, 0, pg.q_meas.tolist(), 500)
    wire = json.loads(json.dumps(out))  # what crosses is JSON
    plan2 = plan_from_dict(wire["plan"])
    prep = PreparedRound.from_dict(wire["prepared"], plan2)
    there = RoundRunner(plan2, RoundSettings(seed=0), program=pg, runtime=rt, sim=sim,
                        memory=None, operator="hmi")  # fmt: skip
    assert there.prepare(prep) == (True, "")
    assert there.order == here.order and len(here.order) == len(plan.holes)
    for h in plan.holes:
        a, b = here.targets_q(h.hole_id), there.targets_q(h.hole_id)
        assert (a is None) == (b is None)
        if a is not None:
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)
    np.testing.assert_allclose(there.base_from_tunnel, here.base_from_tunnel, atol=1e-12)
    assert there.rng.random() == here.rng.random()  # the drilling noise continues alike


def test_a_prepared_plan_that_does_not_fit_its_plan_is_refused() -> None:
    plan = example_plan()
    from jumboctl.rig import RigProgram, load_rig

    pg = RigProgram(load_rig()[0])
    out = prepare_upload(plan_json_text(plan).encode(), "json", "default", None, 0,
                         pg.q_meas.tolist(), 500)  # fmt: skip
    bad = copy.deepcopy(out["prepared"])
    bad["order"][0] = "NO-SUCH-HOLE"
    with pytest.raises(ValueError, match="NO-SUCH-HOLE"):
        PreparedRound.from_dict(bad, plan)
    bad = copy.deepcopy(out["prepared"])
    bad["q_ik"][0][0] = float("nan")
    with pytest.raises(ValueError, match="finite"):
        PreparedRound.from_dict(bad, plan)


def test_a_plan_is_uploaded_through_the_worker_and_installed(runtime: Factory) -> None:
    _, c = runtime(plan="example")
    assert wait(lambda: c.plan_view()["plan_id"] == "EXAMPLE-R001")
    plan = example_plan()
    d = __import__("json").loads(plan_json_text(plan))
    d["plan_id"] = "UPLOADED-1"
    d["holes"] = d["holes"][:12]
    data = __import__("json").dumps(d).encode()
    prep = c.prepare_plan(data, "json")
    assert prep["plan_id"] == "UPLOADED-1" and prep["holes"] == 12
    # the worker runs in the background: nice 10 and SCHED_BATCH below the runtime and the HMI
    own = os.getpriority(os.PRIO_PROCESS, 0)
    w = c.plan_worker()
    assert w.call(os.getpriority, os.PRIO_PROCESS, 0) == min(own + 10, 19)
    assert w.call(os.sched_getscheduler, 0) == os.SCHED_BATCH
    with pytest.raises(CommandError) as ei:  # a viewer may not load a plan
        c.install_plan(prep, VIEWER)
    assert ei.value.status == 403
    res = c.install_plan(prep, OP)
    assert res["plan_id"] == "UPLOADED-1" and res["reachable"] >= 1
    assert wait(lambda: c.plan_view()["plan_id"] == "UPLOADED-1")
    assert len(c.plan_view()["holes"]) == 12
    assert wait(lambda: c.snapshot_data["round"]["plan_id"] == "UPLOADED-1")


def test_a_broken_upload_is_refused_with_its_line(runtime: Factory) -> None:
    _, c = runtime()
    with pytest.raises(PlanRefusedError, match=r"upload\.csv"):
        c.prepare_plan(b"hole_id,x\nA,1\n", "csv")
    with pytest.raises(PlanRefusedError, match=r"upload\.xml"):
        c.prepare_plan(b"<DRPPlan><Hole>", "xml")


def test_the_plan_worker_answers_raises_and_is_ended_when_it_outlives_its_timeout() -> None:
    from jumboctl.runtime._plans import PlanWorker

    w = PlanWorker("default", None)
    try:
        assert w.call(divmod, 7, 2) == (3, 1)
        with pytest.raises(ValueError, match="invalid literal"):  # its exception, re-raised
            w.call(int, "x")
        with pytest.raises(TimeoutError):
            w.call(time.sleep, 60.0, timeout=0.5)
        assert not w.alive()  # killed: its late answer cannot reach the next call
        with pytest.raises(RuntimeError, match="ended"):
            w.call(divmod, 7, 2)
    finally:
        w.close()
    starting = PlanWorker("default", None)  # closed while it starts up: killed, not waited for
    starting.close()
    assert not starting.alive()
