"""The rig service behind the HMI: its thread, commands, safe state on an error, the bus."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest

from jumboctl.errors import ParameterError
from jumboctl.hmi import HMIConfig, Identity, RigService, Role
from jumboctl.hmi._commands import Empty, Jog, Operation

from .conftest import wait

OP = Identity("test", Role.OPERATOR)


def run(svc: RigService, name: str, args: Any = None) -> dict[str, Any]:
    return svc.call(lambda s: s.execute(name, args or Empty(), OP, "test"))


def activate(svc: RigService) -> None:
    assert run(svc, "reset")["accepted"]
    assert run(svc, "pump_start")["accepted"]
    assert wait(lambda: svc.program.state == "active"), (
        svc.program.state_reason,
        svc.diagnostics(),
    )


def test_config_limits_name_the_key() -> None:
    for kw, key in [({"speed": 0.0}, "speed"), ({"speed": 100.0}, "speed"),
                    ({"port": 70000}, "port"), ({"deadman": 0.0}, "deadman"),
                    ({"anonymous": "root"}, "anonymous"), ({"bus": "can0"}, "bus"),
                    ({"rt_priority": 120}, "rt_priority"), ({"db": None}, "db"),
                    ({"deadman": 5.0, "speed": 20.0}, "deadman")]:  # fmt: skip
        with pytest.raises(ParameterError) as ei:
            HMIConfig(**kw)
        assert ei.value.key == key


def test_the_thread_runs_in_real_time_and_publishes(service: Callable[..., RigService]) -> None:
    svc = service(speed=4.0, plan=None)
    svc.start()
    t0, w0, s0 = svc.runtime.t, time.perf_counter(), svc.seq
    time.sleep(1.0)
    t1, w1 = svc.runtime.t, time.perf_counter()
    ratio = (t1 - t0) / (w1 - w0)
    assert 2.0 < ratio < 4.5  # paced at speed 4 (loose: a shared machine may lag)
    assert svc.seq > s0 + 10
    d = svc.diagnostics()
    assert d["ticks"] > 0 and d["scan_s"]["p50"] > 0.0 and d["period_s"] == pytest.approx(0.005)


def test_an_error_on_the_rig_thread_leaves_a_safe_state(
    service: Callable[..., RigService],
) -> None:
    svc = service(speed=4.0, plan=None)
    svc.start()
    activate(svc)

    class Broken:
        state = "running"

        def on_tick(self) -> None:
            raise RuntimeError("boom")

        def status(self) -> None:
            return None

    svc.call(lambda s: setattr(s, "runner", Broken()))
    assert wait(lambda: not svc.running)
    assert svc.program.state == "safe_stop"
    assert "rig thread error" in svc.program.state_reason
    assert svc.snapshot_data["state"] == "safe_stop" and "boom" in svc.snapshot_data["error"]


def test_the_rig_over_the_virtual_canopen_bus(service: Callable[..., RigService]) -> None:
    svc = service(speed=0.5, plan=None, bus="virtual")  # headroom: the bus path is Python
    svc.start()
    activate(svc)
    assert run(svc, "operation", Operation(mode="manual"))["accepted"]
    i = svc.program.names.index("swing")
    x0 = svc.program.status()["joints"][i]["x_m"]
    for _ in range(8):  # a held jog: refreshed every 0.1 s
        assert run(svc, "jog", Jog(actuator="swing", lever=1.0))["accepted"]
        time.sleep(0.1)
    assert wait(lambda: abs(svc.program.status()["joints"][i]["x_m"] - x0) > 5e-3)
    assert wait(lambda: not svc.program.jogging(), 5.0)  # released: the dead-man stops it


def test_a_slow_command_times_out_without_harming_the_rig_and_the_estop_gets_through(
    service: Callable[..., RigService],
) -> None:
    import asyncio

    from jumboctl.hmi import CommandError

    svc = service(speed=2.0, plan=None)
    svc.start()
    activate(svc)
    # a command that outlives its caller's patience: 503 for the caller, the rig thread lives
    with pytest.raises(CommandError) as ei:
        asyncio.run(svc.acall(lambda s: time.sleep(0.3), timeout=0.05))
    assert ei.value.status == 503 and "busy" in ei.value.detail
    time.sleep(0.5)
    assert svc.running and svc.error is None
    # the queue stuck behind a 3-s job (the stall itself trips the scan watchdog, as it
    # should): the e-stop is answered within its 2-s wait and is not lost with its timeout
    svc.submit(lambda s: time.sleep(3.0))
    time.sleep(0.1)
    ack = asyncio.run(svc.aexecute("estop", Empty(), OP, "test"))
    assert ack["accepted"] and "requested" in ack["reason"]
    assert wait(lambda: svc.program.state == "safe_stop", 10.0)
    assert wait(lambda: any("e-stop taken: HMI e-stop (test)" in r["text"]
                            for r in svc.read_log(50)), 10.0)  # fmt: skip


def test_a_dead_rig_thread_refuses_commands_but_takes_the_estop(
    service: Callable[..., RigService],
) -> None:
    import asyncio

    from jumboctl.hmi import CommandError

    svc = service(speed=4.0, plan=None)
    svc.start()
    activate(svc)

    def boom(s: RigService) -> None:
        raise RuntimeError("boom")

    svc.call(lambda s: setattr(s, "_deadman", lambda now: boom(s)))
    assert wait(lambda: not svc.running)
    for name in ("reset", "pump_start"):
        with pytest.raises(CommandError) as ei:
            asyncio.run(svc.aexecute(name, Empty(), OP, "test"))
        assert ei.value.status == 503 and "boom" in ei.value.detail
    assert asyncio.run(svc.aexecute("estop", Empty(), OP, "test"))["accepted"]
    assert svc.program.state == "safe_stop"


def test_plans_are_prepared_off_the_rig_thread_and_capped(
    service: Callable[..., RigService],
) -> None:
    import dataclasses

    from jumboctl.hmi import CommandError
    from jumboctl.hmi._service import MAX_HOLES
    from jumboctl.plan import example_plan, plan_json_text

    svc = service(speed=1.0, plan="example")
    svc.start()
    activate(svc)
    ticks = svc.runtime.ticks
    plan, runner, view, _ = svc.parse_plan(plan_json_text(example_plan()).encode(), "json")
    assert svc.runtime.ticks > ticks  # the rig kept ticking while the plan was prepared
    svc.call(lambda s: s.install_plan(plan, runner, view, OP))
    assert svc.plan_view()["plan_id"] == plan.plan_id
    assert svc.program.state == "active"
    big = dataclasses.replace(
        plan, holes=[dataclasses.replace(plan.holes[0], hole_id=f"H{k}")
                     for k in range(MAX_HOLES + 1)],
    )  # fmt: skip
    with pytest.raises(CommandError) as ei:
        svc.parse_plan(plan_json_text(big).encode(), "json")
    assert ei.value.status == 422 and f"at most {MAX_HOLES}" in ei.value.detail
