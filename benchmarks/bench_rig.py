"""Whole-rig simulation speed: simulated seconds per wall second, and the cost of each task.

Usage: .venv/bin/python benchmarks/bench_rig.py [--json] [--seconds S] [--repeats N]

What is timed (time.perf_counter and time.thread_time, one thread, after a warm-up that
compiles or loads every numba kernel):

1. the documented call: `Runtime.run(S)` on the default rig (8 hydraulic actuators, one pump
   station, 38 sensors in the loop with noise, fuzzy PID on 6 actuators, the fast task at 1 kHz
   fused with the plant, the supervision task at its data-set period, the alarm device and
   the operating-status memory ON, a Recorder of every tick) while the boom runs a cycle of
   coordinated moves between two poses; reported as simulated s per wall s (median of
   repeats) and per CPU s; target >= 200x real time (issue 19);
2. the same without the Recorder (the per-tick signal log the CLI plots from; the program, its
   alarms and its status memory unchanged), and with a 10 ms supervision period (the data set
   uses 20 ms);
3. the cost of each task per supervision tick, from the runtime's own counters
   (Runtime.wall_fast: the fused fast chunk of N cycles incl. the plant and, since issue 19,
   the pose loads in the same compiled call; Runtime.wall_super: supervision + the slow plant +
   recorder), in microseconds, and per fast cycle;
4. the fast task through its readable reference (Runtime(compiled=False)) for comparison, on
   1 s of rig time;
5. the cost floor (`floor`): the same deterministic run of the default rig (same seed, same
   moves) `--repeats` times from a fresh rig, each tick timed on its own; per tick the least
   time over the runs, then the mean over the ticks. A tick that another process pre-empted in
   one run is timed unhindered in another, so this is what the rig costs when it has the CPU:
   the figure to compare code changes by on a shared machine (wall figures of 1. are not, above
   a load of about one per core).
The machine is shared: expect +-20-50 % between runs on the wall figures; CPU figures vary less.
The 1-minute load average before and after the run is printed with the figures (`load_1min`):
a figure taken at a load above the number of cores is a lower bound.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

Q_A = np.array([0.1, 0.25, 1.0, 0.0, -0.25, -0.1, 0.8])
Q_B = np.array([-0.1, 0.1, 0.4, 0.1, -0.1, 0.1, 0.3])


def _rig(supervision: float | None, db: Path, compiled: bool = True, record: bool = True):
    from jumboctl.rig import AlarmManager, RigProgram, Runtime, SimulatedRig, StatusMemory, load_rig

    cfg, _ = load_rig()
    if supervision is not None:
        cfg = cfg.model_copy(
            update={"timing": cfg.timing.model_copy(update={"supervision_period": supervision})}
        )
    mem = StatusMemory(db, rig=cfg.name, snapshot_period=cfg.timing.snapshot_period)
    pg = RigProgram(cfg, memory=mem, alarms=AlarmManager())
    rt = Runtime(pg, SimulatedRig(cfg), compiled=compiled, record=record)
    assert rt.start_up()
    return rt, mem


def _cycle(rt, seconds: float) -> None:
    """Run `seconds` of rig time, commanding a new move whenever the last one ended."""
    pg = rt.program
    t_end = rt.t + seconds
    k = 0
    while rt.t < t_end:
        if pg.move is None:
            pg.move_joints(Q_A if k % 2 == 0 else Q_B, mode="sync")
            k += 1
        rt.tick()


def _measure(
    supervision: float | None, seconds: float, repeats: int, record: bool = True
) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as d:
        rt, mem = _rig(supervision, Path(d) / "bench.db", record=record)
        _cycle(rt, 2.0)  # warm-up
        walls, cpus, fast, sup, ticks = [], [], [], [], []
        for _ in range(repeats):
            rt.wall_fast = rt.wall_super = 0.0
            n0 = rt.ticks
            w0, c0 = time.perf_counter(), time.thread_time()
            _cycle(rt, seconds)
            walls.append(time.perf_counter() - w0)
            cpus.append(time.thread_time() - c0)
            n = rt.ticks - n0
            ticks.append(n)
            fast.append(rt.wall_fast / n)
            sup.append(rt.wall_super / n)
        mem.close()
        steps = rt.program.steps_per_tick
        return {
            "supervision_period_s": rt.program.ts,
            "simulated_s": seconds,
            "real_time_factor_wall": seconds / statistics.median(walls),
            "real_time_factor_cpu": seconds / statistics.median(cpus),
            "fast_task_us_per_tick": statistics.median(fast) * 1e6,
            "fast_task_us_per_cycle": statistics.median(fast) * 1e6 / steps,
            "supervision_us_per_tick": statistics.median(sup) * 1e6,
            "moves": len(rt.program.moves),
        }


def _reference(seconds: float) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as d:
        rt, mem = _rig(None, Path(d) / "ref.db", compiled=False)
        w0 = time.perf_counter()
        _cycle(rt, seconds)
        w = time.perf_counter() - w0
        mem.close()
        return {"simulated_s": seconds, "real_time_factor_wall": seconds / w}


def _floor(seconds: float, runs: int) -> dict[str, float]:
    walls, fasts, sups = [], [], []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as d:
            rt, mem = _rig(None, Path(d) / "floor.db")
            pg = rt.program
            w, f, s = [], [], []
            t_end = rt.t + seconds
            k = 0
            while rt.t < t_end:
                if pg.move is None:
                    pg.move_joints(Q_A if k % 2 == 0 else Q_B, mode="sync")
                    k += 1
                a, b = rt.wall_fast, rt.wall_super
                w0 = time.perf_counter()
                rt.tick()
                w.append(time.perf_counter() - w0)
                f.append(rt.wall_fast - a)
                s.append(rt.wall_super - b)
            mem.close()
        walls.append(w)
        fasts.append(f)
        sups.append(s)
    n = min(len(x) for x in walls)
    skip = 50  # the first second: compilation caches warm, start-up
    tick = np.array([x[skip:n] for x in walls]).min(axis=0).mean()
    fast = np.array([x[skip:n] for x in fasts]).min(axis=0).mean()
    sup = np.array([x[skip:n] for x in sups]).min(axis=0).mean()
    ts = rt.program.ts
    return {
        "simulated_s": seconds,
        "runs": float(runs),
        "tick_us": tick * 1e6,
        "fast_task_us_per_tick": fast * 1e6,
        "supervision_us_per_tick": sup * 1e6,
        "real_time_factor": ts / tick,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    out: dict[str, dict[str, float]] = {
        "default": _measure(None, args.seconds, args.repeats),
        "default_no_recorder": _measure(None, args.seconds, args.repeats, record=False),
        "supervision_10ms": _measure(0.01, args.seconds, args.repeats),
        "reference_fast_task": _reference(1.0),
        "floor": _floor(min(args.seconds, 20.0), max(args.repeats, 5)),
    }
    out["machine"] = {
        "cores": float(os.cpu_count() or 0),
        "load_1min_before": load0,
        "load_1min_after": os.getloadavg()[0],
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    for key, r in out.items():
        print(f"{key}:")
        for k, v in r.items():
            print(f"  {k:28s} {v:10.2f}" if isinstance(v, float) else f"  {k:28s} {v}")


if __name__ == "__main__":
    main()
