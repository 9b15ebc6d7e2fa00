"""The HMI under load: status latency to the clients and the control loop's period and jitter.

Usage: .venv/bin/python benchmarks/bench_hmi.py [--json] [--clients 20] [--rate 20] [--seconds 30]
       .venv/bin/python benchmarks/bench_hmi.py --attacks [--seconds 8] [--json]

What is measured: `jumboctl serve --plan none` (the documented command, real time, speed 1)
runs in its own process on loopback; the rig is started (reset, pump start) and keeps moving
between two poses through the API (move_joints, sync, re-issued when a move ends) while
`jumboctl.hmi._load.load_test` opens N WebSocket viewers at R Hz for S s (in this process,
asyncio). Reported:

- status latency: receive wall time − the snapshot's t_wall, over every message of every
  client (p50/p95/p99/max); the target is p95 <= 100 ms (issue 10);
- messages per client (min/max against R·S): nobody starved;
- the control loop over the load window, from the server's /api/v1/diagnostics: scan time
  per 20 ms tick (program + plant + the status snapshot, without the wait), lateness of each
  tick's start against its schedule (the jitter), overruns (ticks later than the watchdog's
  60 ms: none may occur);
- the same loop without clients (baseline, the first S/3 s before the load);
- with --browser: the operator page open in Debian's chromium (Playwright, headless) during the
  load, and the status latency measured in the page: Date.now() at the page's WebSocket message
  event − t_wall (a wrapper around the page's WebSocket, installed before the page loads).

With --attacks (issue 19): the same server, and the e-stop latency from an HTTP client during
each attack in turn, S s each: the rig is reset, then `POST /api/v1/commands/estop` is sent
on a fresh connection (as a panic button would) and timed until its answer (the answer comes
once the rig thread has taken the e-stop), then the same on the e-stop's own port (serve
--estop-port), then one over a WebSocket opened before the attacks (the page's path); the
rig reset before each; repeated every 0.25 s. Attacks:
- post_50MB: an unauthenticated 50 MB POST, sent as fast as loopback takes it, again and again;
- ws_12MB: a WebSocket (hello as the anonymous client) then one 12 MB message, again and again;
- idle_140 (the issue's) and idle_600: TCP connections that send nothing, each re-opened as
  soon as the server closes it (600: beyond the 256 idle connections kept, a churn of
  connects the server must accept and close);
- slowloris_300: 300 connections that send a header line every second, never the end;
- ws_150: 150 WebSockets streaming status at 20 Hz (the limit is 128: the rest refused).
Reported per attack: e-stop latency p50/max over the tries and how many were answered (the
target is <= 0.5 s), the control loop's overruns during the attack, and what the server made
of the attack (refused/closed). The baseline is the same without an attack.
The machine is shared (2 cores); the load average is printed with the result.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

from jumboctl.hmi._load import load_test


def _req(url: str, path: str, body: dict[str, Any] | None = None) -> Any:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"{url}api/v1/{path}", data=data,
                                 headers={"Content-Type": "application/json"},
                                 method="GET" if body is None else "POST")  # fmt: skip
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def _mover(url: str, stop: threading.Event) -> None:
    """Keep the boom moving between two poses (a move re-issued when the last one ends)."""
    q0 = _req(url, "status")["data"]["q_measured"]
    qa = list(q0)
    qb = list(q0)
    qb[0] += 0.15
    qb[1] += 0.10
    qb[4] -= 0.1
    k = 0
    while not stop.is_set():
        d = _req(url, "status")["data"]
        if d["move"] is None or d["move"]["state"] != "running":
            _req(url, "commands/move_joints", {"q": qb if k % 2 == 0 else qa, "mode": "sync"})
            k += 1
        stop.wait(0.5)


_HOOK = """
(() => {
  const W = window.WebSocket;
  window.__lat = [];
  window.WebSocket = class extends W {  // the page's own socket, with a listener added
    constructor(u, p) {
      super(u, p);
      this.addEventListener("message", (e) => {
        try {
          const m = JSON.parse(e.data);
          if (m.type === "status") window.__lat.push(Date.now() / 1000 - m.t_wall);
        } catch (_) {}
      });
    }
  };
})();
"""


def _page(url: str, seconds: float, out: list[float]) -> None:
    """The operator page in headless chromium for ``seconds``; its status latencies into out."""
    from playwright.sync_api import sync_playwright

    args = [
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ]
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path="/usr/bin/chromium", args=args)
        page = b.new_page(viewport={"width": 1280, "height": 800})
        page.add_init_script(_HOOK)
        page.goto(url)
        page.wait_for_timeout(seconds * 1000)
        out.extend(page.evaluate("window.__lat"))
        b.close()


def _pct(v: list[float]) -> dict[str, float] | None:
    import numpy as np

    if not v:
        return None
    a = np.asarray(v[20:] if len(v) > 40 else v)  # without the page's first second
    return {
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "n": int(a.size),
    }


class _Attack:
    """One attack of --attacks, on threads until stop() (module docstring)."""

    def __init__(self, name: str, url: str) -> None:
        self.name = name
        self.url = url
        self.host, port = url.removeprefix("http://").rstrip("/").split(":")
        self.port = int(port)
        self.stop_ev = threading.Event()
        self.threads: list[threading.Thread] = []
        self.refused = 0  # the server refused or closed what the attack sent
        self.lock = threading.Lock()

    def count(self) -> None:
        with self.lock:
            self.refused += 1

    def start(self) -> None:
        run = getattr(self, f"_{self.name.split('_')[0]}_{self.name.split('_')[1]}")
        n = {"post_50MB": 2, "ws_12MB": 2}.get(self.name, 1)
        for _ in range(n):
            th = threading.Thread(target=run, daemon=True)
            th.start()
            self.threads.append(th)

    def stop(self) -> None:
        self.stop_ev.set()
        for th in self.threads:
            th.join(30)

    def _sock(self) -> Any:
        import socket

        return socket.create_connection((self.host, self.port), timeout=10)

    def _post_50MB(self) -> None:
        chunk = b"[" * 2**20
        while not self.stop_ev.is_set():
            try:
                with self._sock() as c:
                    c.sendall(b"POST /api/v1/commands/reset HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                              b"Authorization: Bearer not-a-valid-token-at-all\r\n"
                              b"Content-Length: %d\r\n\r\n" % (50 * 2**20))  # fmt: skip
                    for _ in range(50):
                        c.sendall(chunk)
                    c.recv(100)
            except OSError:
                self.count()  # answered 401 and closed before the body was in

    def _ws_12MB(self) -> None:
        from websockets.sync.client import connect

        msg = "[" * (12 * 2**20)
        ws_url = f"ws://{self.host}:{self.port}/api/v1/ws"
        while not self.stop_ev.is_set():
            try:
                with connect(ws_url, open_timeout=10, max_size=None) as ws:
                    ws.send(json.dumps({"type": "hello", "token": None}))
                    ws.recv(10)
                    ws.send(msg)
                    while True:
                        ws.recv(10)
            except Exception:  # closed by the server (1009) or refused
                self.count()

    def _idle_600(self) -> None:
        self._hold(600, b"")

    def _idle_140(self) -> None:
        self._hold(140, b"")

    def _slowloris_300(self) -> None:
        self._hold(300, b"GET /api/v1/status HTTP/1.1\r\n")

    def _hold(self, n: int, first: bytes) -> None:
        import select

        socks: list[Any] = []
        while not self.stop_ev.is_set():
            while len(socks) < n:
                try:
                    c = self._sock()
                    if first:
                        c.sendall(first)
                    socks.append(c)
                except OSError:
                    self.count()
                    break
            r, _, _ = select.select(socks, [], [], 1.0)
            for c in r:  # readable: closed by the server (deadline or the oldest idle)
                socks.remove(c)
                c.close()
                self.count()
            if first:
                for c in list(socks):
                    try:
                        c.sendall(b"X-Pad: 1\r\n")
                    except OSError:
                        socks.remove(c)
                        self.count()
        for c in socks:
            c.close()

    def _ws_150(self) -> None:
        from websockets.sync.client import connect

        ws_url = f"ws://{self.host}:{self.port}/api/v1/ws"
        conns = []
        for _ in range(150):
            try:
                ws = connect(ws_url, open_timeout=10, legacy=True)
                ws.send(json.dumps({"type": "hello", "token": None}))
                conns.append(ws)
            except Exception:  # 503 beyond the limit
                self.count()

        def read(ws: Any) -> None:
            with contextlib.suppress(Exception):
                while not self.stop_ev.is_set():
                    ws.recv(5)

        readers = [threading.Thread(target=read, args=(ws,), daemon=True) for ws in conns]
        for th in readers:
            th.start()
        self.stop_ev.wait()
        for ws in conns:
            with contextlib.suppress(Exception):
                ws.close()
        for th in readers:
            th.join(10)


def _post(url: str) -> Any:
    req = urllib.request.Request(url, data=b"{}", method="POST",
                                 headers={"Content-Type": "application/json"})  # fmt: skip
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def _estop_trials(url: str, seconds: float, ws: Any, estop_url: str) -> dict[str, Any]:
    """E-stop latency over ``seconds``: reset, then a timed e-stop over HTTP on a fresh
    connection, then (reset again) one over the WebSocket ``ws`` opened before the attack
    (the page's path); every 0.25 s."""
    import numpy as np

    lat: list[float] = []
    wlat: list[float] = []
    plat: list[float] = []
    failed = 0
    k = 0
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        with contextlib.suppress(Exception):
            _req(url, "commands/reset", {})
        t0 = time.monotonic()
        try:
            ack = _req(url, "commands/estop", {})
            if ack.get("accepted"):
                lat.append(time.monotonic() - t0)
            else:
                failed += 1
        except Exception:
            failed += 1
        with contextlib.suppress(Exception):
            _req(url, "commands/reset", {})
        t0 = time.monotonic()
        with contextlib.suppress(Exception):
            if _post(estop_url).get("accepted"):
                plat.append(time.monotonic() - t0)
        with contextlib.suppress(Exception):
            _req(url, "commands/reset", {})
        k += 1
        t0 = time.monotonic()
        ws.send(json.dumps({"type": "command", "id": k, "name": "estop", "args": {}}))
        while True:
            m = json.loads(ws.recv(10))
            if m.get("id") == k:
                wlat.append(time.monotonic() - t0)
                break
        time.sleep(0.25)

    def pct(v: list[float]) -> dict[str, float]:
        a = np.asarray(v) if v else np.asarray([np.nan])
        return {"p50_s": float(np.median(a)), "max_s": float(a.max()), "n": len(v)}

    return {"tries": len(lat) + failed, "answered": len(lat), "http": pct(lat),
            "estop_port": pct(plat), "websocket": pct(wlat)}  # fmt: skip


ATTACKS = ("post_50MB", "ws_12MB", "idle_140", "idle_600", "slowloris_300", "ws_150")


def _attacks(url: str, seconds: float, only: list[str], estop_url: str) -> list[dict[str, Any]]:
    from websockets.sync.client import connect

    out = []
    with connect(url.replace("http://", "ws://") + "api/v1/ws") as ws:
        ws.send(json.dumps({"type": "hello", "token": None, "rate_hz": 1}))
        ws.recv(10)
        for name in ("baseline", *only):
            before = _req(url, "diagnostics")
            att = None if name == "baseline" else _Attack(name, url)
            if att is not None:
                att.start()
                time.sleep(1.0)  # the attack under way
            res = _estop_trials(url, seconds, ws, estop_url)
            if att is not None:
                att.stop()
            after = _req(url, "diagnostics")
            res.update(attack=name, overruns=after["overruns"] - before["overruns"],
                       refused_by_server=None if att is None else att.refused)  # fmt: skip
            out.append(res)
            time.sleep(1.0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rt-priority", type=int, default=0, help="serve --rt-priority")
    ap.add_argument("--browser", action="store_true", help="also the page in chromium")
    ap.add_argument("--attacks", action="store_true", help="e-stop latency during attacks")
    ap.add_argument("--only", action="append", choices=ATTACKS, help="this attack (repeatable)")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_hmi_"))
    cmd = [sys.executable, "-m", "jumboctl.cli.main", "serve", "--port", "0", "--json",
           "--plan", "none", "--db", str(tmp / "hmi.db"),
           "--rt-priority", str(a.rt_priority)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    ready = json.loads(proc.stdout.readline())
    url = ready["url"]
    stop = threading.Event()
    if a.attacks:
        try:
            rows = _attacks(url, a.seconds, a.only or list(ATTACKS), ready["estop_url"])
        finally:
            proc.terminate()
            proc.wait(20)
        la = os.getloadavg()
        if a.json:
            print(json.dumps({"attacks": rows, "seconds": a.seconds, "load_average": la},
                             indent=1))  # fmt: skip
            return
        print(f"e-stop latency (p50/max) during each attack, {a.seconds:g} s each "
              f"(load average {la[0]:.2f}; target <= 500 ms)")  # fmt: skip
        for r in rows:
            cells = []
            for key, label in (("http", "HTTP"), ("estop_port", "e-stop port"),
                               ("websocket", "open WebSocket")):  # fmt: skip
                v = r[key]
                cells.append(f"{label} {v['p50_s'] * 1e3:5.1f}/{v['max_s'] * 1e3:5.1f} ms")
            print(f"  {r['attack']:14s} " + " | ".join(cells)
                  + f" | HTTP answered {r['answered']}/{r['tries']} | overruns {r['overruns']}"
                  f" | refused/closed {r['refused_by_server']}")  # fmt: skip
        return
    try:
        _req(url, "commands/reset", {})
        _req(url, "commands/pump_start", {})
        t_end = time.monotonic() + 20
        while _req(url, "status")["data"]["state"] != "active":
            if time.monotonic() > t_end:
                raise RuntimeError("the rig did not start")
            time.sleep(0.1)
        mover = threading.Thread(target=_mover, args=(url, stop), daemon=True)
        mover.start()
        base_s = max(2.0, a.seconds / 3)
        time.sleep(base_s)
        base = _req(url, f"diagnostics?last={int(base_s / 0.02 * 0.9)}")
        page_lat: list[float] = []
        browser = None
        if a.browser:
            browser = threading.Thread(target=_page, args=(url, a.seconds, page_lat), daemon=True)
            browser.start()
        res = load_test(url, clients=a.clients, rate_hz=a.rate, duration=a.seconds)
        if browser is not None:
            browser.join(a.seconds + 60)
        final = _req(url, "status")["data"]
    finally:
        stop.set()
        proc.terminate()
        proc.wait(20)
    out = {
        "clients": a.clients, "rate_hz": a.rate, "seconds": a.seconds,
        "latency_s": res["latency_s"], "messages": res["messages"],
        "loop_under_load": {k: res["loop_after"][k] for k in ("scan_s", "lateness_s", "window")},
        "overruns_during": res["overruns_during"],
        "loop_baseline": {k: base[k] for k in ("scan_s", "lateness_s", "window")},
        "period_s": base["period_s"], "rig_state_after": final["state"],
        "scheduling": base["scheduling"],
        "page_latency_s": _pct(page_lat) if a.browser else None,
        "load_average": os.getloadavg(),
    }  # fmt: skip
    if a.json:
        print(json.dumps(out, indent=1))
        return
    ms = 1e3
    la = res["latency_s"]
    print(f"{a.clients} viewers at {a.rate:g} Hz for {a.seconds:g} s on loopback "
          f"(load average {out['load_average'][0]:.2f})")  # fmt: skip
    print(
        f"status latency ms: p50 {la['p50'] * ms:.1f}  p95 {la['p95'] * ms:.1f}  "
        f"p99 {la['p99'] * ms:.1f}  max {la['max'] * ms:.1f}   (target p95 <= 100)"
    )
    m = res["messages"]
    print(f"messages per client: min {m['min']} max {m['max']} of {m['expected_per_client']:g}")
    for name, d in (("baseline", base), ("under load", res["loop_after"])):
        sc, lt = d["scan_s"], d["lateness_s"]
        print(f"loop {name:10s}: scan ms p50 {sc['p50'] * ms:.2f} p99 {sc['p99'] * ms:.2f} "
              f"max {sc['max'] * ms:.2f} | lateness ms p50 {lt['p50'] * ms:.2f} "
              f"p99 {lt['p99'] * ms:.2f} max {lt['max'] * ms:.2f} (period "
              f"{base['period_s'] * ms:.0f} ms, {d['window']} ticks)")  # fmt: skip
    pl = out["page_latency_s"]
    if pl:
        print(f"in the page (chromium): p50 {pl['p50'] * ms:.1f}  p95 {pl['p95'] * ms:.1f}  "
              f"p99 {pl['p99'] * ms:.1f}  max {pl['max'] * ms:.1f} ms ({pl['n']} messages)")
    print(
        f"overruns during the load: {res['overruns_during']}; rig {final['state']}; "
        f"rig thread {base['scheduling']}"
    )


if __name__ == "__main__":
    main()
