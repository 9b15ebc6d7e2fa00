"""The OPC UA server's status update on a carrier: its cost per snapshot for 1, 2 and 3 booms.

Usage: .venv/bin/python benchmarks/bench_opcua_carrier.py [--json] [--seconds 10]

What is measured: for the single-boom rig and the `two_boom` and `three_boom` carriers, a rig
runtime (its own process, real time, speed 1, no plan, the rig standing in safe stop) and a
`RigOpcServer` on loopback in this process, without clients; over ``--seconds`` of wall time
after a 1 s settling, the server's update loop's time (`RigOpcServer.update_s`: the snapshot
turned into the node values and the changed values written, plus the once-a-second
diagnostics) per status snapshot applied (`updates`, 20 Hz), and the number of variables the
address space follows. The machine is shared (2 cores): the load average is printed.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import tempfile
from pathlib import Path
from typing import Any


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _one(carrier: str | None, seconds: float, tmp: Path) -> dict[str, Any]:
    from jumboctl.hmi import HMIConfig
    from jumboctl.opcua import OpcUaConfig, RigOpcServer, make_service

    svc = make_service(HMIConfig(speed=1.0, plan=None, db=str(tmp / "rig.db"), carrier=carrier,
                                 drill_model="side" if carrier else "rig"))  # fmt: skip
    svc.start()
    try:
        srv = RigOpcServer(svc, OpcUaConfig(port=_port(), pki=str(tmp / "pki"), anonymous=True,
                                            insecure_loopback=True))  # fmt: skip
        await srv.init()
        await srv.start()
        try:
            await asyncio.sleep(1.0)
            u0, s0 = srv.updates, srv.update_s
            await asyncio.sleep(seconds)
            du, ds = srv.updates - u0, srv.update_s - s0
        finally:
            await srv.stop()
        return {"carrier": carrier, "booms": len(srv.booms) or 1, "variables": len(srv._vars),
                "snapshots": du, "ms_per_snapshot": 1e3 * ds / max(1, du),
                "cpu_share": ds / seconds}  # fmt: skip
    finally:
        svc.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    rows = []
    for carrier in (None, "two_boom", "three_boom"):
        with tempfile.TemporaryDirectory() as d:
            rows.append(asyncio.run(_one(carrier, a.seconds, Path(d))))
    load = os.getloadavg()
    if a.json:
        print(json.dumps({"rows": rows, "load_average": load}))
        return
    for r in rows:
        print(f"{r['carrier'] or 'one boom':>10}: {r['variables']:4d} variables, "
              f"{r['snapshots']} snapshots, {r['ms_per_snapshot']:.2f} ms per snapshot "
              f"({100 * r['cpu_share']:.1f} % of a core)")  # fmt: skip
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
