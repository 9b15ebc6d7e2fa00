"""Load: 20 WebSocket viewers at 20 Hz for 30 s on loopback (issue 10), on `jumboctl serve`
(the server and its runtime, each a process of its own), the rig active and moving, and a CPU
hog on every core beside them (issue 19: a busy machine must not stop the rig). Asserts that
no client is starved and that the control loop kept its schedule (its watchdog, which trips
on a scan overrun, never did); the latency and jitter figures are reported by
benchmarks/bench_hmi.py and benchmarks/bench_runtime.py, not asserted here."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest

from jumboctl.errors import ParameterError
from jumboctl.hmi._load import load_test


def _post(url: str, name: str, body: dict[str, Any] | None = None) -> dict[str, Any]:
    req = urllib.request.Request(
        f"{url}api/v1/commands/{name}", data=json.dumps(body or {}).encode(),
        headers={"Content-Type": "application/json"}, method="POST",
    )  # fmt: skip
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def _get(url: str, path: str) -> dict[str, Any]:
    with urllib.request.urlopen(f"{url}api/v1/{path}", timeout=10) as r:
        return json.loads(r.read())


def start_serve(tmp: Path, *extra: str) -> tuple[subprocess.Popen[str], str]:
    """`jumboctl serve --port 0 --json` in a subprocess; returns it and its URL."""
    cmd = [sys.executable, "-m", "jumboctl.cli.main", "serve", "--port", "0", "--json",
           "--plan", "none", "--db", str(tmp / "hmi.db"), "--cab", *extra]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if not line:
        proc.kill()
        raise RuntimeError(f"serve did not start: {proc.stderr.read() if proc.stderr else ''}")
    return proc, json.loads(line)["url"]


def test_twenty_viewers_at_20_hz_for_30_s(tmp_path: Path) -> None:
    # the rig thread under SCHED_FIFO where allowed (root, as in CI): the documented set-up of
    # a rig PC (README); without it, other processes on this shared 2-core machine can delay a
    # tick past the watchdog, which is the OS's doing, not the HMI's
    rt = ["--rt-priority", "20"] if os.geteuid() == 0 else []
    proc, url = start_serve(tmp_path, *rt)
    try:
        assert _post(url, "reset")["accepted"]
        assert _post(url, "pump_start")["accepted"]
        t_end = time.monotonic() + 20
        while _get(url, "status")["data"]["state"] != "active":
            assert time.monotonic() < t_end
            time.sleep(0.1)
        q = _get(url, "status")["data"]["q_measured"]
        q[0] += 0.15
        q[1] += 0.10
        ack = _post(url, "move_joints", {"q": q, "mode": "sync"})
        assert ack["accepted"], ack
        # a busy loop per core, bounded (35 s) and killed at the end whatever happens
        hog = "import time\nt = time.monotonic() + 35\nwhile time.monotonic() < t: pass\n"
        hogs = [subprocess.Popen([sys.executable, "-c", hog]) for _ in range(os.cpu_count() or 2)]
        try:
            res = load_test(url, clients=20, rate_hz=20.0, duration=30.0)
        finally:
            for h in hogs:
                h.kill()
                h.wait(10)
        st = _get(url, "status")["data"]
    finally:
        proc.terminate()
        proc.wait(20)
    expected = res["messages"]["expected_per_client"]
    # nobody starved: the server and the 20 clients share the cores with the hogs at normal
    # priority, so each client gets at least half its stream (benchmarks/bench_hmi.py measures
    # the stream without the hogs); the rig's loop, under SCHED_FIFO, must not notice at all
    assert res["messages"]["min"] >= 0.5 * expected, res["messages"]
    assert res["messages"]["max"] <= 1.05 * expected + 2  # and nobody flooded
    assert res["overruns_during"] == 0, res["loop_after"]
    assert st["state"] == "active", st["state_reason"]  # the watchdog never tripped
    assert not [a for a in st["alarms"] if a["code"] == "WATCHDOG"]
    assert res["ticks_during"] >= 0.9 * 30.0 / 0.02  # the loop ran at its period
    print(json.dumps({k: res[k] for k in ("messages", "latency_s")}))


def test_the_load_targets_loopback_only() -> None:
    with pytest.raises(ParameterError, match="loopback"):
        load_test("http://192.0.2.10:8750/", clients=1, duration=1.0)
    with pytest.raises(ParameterError, match="clients"):
        load_test("http://127.0.0.1:8750/", clients=500, duration=1.0)
