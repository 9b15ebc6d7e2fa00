"""The runtime as a process: its CLI, its starter's death, a clean stop."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from jumboctl.runtime import RuntimeClient, RuntimeHandle, StatusBoard
from jumboctl.runtime._board import STATE_STOPPED

from .conftest import activate, wait

Factory = Callable[..., tuple[RuntimeHandle, RuntimeClient]]
CLI = [sys.executable, "-m", "jumboctl.cli.main", "runtime"]


def test_the_cli_reads_the_board_and_stops_the_rig(runtime: Factory) -> None:
    h, c = runtime(mode="process")
    assert h.pid != os.getpid()
    activate(c)
    out = subprocess.run([*CLI, "status", "--dir", str(h.run_dir), "--json"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    st = json.loads(out.stdout)
    assert st["running"] and st["state"] == "active" and st["pid"] == h.pid
    assert st["ticks"] > 0 and st["lateness_s"]["max"] >= st["lateness_s"]["p50"] >= 0.0
    assert st["control"]["holder"] == "cab"
    out = subprocess.run([*CLI, "estop", "--dir", str(h.run_dir)],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert wait(lambda: c.snapshot_data["state"] == "safe_stop", 10.0)
    bad = subprocess.run([*CLI, "status", "--dir", str(h.run_dir / "nowhere")],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert bad.returncode == 2 and bad.stderr.startswith("error:") and "nowhere" in bad.stderr
    out = subprocess.run([*CLI, "stop", "--dir", str(h.run_dir)],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert h.proc is not None and h.proc.wait(30) == 0
    b = StatusBoard.attach(h.run_dir / "board")
    assert b.counters()["state"] == STATE_STOPPED
    b.close()
    # the memory was closed cleanly: its last records are on disk
    assert any("shutdown asked by jumboctl runtime stop" in r["text"] for r in c.read_log(50))


def test_a_runtime_whose_starter_died_stops_the_rig_and_ends(tmp_path: Path) -> None:
    code = (
        "import sys, time\n"
        "from jumboctl.runtime import RuntimeConfig, start_runtime\n"
        "h = start_runtime(RuntimeConfig(plan=None, db=sys.argv[1]), sys.argv[2],\n"
        "                  orphan_grace=1.0)\n"
        "print(h.pid, flush=True)\n"
        "time.sleep(600)\n"
    )
    run_dir = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "o.db"), str(run_dir)],
                         stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert p.stdout is not None
    pid = int(p.stdout.readline())
    p.send_signal(signal.SIGKILL)  # the starter dies without a word
    p.wait(10)

    def gone() -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        # a zombie of a dead parent is reaped by init; read its state
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] == "Z"

    assert wait(gone, 60.0)
    b = StatusBoard.attach(run_dir / "board")
    assert b.counters()["state"] == STATE_STOPPED
    b.close()
    from jumboctl.rig import MemoryReader

    with MemoryReader(str(tmp_path / "o.db")) as rd:
        texts = [r["text"] for r in rd.query("events")]
    assert any("starter (pid" in t for t in texts)
    assert any("rig stopped" in t for t in texts)
