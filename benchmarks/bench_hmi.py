"""The HMI under load: status latency to the clients and the control loop's period and jitter.

Usage: .venv/bin/python benchmarks/bench_hmi.py [--json] [--clients 20] [--rate 20] [--seconds 30]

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
The machine is shared (2 cores); the load average is printed with the result.
"""

from __future__ import annotations

import argparse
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rt-priority", type=int, default=0, help="serve --rt-priority")
    ap.add_argument("--browser", action="store_true", help="also the page in chromium")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_hmi_"))
    cmd = [sys.executable, "-m", "jumboctl.cli.main", "serve", "--port", "0", "--json",
           "--plan", "none", "--db", str(tmp / "hmi.db"),
           "--rt-priority", str(a.rt_priority)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    url = json.loads(proc.stdout.readline())["url"]
    stop = threading.Event()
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
