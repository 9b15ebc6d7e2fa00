"""The runtime process under load: lateness and overruns of the control loop in four
conditions, with and without SCHED_FIFO, and the e-stop latency during each attack.

Usage: .venv/bin/python benchmarks/bench_runtime.py [--json] [--seconds 15] [--rt 20,0]
       [--conditions idle,viewers,hog,attacks] [--ipc]

What is measured: `jumboctl serve` (the documented command: the HMI server, which starts the
runtime in a process of its own) on loopback, speed 1, the example plan, a token file; the rig
started (reset, pump start) and kept moving between two poses through the API. For each
--rt value (serve --rt-priority; 0 = normal scheduling), one after the other:

- idle: nothing else for S s;
- viewers: 20 WebSocket viewers at 20 Hz (jumboctl.hmi._load.load_test) for S s;
- hog: two busy processes (a bounded `while` loop each, one per core, at normal priority)
  for S s;
- attacks, one after another: 8 unauthenticated 50 MB POSTs; 140 idle TCP connections held
  for S/2 s; a 500-hole plan uploaded twice (JSON). During each, an operator's
  e-stop is sent on a fresh HTTP connection and its latency measured (request sent -> the
  answer, and -> the status showing SAFE_STOP); the rig is restarted after it.

Per condition, from the runtime's scan ring (GET /api/v1/diagnostics?last=N over that
window): lateness of each tick's start behind its due time (p50/p99/max), the scan time, and
the overruns counted in the window (ticks later than the watchdog's 60 ms). With --ipc: the
cost of the IPC parts (a snapshot read off the board; a command's round trip on the socket;
the same round trip over multiprocessing.Pipe for comparison). The load average is printed.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

TOKEN = "bench-operator-token-0123456789"


def _req(url: str, path: str, body: Any = None, *, method: str | None = None,
         raw: bytes | None = None, timeout: float = 30.0) -> Any:  # fmt: skip
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    req = urllib.request.Request(f"{url}api/v1/{path}", data=data,
                                 headers={"Content-Type": "application/json",
                                          "Authorization": f"Bearer {TOKEN}"},
                                 method=method or ("GET" if data is None else "POST"))  # fmt: skip
    with urllib.request.urlopen(req, timeout=timeout) as r:
        return json.loads(r.read())


def _start_rig(url: str) -> None:
    _req(url, "commands/reset", {})
    t_end = time.monotonic() + 30
    while _req(url, "status")["data"]["state"] == "safe_stop":
        if time.monotonic() > t_end:
            raise RuntimeError("the rig did not reset")
        time.sleep(0.05)
    _req(url, "commands/pump_start", {})
    while _req(url, "status")["data"]["state"] != "active":
        if time.monotonic() > t_end:
            raise RuntimeError("the rig did not start")
        time.sleep(0.05)


def _mover(url: str, stop: threading.Event) -> None:
    """Keep the boom moving between two poses (re-issued when a move ends or fails)."""
    q0 = _req(url, "status")["data"]["q_measured"]
    qb = list(q0)
    qb[0] += 0.15
    qb[1] += 0.10
    k = 0
    while not stop.is_set():
        with contextlib.suppress(Exception):
            d = _req(url, "status")["data"]
            if d["state"] == "active" and d["move"] is None:
                _req(url, "commands/move_joints", {"q": qb if k % 2 else q0, "mode": "sync"})
                k += 1
        stop.wait(0.2)


def _window(url: str, t0_ticks: int) -> dict[str, Any]:
    d0 = _req(url, "diagnostics?last=1")
    n = max(1, min(4096, d0["ticks"] - t0_ticks))
    d = _req(url, f"diagnostics?last={n}")
    return {"ticks": n, "lateness_s": d["lateness_s"], "scan_s": d["scan_s"],
            "overruns_total": d["overruns"], "scheduling": d["scheduling"]}  # fmt: skip


def _hog(seconds: float) -> list[subprocess.Popen[bytes]]:
    code = f"import time\nt=time.monotonic()+{seconds}\nwhile time.monotonic()<t: pass\n"
    return [subprocess.Popen([sys.executable, "-c", code]) for _ in range(os.cpu_count() or 2)]


def _big_post(host: str, port: int, n: int = 8, size: int = 50 * 2**20) -> None:
    chunk = b"[" * 65536
    for _ in range(n):
        with contextlib.suppress(OSError):
            s = socket.create_connection((host, port), timeout=10)
            s.sendall(f"POST /api/v1/commands/reset HTTP/1.1\r\nHost: {host}\r\n"
                      f"Content-Type: application/json\r\nContent-Length: {size}\r\n\r\n".encode())
            sent = 0
            with contextlib.suppress(OSError):
                while sent < size:
                    s.sendall(chunk)
                    sent += len(chunk)
            s.close()


def _idle_flood(host: str, port: int, n: int, hold: float) -> None:
    socks = []
    for _ in range(n):
        with contextlib.suppress(OSError):
            socks.append(socket.create_connection((host, port), timeout=5))
    time.sleep(hold)
    for s in socks:
        s.close()


def _plan_upload(url: str, n: int = 2) -> None:
    from jumboctl.hmi._load import big_plan_json

    data = big_plan_json(500)
    for _ in range(n):
        with contextlib.suppress(urllib.error.HTTPError, OSError):
            _req(url, "plan?format=json", raw=data, method="PUT", timeout=120)


def _estop_latency(url: str) -> dict[str, Any]:
    """An operator's e-stop on a fresh connection, re-sent until answered: the time to its
    answer (and the refusals before it), and to the status showing SAFE_STOP."""
    t0 = time.perf_counter()
    refused: list[int] = []
    t_ack = None
    while t_ack is None and time.perf_counter() - t0 < 60:
        try:
            _req(url, "commands/estop", {}, timeout=30)
            t_ack = time.perf_counter() - t0
        except urllib.error.HTTPError as exc:
            refused.append(exc.code)
        except OSError:
            refused.append(0)
    t_stop = None
    while t_stop is None and time.perf_counter() - t0 < 60:
        with contextlib.suppress(OSError):
            if _req(url, "status")["data"]["state"] == "safe_stop":
                t_stop = time.perf_counter() - t0
        time.sleep(0.005)
    return {"ack_s": t_ack, "safe_stop_s": t_stop, "refused": refused}


def _attack(url: str, host: str, port: int, name: str, fn: Any) -> dict[str, Any]:
    th = threading.Thread(target=fn, daemon=True)
    th.start()
    time.sleep(1.0)  # the attack under way
    lat = _estop_latency(url)
    th.join(120)
    time.sleep(1.0)
    _start_rig(url)
    return {"attack": name, **lat}


def _ipc_costs(run_dir: Path | None) -> dict[str, Any]:
    """Snapshot read and command round trip on a thread-mode runtime; Pipe for comparison."""
    import multiprocessing as mp

    from jumboctl.runtime import RuntimeConfig, start_runtime

    tmp = Path(tempfile.mkdtemp(prefix="bench_ipc_"))
    h = start_runtime(RuntimeConfig(plan=None, db=str(tmp / "x.db")), tmp / "run",
                      mode="process")  # fmt: skip
    c = h.client()
    who = {"name": "b", "role": "operator", "station": "cab"}
    try:
        t0 = time.perf_counter()
        n = 2000
        for _ in range(n):
            c.board._last_text = (-1, b"")  # force a copy of the text each time
            c.board.read()
        read_s = (time.perf_counter() - t0) / n
        size = len(c.board.read()[2])
        rts = []
        for _ in range(300):
            t = time.perf_counter()
            c.call({"op": "ping"}, key="t_rig")
            rts.append(time.perf_counter() - t)
        cmd = []
        for _ in range(100):
            t = time.perf_counter()
            c.execute("select_hole", {"hole_id": None}, who)
            cmd.append(time.perf_counter() - t)
    finally:
        c.close()
        h.stop()
    a, b = mp.Pipe()

    def echo(conn: Any) -> None:
        while True:
            m = conn.recv()
            if m is None:
                return
            conn.send(m)

    p = mp.get_context("fork").Process(target=echo, args=(b,))
    p.start()
    pipe = []
    for _ in range(300):
        t = time.perf_counter()
        a.send({"op": "ping"})
        a.recv()
        pipe.append(time.perf_counter() - t)
    a.send(None)
    p.join()
    return {"snapshot_read_s": read_s, "snapshot_bytes": size, "ping_rtt_s": _pct(rts),
            "command_rtt_s": _pct(cmd), "pipe_rtt_s": _pct(pipe),
            "note": "answered by the runtime in its idle time (20 ms period)"}  # fmt: skip


def _pct(v: list[float]) -> dict[str, float]:
    import numpy as np

    a = np.asarray(v)
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)),
            "max": float(a.max())}  # fmt: skip


def run_one(rt: int, seconds: float, conditions: list[str]) -> dict[str, Any]:
    from jumboctl.hmi._load import load_test

    tmp = Path(tempfile.mkdtemp(prefix="bench_rt_"))
    (tmp / "tokens.toml").write_text(
        f'[[token]]\nname = "bench"\nrole = "operator"\ntoken = "{TOKEN}"\n', encoding="utf-8")
    cmd = [sys.executable, "-m", "jumboctl.cli.main", "serve", "--port", "0", "--json",
           "--plan", "example", "--db", str(tmp / "hmi.db"), "--tokens", str(tmp / "tokens.toml"),
           "--rt-priority", str(rt)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    url = json.loads(proc.stdout.readline())["url"]
    host, port = url.split("//")[1].rstrip("/").rsplit(":", 1)
    stop = threading.Event()
    out: dict[str, Any] = {"rt_priority": rt}
    try:
        _start_rig(url)
        mover = threading.Thread(target=_mover, args=(url, stop), daemon=True)
        mover.start()
        for cond in conditions:
            ticks0 = _req(url, "diagnostics?last=1")["ticks"]
            ovr0 = _req(url, "diagnostics?last=1")["overruns"]
            extra: dict[str, Any] = {}
            if cond == "idle":
                time.sleep(seconds)
            elif cond == "viewers":
                res = load_test(url, clients=20, rate_hz=20.0, duration=seconds, token=TOKEN)
                extra = {"status_latency_s": res["latency_s"]}
            elif cond == "hog":
                procs = _hog(seconds)
                for p in procs:
                    p.wait()
            elif cond == "attacks":
                extra["estop"] = [
                    _attack(url, host, int(port), "50 MB POSTs",
                            lambda: _big_post(host, int(port))),
                    _attack(url, host, int(port), "140 idle connections",
                            lambda: _idle_flood(host, int(port), 140, seconds / 2)),
                    _attack(url, host, int(port), "500-hole plan upload",
                            lambda: _plan_upload(url)),
                ]  # fmt: skip
            w = _window(url, ticks0)
            w["overruns"] = w.pop("overruns_total") - ovr0
            out[cond] = {**w, **extra, "load_average": os.getloadavg()[0]}
    finally:
        stop.set()
        proc.terminate()
        proc.wait(30)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--rt", default="20,0", help="serve --rt-priority values, comma-separated")
    ap.add_argument("--conditions", default="idle,viewers,hog,attacks")
    ap.add_argument("--ipc", action="store_true", help="also the IPC parts' costs")
    a = ap.parse_args()
    conds = [c for c in a.conditions.split(",") if c]
    res = {"runs": [run_one(int(r), a.seconds, conds) for r in a.rt.split(",")],
           "cpus": os.cpu_count()}  # fmt: skip
    if a.ipc:
        res["ipc"] = _ipc_costs(None)
    if a.json:
        print(json.dumps(res, indent=1))
        return
    ms = 1e3
    for r in res["runs"]:
        print(f"--rt-priority {r['rt_priority']}:")
        for c in conds:
            d = r[c]
            lt, sc = d["lateness_s"], d["scan_s"]
            print(f"  {c:8s} lateness ms p50 {lt['p50'] * ms:6.2f} p99 {lt['p99'] * ms:6.2f} "
                  f"max {lt['max'] * ms:6.2f} | scan p99 {sc['p99'] * ms:5.2f} | overruns "
                  f"{d['overruns']} | {d['ticks']} ticks, load {d['load_average']:.1f}, "
                  f"{d['scheduling']}")  # fmt: skip
            for e in d.get("estop", []):
                ack = "never" if e["ack_s"] is None else f"{e['ack_s'] * ms:.0f} ms"
                seen = "never" if e["safe_stop_s"] is None else f"{e['safe_stop_s'] * ms:.0f} ms"
                print(f"           e-stop during {e['attack']}: answered {ack} (refused "
                      f"{len(e['refused'])}x), SAFE_STOP seen {seen}")  # fmt: skip
            if "status_latency_s" in d:
                s = d["status_latency_s"]
                print(f"           status latency ms p50 {s['p50'] * ms:.1f} "
                      f"p95 {s['p95'] * ms:.1f}")
    if "ipc" in res:
        i = res["ipc"]
        print(f"IPC: snapshot read {i['snapshot_read_s'] * 1e6:.1f} us ({i['snapshot_bytes']} B); "
              f"ping p50 {i['ping_rtt_s']['p50'] * ms:.2f} ms; command p50 "
              f"{i['command_rtt_s']['p50'] * ms:.2f} ms; "
              f"Pipe p50 {i['pipe_rtt_s']['p50'] * ms:.3f} ms")


if __name__ == "__main__":
    main()
