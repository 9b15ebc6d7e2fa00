"""A bounded WebSocket load on a loopback HMI: N viewers at a rate for a duration.

`load_test(url, clients=20, rate_hz=20, duration=30)` opens ``clients`` WebSocket viewers on
``url`` (loopback only: anything else is refused), each asking the server for ``rate_hz``
status messages, and records per client the messages received and the status latency of
each: receive wall time − the snapshot's ``t_wall`` (both this machine's clock: loopback).
Before and after, it reads /api/v1/diagnostics: the control loop's scan time, its lateness
against the tick schedule (the jitter) and the overrun count over the load. Returns a
JSON-able dict. Used by the load test (tests/hmi/test_load.py) and benchmarks/bench_hmi.py.
"""

from __future__ import annotations

import asyncio
import json
import time
import urllib.request
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from jumboctl.errors import ParameterError
from jumboctl.hmi._auth import is_loopback


def _get(url: str, token: str | None) -> Any:
    req = urllib.request.Request(url)
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


async def _client(ws_url: str, token: str | None, rate: float, t_end: float,
                  lat: list[float]) -> int:  # fmt: skip
    import websockets

    n = 0
    async with websockets.connect(ws_url, max_size=2**22, open_timeout=10) as ws:
        await ws.send(json.dumps({"type": "hello", "token": token, "rate_hz": rate}))
        welcome = json.loads(await ws.recv())
        if welcome.get("type") != "welcome":
            raise RuntimeError(f"no welcome: {welcome}")
        while True:
            left = t_end - time.time()
            if left <= 0:
                break
            try:
                msg = await asyncio.wait_for(ws.recv(), left)
            except TimeoutError:
                break
            now = time.time()
            m = json.loads(msg)
            if m.get("type") == "status":
                n += 1
                lat.append(now - m["t_wall"])
    return n


def load_test(
    url: str,
    *,
    clients: int = 20,
    rate_hz: float = 20.0,
    duration: float = 30.0,
    token: str | None = None,
) -> dict[str, Any]:
    """Run the load (module docstring); returns counts, latency percentiles and the loop's
    diagnostics over the load (s)."""
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise ParameterError("url", url, "http://HOST:PORT of a jumboctl HMI")
    if not is_loopback(parts.hostname):
        raise ParameterError("url", url, "a loopback address: the load test targets loopback only")
    if not (1 <= clients <= 200):
        raise ParameterError("clients", clients, "1..200")
    if not (1.0 <= rate_hz <= 50.0):
        raise ParameterError("rate_hz", rate_hz, "1..50 Hz")
    if not (0.5 <= duration <= 600.0):
        raise ParameterError("duration", duration, "0.5..600 s")
    base = f"{parts.scheme}://{parts.netloc}"
    ws_url = ("wss" if parts.scheme == "https" else "ws") + f"://{parts.netloc}/api/v1/ws"
    d0 = _get(f"{base}/api/v1/diagnostics", token)
    lats: list[list[float]] = [[] for _ in range(clients)]

    async def main() -> list[int]:
        t_end = time.time() + duration
        return await asyncio.gather(
            *(_client(ws_url, token, rate_hz, t_end, lats[k]) for k in range(clients))
        )

    w0 = time.perf_counter()
    counts = asyncio.run(main())
    wall = time.perf_counter() - w0
    d1 = _get(f"{base}/api/v1/diagnostics", token)
    n_load = max(1, min(4096, int(d1["ticks"]) - int(d0["ticks"])))
    d1 = _get(f"{base}/api/v1/diagnostics?last={n_load}", token)
    allv = np.concatenate([np.asarray(v) for v in lats]) if any(lats) else np.zeros(0)

    def pct(a: np.ndarray) -> dict[str, float] | None:
        if a.size == 0:
            return None
        return {f"p{q}": float(np.percentile(a, q)) for q in (50, 95, 99)} | {"max": float(a.max())}

    expected = rate_hz * duration
    return {
        "clients": clients, "rate_hz": rate_hz, "duration_s": duration, "wall_s": wall,
        "messages": {"min": int(min(counts)), "max": int(max(counts)),
                     "mean": float(np.mean(counts)), "expected_per_client": expected},
        "latency_s": pct(allv),
        "overruns_during": int(d1["overruns"]) - int(d0["overruns"]),
        "ticks_during": int(d1["ticks"]) - int(d0["ticks"]),
        "loop_after": d1,
    }  # fmt: skip


def big_plan_json(n: int = 500) -> bytes:
    """A plan as large as the HMI accepts, for load tests: the example plan's holes repeated
    to ``n`` (ids suffixed, collars and toes shifted 2 cm sideways per repetition), JSON."""
    from jumboctl.plan import example_plan, plan_json_text

    d = json.loads(plan_json_text(example_plan()))
    base = d["holes"]
    holes = []
    for k in range(n):
        h = dict(base[k % len(base)])
        r = k // len(base)
        h["id"] = h["name"] = f"{h['id']}-{k}"
        h["collar_m"] = [h["collar_m"][0], h["collar_m"][1] + 0.02 * r, h["collar_m"][2]]
        h["toe_m"] = [h["toe_m"][0], h["toe_m"][1] + 0.02 * r, h["toe_m"][2]]
        h["order"] = None
        holes.append(h)
    d["holes"] = holes
    d["plan_id"] = f"BIG-{n}"
    return json.dumps(d).encode()
