"""The control program over the CANopen bus: bus-cycle cost and SYNC jitter; reaction times and
false losses with the nodes in another process (issue 20).

Usage: .venv/bin/python benchmarks/bench_bus.py [--json] [--load N] [--seconds S] [--rates R..]
       [--fifo PRIO] [--cia302-only] [--soak-seconds T] [--reactions N]

CiA 302 measures (``--cia302-only`` runs only these):

A. reaction times, in heartbeat periods (50 ms), N times each: from a third party's NMT stop
   of a valve amplifier to the master's safe reaction (BUS_NODE_STATE, the joint to FAULT), and
   from a node going silent to the reaction to its loss (BUS_NODE_MISSING); (1) in-process
   simulated nodes on the rig clock (rig time: exact, the same every run), (2) 30 canopen
   LocalNodes (from our EDS files) in another process on a bus shared over loopback
   (python-can-remote), master paced by the wall clock (wall time from the frame sent to the
   first bus cycle that reacted, time.perf_counter);
B. soak: T s (default 60) of the master at 100 Hz SYNC against 30 such nodes in another
   process: false losses and false state faults (none is injected), SYNCs whose TPDOs did not
   all arrive within the 8 ms timeout, and the bus cycle's jitter: lateness of each SYNC after
   its wall-clock due time (p50/p99/max) and the spread of the SYNC-to-SYNC interval (p99 of
   |interval - 10 ms|).

For each node layout (jumboctl.bus.bus_profile: 'devices' = 30 nodes, 'axis' = 13 nodes) and
each SYNC rate (100 Hz, 1 kHz), on the default rig started up and holding with the pump
running (the fast task at 1 kHz on the last received image, supervision at its data-set
period):

1. unpaced: rig seconds per wall second over S s of rig time, and the wall time of one PDO
   exchange (RPDOs + SYNC + every node's TPDOs through python-can's virtual bus and canopen's
   notifier threads, both ends in this process), mean and p99 (time.perf_counter);
2. paced (BusMaster(realtime=True): each SYNC sent at its wall-clock due time) with N busy
   worker processes on the machine (default 2): the lateness of each SYNC after its due time
   (jitter) as p50 / p99 / max, and the share of SYNCs later than one period (overruns).

--fifo PRIO runs the measuring process (and the notifier threads it starts) under SCHED_FIFO at
that priority, as a control program would run on a real-time kernel; it needs CAP_SYS_NICE, and
the kernel's RT throttling still leaves 5 % to the others. The machine is shared with other jobs:
expect the wall figures to vary by tens of per cent, the tails (p99, max) much more.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np


def _burn(stop: mp.synchronize.Event) -> None:  # type: ignore[name-defined]
    x = 0
    while not stop.is_set():
        for _ in range(10_000):
            x += 1


def _one(layout: str, rate: float, seconds: float, realtime: bool) -> dict[str, float]:
    from jumboctl.bus import open_bus_rig
    from jumboctl.rig import load_rig

    cfg = load_rig()[0]
    _pg, rt, m = open_bus_rig(cfg, layout=layout, sync_period=1.0 / rate, record=False)
    try:
        assert rt.start_up()
        m.exchange_walls.clear()
        m.realtime = realtime
        w0 = time.perf_counter()
        rt.run(seconds)
        wall = time.perf_counter() - w0
        ex = np.array(m.exchange_walls) * 1e3
        out = {
            "nodes": len(m.specs),
            "rig_s_per_wall_s": seconds / wall,
            "exchange_ms_mean": float(ex.mean()),
            "exchange_ms_p99": float(np.percentile(ex, 99)),
            "sync_misses": m.sync_misses,
        }
        if realtime:
            late = np.array(m.sync_lateness[1:]) * 1e3
            out.update(
                jitter_ms_p50=float(np.percentile(late, 50)),
                jitter_ms_p99=float(np.percentile(late, 99)),
                jitter_ms_max=float(late.max()),
                overrun_share=m.overruns / max(1, len(late)),
            )
        return out
    finally:
        m.close()
        m.nodes.close()


HB = 0.05  # s, the nodes' heartbeat period


def _reaction_rigclock(kind: str, n: int) -> list[float]:
    """A(1): rig-clock reaction times in heartbeat periods (NMT stop or silence, then the
    link's reaction), one valve node after the other."""
    import can

    from jumboctl.bus import open_bus_rig
    from jumboctl.rig import load_rig

    cfg = load_rig()[0]
    bus = {"interface": "virtual", "channel": f"bench-react-{kind}"}
    pg, rt, m = open_bus_rig(cfg, bus=bus, record=False)
    tool = can.Bus(**bus)
    out = []
    try:
        assert rt.start_up()
        valves = [s.name for s in m.specs if s.name.startswith("valve.")]
        for k in range(n):
            name = valves[k % len(valves)]
            node = m.nodes.node(name)
            rt.run(0.37 + 0.01 * k)  # phases against the heartbeats
            k0 = len(m.link.reactions)
            if kind == "stop":
                tool.send(can.Message(arbitration_id=0, data=[2, node.spec.node_id],
                                      is_extended_id=False))  # fmt: skip
                while node.state != 4:
                    time.sleep(0.001)
            else:
                m.nodes.kill(name)
            t0 = rt.t
            while len(m.link.reactions) == k0:
                rt.tick()
            out.append((m.link.reactions[k0][2] - t0) / HB)
            if kind != "stop":
                m.nodes.revive(name)
            rt.run(0.3)
            pg.reset()
            pg.acknowledge()
    finally:
        tool.shutdown()
        m.close()
        m.nodes.close()
    return out


def _reaction_process(kind: str, n: int) -> list[float]:
    """A(2): wall-clock reaction times in heartbeat periods against canopen LocalNodes in
    another process."""
    import canopen

    from jumboctl.bus import open_bus_rig
    from jumboctl.bus._remote import NodeProcess
    from jumboctl.rig import load_rig

    cfg = load_rig()[0]
    out = []
    with NodeProcess("eds", heartbeat_ms=round(HB * 1000)) as peers:
        pg, rt, m = open_bus_rig(cfg, bus=peers.bus, simulate_nodes=False, record=False)
        tool = canopen.Network()
        tool.connect(**peers.bus)
        try:
            valves = [s for s in m.specs if s.name.startswith("valve.")]
            for k in range(n):
                s = valves[k % len(valves)]
                if kind == "loss" and k >= len(valves):
                    break  # each silent node stays silent (the process cannot revive it)
                rt.run(0.37 + 0.01 * k)
                k0 = len(m.link.reactions)
                if kind == "stop":
                    w0 = time.perf_counter()
                    tool.send_message(0, bytes([2, s.node_id]))
                else:
                    peers.command(f"kill {s.name}")
                    w0 = time.perf_counter()
                while len(m.link.reactions) == k0:
                    rt.tick()
                out.append((time.perf_counter() - w0) / HB)
                rt.run(0.5)
                pg.reset()
                pg.acknowledge()
        finally:
            tool.disconnect()
            m.close()
    return out


def _soak(seconds: float) -> dict[str, float]:
    """B: false losses and jitter against 30 canopen LocalNodes in another process."""
    from jumboctl.bus import open_bus_rig
    from jumboctl.bus._remote import NodeProcess
    from jumboctl.rig import load_rig

    cfg = load_rig()[0]
    with NodeProcess("eds", heartbeat_ms=round(HB * 1000)) as peers:
        _pg, rt, m = open_bus_rig(cfg, bus=peers.bus, simulate_nodes=False, record=False)
        try:
            m.sync_lateness.clear()
            m.sync_walls.clear()
            s0 = m.syncs
            rt.run(seconds)
            late = np.array(m.sync_lateness) * 1e3
            iv = np.abs(np.diff(np.array(m.sync_walls)) - m.sync_period) * 1e3
            return {
                "seconds": seconds,
                "nodes": len(m.specs),
                "syncs": m.syncs - s0,
                "false_losses": sum(1 for _n, k, _t in m.link.reactions if k == "lost"),
                "false_state_faults": sum(st.faults for st in m.status.values()),
                "sync_misses": m.sync_misses,
                "overruns": m.overruns,
                "master_stalls": m.stalls,
                "jitter_ms_p50": float(np.percentile(late, 50)),
                "jitter_ms_p99": float(np.percentile(late, 99)),
                "jitter_ms_max": float(late.max()),
                "interval_dev_ms_p99": float(np.percentile(iv, 99)),
            }
        finally:
            m.close()


def _cia302(a: argparse.Namespace) -> dict[str, object]:
    def stats(x: list[float]) -> dict[str, float]:
        v = np.array(x)
        return {"n": len(v), "mean": float(v.mean()), "max": float(v.max())}

    return {
        "heartbeat_s": HB,
        "rigclock_nmt_stop_to_reaction_hb": stats(_reaction_rigclock("stop", a.reactions)),
        "rigclock_loss_to_reaction_hb": stats(_reaction_rigclock("loss", a.reactions)),
        "process_nmt_stop_to_reaction_hb": stats(_reaction_process("stop", a.reactions)),
        "process_loss_to_reaction_hb": stats(_reaction_process("loss", a.reactions)),
        "soak": _soak(a.soak_seconds),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--load", type=int, default=2, help="busy worker processes while paced")
    ap.add_argument("--seconds", type=float, default=3.0, help="rig seconds per measurement")
    ap.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0], help="SYNC Hz")
    ap.add_argument("--layouts", nargs="+", default=["devices", "axis"])
    ap.add_argument("--fifo", type=int, default=0, help="SCHED_FIFO priority (0: normal)")
    ap.add_argument("--cia302-only", action="store_true", help="only the CiA 302 measures")
    ap.add_argument("--soak-seconds", type=float, default=60.0, help="soak run length (s)")
    ap.add_argument("--reactions", type=int, default=8, help="reaction measurements per kind")
    a = ap.parse_args()
    if a.fifo > 0:
        import os

        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.fifo))
    if a.cia302_only:
        r = _cia302(a)
        print(json.dumps(r, indent=2))
        return
    _one("axis", 100.0, 0.2, False)  # warm-up: numba kernels loaded
    rows = []
    for layout in a.layouts:
        for rate in a.rates:
            r = {"layout": layout, "sync_hz": rate, "fifo": a.fifo}
            r.update({f"unpaced_{k}": v for k, v in _one(layout, rate, a.seconds, False).items()})
            stop = mp.Event()
            procs = [mp.Process(target=_burn, args=(stop,), daemon=True) for _ in range(a.load)]
            for p in procs:
                p.start()
                if a.fifo > 0:  # the load runs at normal priority
                    import os

                    os.sched_setscheduler(p.pid, os.SCHED_OTHER, os.sched_param(0))
            try:
                paced = _one(layout, rate, a.seconds, True)
            finally:
                stop.set()
                for p in procs:
                    p.join()
            r.update({f"paced_{k}": v for k, v in paced.items()})
            rows.append(r)
    cia = _cia302(a)
    if a.json:
        print(json.dumps({"classic": rows, "cia302": cia}, indent=2))
        return
    print(f"{'layout':<8}{'nodes':>6}{'SYNC':>7}{'rig s/wall s':>14}{'exch mean':>11}"
          f"{'exch p99':>10}{'jit p50':>9}{'jit p99':>9}{'jit max':>9}"
          f"{'overrun':>9}  (ms)")  # fmt: skip
    for r in rows:
        print(f"{r['layout']:<8}{r['unpaced_nodes']:>6}{r['sync_hz']:>6.0f}H"
              f"{r['unpaced_rig_s_per_wall_s']:>14.2f}{r['unpaced_exchange_ms_mean']:>11.3f}"
              f"{r['unpaced_exchange_ms_p99']:>10.3f}{r['paced_jitter_ms_p50']:>9.3f}"
              f"{r['paced_jitter_ms_p99']:>9.3f}{r['paced_jitter_ms_max']:>9.3f}"
              f"{r['paced_overrun_share']:>9.1%}")  # fmt: skip
    print(json.dumps(cia, indent=2))


if __name__ == "__main__":
    main()
