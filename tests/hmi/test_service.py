"""The HMI's rig service: a client of the runtime (thread or process), its configuration."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from jumboctl.errors import ParameterError
from jumboctl.hmi import HMIConfig, Identity, RigService, Role
from jumboctl.hmi._commands import Empty, Jog, Operation

from .conftest import wait

OP = Identity("test", Role.OPERATOR, "cab")


def run(svc: RigService, name: str, args: object = None) -> dict[str, object]:
    return asyncio.run(svc.aexecute(name, args or Empty(), OP, "test"))


def activate(svc: RigService) -> None:
    assert run(svc, "reset")["accepted"]
    assert wait(lambda: svc.snapshot_data["state"] != "safe_stop", 10.0)
    assert run(svc, "pump_start")["accepted"]
    assert wait(lambda: svc.snapshot_data["state"] == "active"), svc.diagnostics()


def test_config_limits_name_the_key() -> None:
    for kw, key in [({"speed": 0.0}, "speed"), ({"speed": 100.0}, "speed"),
                    ({"port": 70000}, "port"), ({"deadman": 0.0}, "deadman"),
                    ({"anonymous": "root"}, "anonymous"), ({"bus": "can0"}, "bus"),
                    ({"rt_priority": 120}, "rt_priority"), ({"db": None}, "db"),
                    ({"deadman": 5.0, "speed": 20.0}, "deadman"),
                    ({"runtime_mode": "fiber"}, "runtime_mode"), ({"cpus": (99,)}, "cpus"),
                    ({"control_timeout": 0.0}, "control_timeout"),
                    ({"drill_model": "fast"}, "drill_model"),
                    ({"drill_time_scale": 0.1}, "drill_time_scale"),  # on the rig: 1 only
                    ({"drill_time_scale": 0.0, "drill_model": "side"},
                     "drill_time_scale")]:  # fmt: skip
        with pytest.raises(ParameterError) as ei:
            HMIConfig(**kw)
        assert ei.value.key == key
    side = HMIConfig(drill_time_scale=0.1, drill_model="side").runtime_config()
    assert side.drill_model == "side" and side.drill_time_scale == 0.1


def test_the_runtime_process_runs_in_real_time_and_publishes(
    service: Callable[..., RigService],
) -> None:
    svc = service(speed=4.0, plan=None, runtime_mode="process")
    svc.start()
    assert svc.host is None and svc.handle.pid != os.getpid()  # another process
    d0, w0, s0 = svc.diagnostics(), time.perf_counter(), svc.seq
    time.sleep(1.0)
    d1, w1 = svc.diagnostics(), time.perf_counter()
    ratio = (d1["rig_time_s"] - d0["rig_time_s"]) / (w1 - w0)
    assert 2.0 < ratio < 4.5  # paced at speed 4 (loose: a shared machine may lag)
    assert svc.seq > s0 + 10
    assert d1["ticks"] > d0["ticks"] and d1["scan_s"]["p50"] > 0.0
    assert d1["period_s"] == pytest.approx(0.005)
    assert d1["runtime"]["pid"] == svc.handle.pid


def test_the_rig_outlives_a_client_process_that_dies(
    service: Callable[..., RigService], tmp_path: Path
) -> None:
    """A client killed mid-jog (SIGKILL: no goodbye): the runtime stops its jog and goes on."""
    svc = service(speed=2.0, plan=None, runtime_mode="process")
    svc.start()
    activate(svc)
    assert run(svc, "operation", Operation(mode="manual"))["accepted"]
    assert run(svc, "control_release")["accepted"]  # the killed client takes control
    code = (
        "import sys, time\n"
        "from jumboctl.runtime import RuntimeClient\n"
        "c = RuntimeClient(sys.argv[1])\n"
        "who = {'name': 'doomed', 'role': 'operator', 'station': 'remote'}\n"
        "print(c.execute('jog', {'actuator': 'tilt', 'lever': 0.3}, who, 'ws-1'), flush=True)\n"
        "time.sleep(60)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code, str(svc.handle.run_dir)],
                         stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert "'accepted': True" in (p.stdout.readline() if p.stdout else "")
    assert wait(lambda: "tilt" in svc.snapshot_data["jog"], 10.0)
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    assert wait(lambda: "tilt" not in svc.snapshot_data["jog"], 10.0)
    t0 = svc.diagnostics()["rig_time_s"]
    assert wait(lambda: svc.diagnostics()["rig_time_s"] > t0 + 0.5, 10.0)  # still ticking
    assert svc.running


def test_the_rig_over_the_virtual_canopen_bus(service: Callable[..., RigService]) -> None:
    # the bus path is Python (threads of python-can and canopen): a process of its own
    svc = service(speed=0.5, plan=None, bus="virtual", runtime_mode="process")
    svc.start()
    if svc.cfg.rt_priority > 1:  # the bus's threads share the loop's GIL: real-time too
        assert wait(lambda: "bus threads" in (svc.snapshot_data.get("runtime") or {}), 10.0)
        bt = svc.snapshot_data["runtime"]["bus threads"]
        assert bt.startswith(f"SCHED_FIFO {svc.cfg.rt_priority - 1} (") and "refused" not in bt
    for _ in range(2):  # a start-up scan overrun (seen once in CI) trips the watchdog, as it
        run(svc, "reset")  # must: then the operator's reset + pump start once more
        assert wait(lambda: svc.snapshot_data["state"] != "safe_stop", 10.0)
        assert run(svc, "pump_start")["accepted"]
        if wait(lambda: svc.snapshot_data["state"] == "active"):
            break
    assert svc.snapshot_data["state"] == "active", svc.diagnostics()
    n_over = svc.diagnostics()["overruns"]
    assert run(svc, "operation", Operation(mode="manual"))["accepted"]

    def x_swing() -> float:
        return next(j["x_m"] for j in svc.snapshot_data["joints"] if j["name"] == "swing")

    x0 = x_swing()
    for _ in range(8):  # a held jog: refreshed every 0.1 s
        assert run(svc, "jog", Jog(actuator="swing", lever=1.0))["accepted"]
        time.sleep(0.1)
    assert wait(lambda: abs(x_swing() - x0) > 5e-3)
    assert wait(lambda: not svc.snapshot_data["jog"], 5.0)  # released: the dead-man stops it
    assert svc.diagnostics()["overruns"] == n_over  # none while the rig ran over the bus


def test_an_estop_is_taken_when_the_command_path_is_gone(
    service: Callable[..., RigService],
) -> None:
    """The command connection closed under the HMI: its e-stop still reaches the rig (the
    board's word), and the answer says so."""
    svc = service(speed=2.0, plan=None)
    svc.start()
    activate(svc)
    svc.client.sock.shutdown(socket.SHUT_RDWR)  # the command socket is gone, not the board
    assert wait(lambda: svc.client._lost is not None, 5.0)
    ack = run(svc, "estop")
    assert ack["accepted"] and "board" in ack["reason"]
    assert wait(lambda: svc.snapshot_data["state"] == "safe_stop", 10.0)
