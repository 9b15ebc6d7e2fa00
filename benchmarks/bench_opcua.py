"""The OPC UA server under load: 20 subscribed clients at 10 Hz, and a method's round trip.

Usage: .venv/bin/python benchmarks/bench_opcua.py [--json] [--clients 20] [--seconds 15]
       [--rt-priority 20]

What is measured: `jumboctl opcua --plan example` (the documented command, real time, speed
1, Basic256Sha256 SignAndEncrypt, token-file users) runs in its own process on loopback, a
client of the rig's runtime, which it starts in a process of its own (jumboctl.runtime). This
process drives it with asyncua clients:

1. the rig is started (Reset, PumpStart) and kept moving between two holes (MoveToHole,
   re-issued when a move ends) for the whole run;
2. baseline, S s with one client: the runtime's tick lateness p99 and max and its scan time
   p99 over the last 10 s (the server's Diagnostics nodes) and the overruns counted;
3. round trip: 100 calls of the SelectHole method (validated, queued to the rig thread,
   acknowledged), paced at 10 per second (the command rate limit is 20/s), wall time per call;
4. load, S s: N more clients (in 4 worker processes, --workers: one Python process would be
   the bottleneck), each with one subscription at a 100 ms publishing interval on 26
   variables (every joint's position, velocity and valve command, the state, the move state);
   per client the notification messages per second (>= 10 is the target) and the data age on
   arrival (receive wall time - SourceTimestamp); the runtime's figures as in 2.
In 2 and 4 also the server process's CPU use (rig thread and OPC UA server, /proc).
The machine is shared (2 cores); the load average is printed with the result.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from asyncua import Client, ua
from asyncua.crypto.cert_gen import setup_self_signed_certificate
from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256
from cryptography.x509.oid import ExtendedKeyUsageOID

TOKEN = "bench-operator-token-0123456789"
RIG_NS = "urn:jumboctl:opcua:rig"
CLIENT_URI = "urn:jumboctl:bench:client"
JOINTS = ["rear_left", "rear_right", "extension", "rotation_motor", "tilt", "swing",
          "feed_extension", "drill_travel"]  # fmt: skip


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _client(url: str, tmp: Path) -> Client:
    c = Client(url, timeout=20)
    c.application_uri = CLIENT_URI
    await c.set_security(
        SecurityPolicyBasic256Sha256, str(tmp / "client_cert.der"), str(tmp / "client_key.pem"),
        server_certificate=str(tmp / "pki" / "server_cert.der"),
        mode=ua.MessageSecurityMode.SignAndEncrypt,
    )  # fmt: skip
    c.set_user("bench")
    c.set_password(TOKEN)
    await c.connect()
    return c


class _Counter:
    def __init__(self) -> None:
        self.messages: list[float] = []  # receive times of the publish responses
        self.ages: list[float] = []

    def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
        now = time.time()
        ts = data.monitored_item.Value.SourceTimestamp
        if ts is not None:
            self.ages.append(now - ts.timestamp())

    def status_change_notification(self, status: Any) -> None:
        pass

    def publish_callback(self, now: float) -> None:
        self.messages.append(now)


async def _diag(c: Client, ns: int) -> dict[str, float]:
    out = {}
    for name in ("LatenessP99", "LatenessMax", "ScanP99", "Overruns", "Ticks"):
        node = c.get_node(ua.NodeId(f"Jumbo.Diagnostics.{name}", ns))
        out[name] = float(await node.read_value())
    return out


async def _mover(c: Client, ns: int, stop: asyncio.Event) -> None:
    cmds = c.get_node(ua.NodeId("Jumbo.Commands", ns))
    mstate = c.get_node(ua.NodeId("Jumbo.Status.MoveState", ns))
    holes, k = ["CUT01", "CON05"], 0
    while not stop.is_set():
        if await mstate.read_value() != "running":
            await cmds.call_method(f"{ns}:MoveToHole", holes[k % 2], "sync")
            k += 1
        await asyncio.sleep(0.5)


def _cpu_s(pid: int) -> float:
    """CPU seconds (user + system) the process has used (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _pct(a: list[float]) -> dict[str, float] | None:
    if not a:
        return None
    v = np.asarray(a)
    return {"p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)),
            "p99": float(np.percentile(v, 99)), "max": float(v.max())}  # fmt: skip


def _count_publish_responses() -> None:
    """Make every client subscription tell its handler when a publish response arrives."""
    from asyncua.common.subscription import Subscription

    orig = Subscription.publish_callback

    async def counted(self: Subscription, publish_result: ua.PublishResult) -> None:
        h = getattr(self, "_handler", None)
        if isinstance(h, _Counter) and publish_result.NotificationMessage.NotificationData:
            h.publish_callback(time.time())
        await orig(self, publish_result)

    Subscription.publish_callback = counted  # type: ignore[method-assign]


_NODES = [f"Jumbo.Joints.{j}.{v}" for j in JOINTS for v in ("Position", "Velocity",
                                                           "ValveCommand")]  # fmt: skip
_NODES += ["Jumbo.Status.State", "Jumbo.Status.MoveState"]


async def _worker(url: str, tmp: Path, n: int) -> None:
    """n subscribed clients: 'ready' on stdout, then the load's duration on stdin, then the
    publish rates and data ages as one JSON line."""
    _count_publish_responses()
    clients = [await _client(url, tmp) for _ in range(n)]
    ns = await clients[0].get_namespace_index(RIG_NS)
    counters = []
    for c in clients:
        h = _Counter()
        sub = await c.create_subscription(100, h)
        await sub.subscribe_data_change([c.get_node(ua.NodeId(p, ns)) for p in _NODES])
        counters.append(h)
    print("ready", flush=True)
    loop = asyncio.get_running_loop()
    line = await loop.run_in_executor(None, sys.stdin.readline)
    duration = float(line)
    for h in counters:
        h.messages.clear()
        h.ages.clear()
    t0 = time.time()
    await asyncio.sleep(duration)
    t1 = time.time()
    rates = [len([t for t in h.messages if t0 <= t <= t1]) / (t1 - t0) for h in counters]
    ages = [a for h in counters for a in h.ages]
    for c in clients:
        await c.disconnect()
    print(json.dumps({"rates": rates, "ages": ages}), flush=True)


async def bench(
    url: str, tmp: Path, n_clients: int, seconds: float, rt_priority: int, pid: int,
    workers: int = 4,
) -> dict[str, Any]:
    op = await _client(url, tmp)
    ns = await op.get_namespace_index(RIG_NS)
    cmds = op.get_node(ua.NodeId("Jumbo.Commands", ns))
    assert (await cmds.call_method(f"{ns}:Reset"))[0]
    out = await cmds.call_method(f"{ns}:PumpStart")
    assert out[0], out
    state = op.get_node(ua.NodeId("Jumbo.Status.State", ns))
    t_end = time.monotonic() + 20
    while await state.read_value() != "active" and time.monotonic() < t_end:
        await asyncio.sleep(0.1)
    stop = asyncio.Event()
    mover = asyncio.create_task(_mover(op, ns, stop))
    # baseline
    d0 = await _diag(op, ns)
    c0, w0 = _cpu_s(pid), time.monotonic()
    await asyncio.sleep(max(seconds, 11.0))
    d1 = await _diag(op, ns)
    cpu_base = (_cpu_s(pid) - c0) / (time.monotonic() - w0)
    # method round trip
    rtt = []
    for _ in range(100):
        t0 = time.perf_counter()
        await cmds.call_method(f"{ns}:SelectHole", "CUT02")
        rtt.append(time.perf_counter() - t0)
        await asyncio.sleep(max(0.0, 0.1 - rtt[-1]))
    # load: the clients in worker processes (one Python process would be the bottleneck)
    per = [n_clients // workers + (1 if k < n_clients % workers else 0) for k in range(workers)]
    procs = [await asyncio.create_subprocess_exec(
        sys.executable, __file__, "--worker", str(n), "--url", url, "--tmp", str(tmp),
        stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.DEVNULL) for n in per if n > 0]  # fmt: skip
    for p in procs:  # every worker connected and subscribed
        assert p.stdout is not None
        line = await asyncio.wait_for(p.stdout.readline(), 120)
        assert line.strip() == b"ready", line
    await asyncio.sleep(1.0)
    d2 = await _diag(op, ns)
    c0, w0 = _cpu_s(pid), time.monotonic()
    load_s = max(seconds, 11.0)
    for p in procs:
        assert p.stdin is not None
        p.stdin.write(f"{load_s}\n".encode())
        await p.stdin.drain()
    await asyncio.sleep(load_s)
    cpu_load = (_cpu_s(pid) - c0) / (time.monotonic() - w0)
    d3 = await _diag(op, ns)
    rates: list[float] = []
    ages: list[float] = []
    for p in procs:
        out, _ = await p.communicate()
        r = json.loads(out.decode().strip().splitlines()[-1])
        rates += r["rates"]
        ages += r["ages"]
    stop.set()
    await mover
    await op.disconnect()
    nodes = _NODES
    return {
        "clients": n_clients, "workers": len(procs), "rt_priority": rt_priority,
        "seconds": max(seconds, 11.0),
        "items_per_client": len(nodes),
        "method_round_trip_s": _pct(rtt),
        "baseline": {"lateness_p99_s": d1["LatenessP99"], "lateness_max_s": d1["LatenessMax"],
                     "scan_p99_s": d1["ScanP99"], "overruns": d1["Overruns"] - d0["Overruns"],
                     "server_cpu": cpu_base},
        "load": {"lateness_p99_s": d3["LatenessP99"], "lateness_max_s": d3["LatenessMax"],
                 "scan_p99_s": d3["ScanP99"], "overruns": d3["Overruns"] - d2["Overruns"],
                 "server_cpu": cpu_load, "publish_hz_min": min(rates), "publish_hz_max": max(rates),
                 "data_age_s": _pct(ages)},
        "load_average": os.getloadavg(),
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--rt-priority", type=int, default=0, help="the rig thread under SCHED_FIFO")
    ap.add_argument("--workers", type=int, default=4, help="client processes")
    ap.add_argument("--worker", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--url", default="", help=argparse.SUPPRESS)
    ap.add_argument("--tmp", default="", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        asyncio.run(_worker(args.url, Path(args.tmp), args.worker))
        return
    with tempfile.TemporaryDirectory(prefix="bench-opcua-") as t:
        tmp = Path(t)
        (tmp / "tokens.toml").write_text(
            f'[[token]]\nname = "bench"\nrole = "operator"\ntoken = "{TOKEN}"\n'
        )
        asyncio.run(setup_self_signed_certificate(
            tmp / "client_key.pem", tmp / "client_cert.der", CLIENT_URI, "localhost",
            [ExtendedKeyUsageOID.CLIENT_AUTH], {"organizationName": "jumboctl bench"},
        ))  # fmt: skip
        port = _free_port()
        cmd = [sys.executable, "-m", "jumboctl.cli.main", "opcua", "--port", str(port),
               "--pki", str(tmp / "pki"), "--db", str(tmp / "b.db"), "--tokens",
               str(tmp / "tokens.toml"), "--json",
               "--rt-priority", str(args.rt_priority)]  # fmt: skip
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
        try:
            line = proc.stdout.readline() if proc.stdout else ""
            if not line:
                raise SystemExit("the OPC UA server did not start")
            url = json.loads(line)["endpoint"]
            res = asyncio.run(bench(url, tmp, args.clients, args.seconds, args.rt_priority,
                                    proc.pid, args.workers))  # fmt: skip
        finally:
            proc.terminate()
            proc.wait(20)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    rt = res["method_round_trip_s"]
    b, lo = res["baseline"], res["load"]
    print(f"method round trip (SelectHole, 100 calls): p50 {rt['p50'] * 1e3:.1f} ms, "
          f"p95 {rt['p95'] * 1e3:.1f} ms, max {rt['max'] * 1e3:.1f} ms")
    print(f"{res['clients']} clients x {res['items_per_client']} items at 100 ms: publish "
          f"{lo['publish_hz_min']:.1f}-{lo['publish_hz_max']:.1f} Hz per client, data age p95 "
          f"{lo['data_age_s']['p95'] * 1e3:.0f} ms")
    for name, d in (("no clients", b), (f"{res['clients']} clients", lo)):
        print(f"runtime, {name}: lateness p99 {d['lateness_p99_s'] * 1e3:.2f} ms, max "
              f"{d['lateness_max_s'] * 1e3:.1f} ms, scan p99 {d['scan_p99_s'] * 1e3:.2f} ms, "
              f"overruns {d['overruns']:.0f}; server process CPU {d['server_cpu'] * 100:.0f} %")
    print(f"load average {res['load_average']}")


if __name__ == "__main__":
    main()
