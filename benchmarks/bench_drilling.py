"""Drilling on the rig: wall time per drilled hole, and the drilling figures against typical values.

Usage: .venv/bin/python benchmarks/bench_drilling.py [--json] [--length L] [--repeats N]

What is timed (time.perf_counter, one thread, after a warm-up hole that compiles or loads every
numba kernel): one hole of ``--length`` m (default 4.5 m, the built-in plan's holes) in the data
set's uniform rock (hydraulics/data/rock_drill.toml), drilled through the rig program at full
fidelity: the 1 ms fast task (every joint controller, the drilling control, the plant with all
8 actuators, the drilling circuits and their transmitters; `jumboctl.rig._drilling.drill_chunk`)
and the supervision task every 20 ms (alarms and the status memory off), from `drill_start` to
the drill back at its park travel. Each repeat starts from a fresh rig. The machine is shared
with other agents: the figure is the MIN over the repeats (the run that had the CPU), the median
is printed too, with the 1-minute load average before and after, and the cost floor
(`floor_s`: every repeat drills the same deterministic hole; per supervision tick the least
time over the repeats, summed: what the hole costs when it has the CPU, the figure to compare
code by on a shared machine, as bench_rig.py's `floor`).

Also printed: rig time per hole (collaring, drilling, retract), the mean penetration rate
(m/min) against the cited 1-3 m/min, the feed force and the rotation, percussion and feed
pressures against the data set's typical bands, and the wall time of the steady drilling part
per simulated second.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np


def _rig():
    from jumboctl.rig import AlarmManager, RigProgram, Runtime, SimulatedRig, load_rig

    cfg, _ = load_rig()
    pg = RigProgram(cfg, alarms=AlarmManager())
    sim = SimulatedRig(cfg, q0=None)
    rt = Runtime(pg, sim, record=False)
    assert rt.start_up()
    return rt, pg, sim


def drill_one(length: float) -> dict[str, float]:
    """One hole from a fresh rig (the drill moved to the rear first); returns figures."""
    from jumboctl.hydraulics._drilling import load_rock_drill
    from jumboctl.plan.rock import uniform_rock

    rt, pg, sim = _rig()
    pg.move_joints(pg.q_meas, travel=0.03)
    rt.run_move()
    rt.run(0.2)
    sim.set_rock(uniform_rock(length, load_rock_drill().rock.specific_energy))
    assert pg.drill_start(length).accepted
    rows = []
    rt.wall_fast = rt.wall_super = 0.0
    c0 = time.thread_time()
    w0 = time.perf_counter()
    t0 = rt.t
    ticks = []
    while pg.drill.active and rt.t - t0 < 1200.0:
        w = time.perf_counter()
        rt.tick()
        ticks.append(time.perf_counter() - w)
        rows.append(list(pg.drill_status().values()))
    wall = time.perf_counter() - w0
    cpu = time.thread_time() - c0
    a = np.array(rows)
    drilling = a[:, 10] == 2
    res = pg.drill.result or {}
    return {
        "wall_s": wall, "cpu_s": cpu, "rig_s": rt.t - t0, "wall_fast_s": rt.wall_fast,
        "wall_super_s": rt.wall_super, "depth_m": res.get("depth_m", float("nan")),
        "t_collar_s": res.get("t_collar_s", 0.0), "t_drill_s": res.get("t_drill_s", 0.0),
        "penetration_m_min": 60.0 * float(np.mean(a[drilling, 2])),
        "feed_force_kN": float(np.mean(a[drilling, 9])) / 1e3,
        "feed_pressure_bar": float(np.mean(a[drilling, 3])) / 1e5,
        "percussion_pressure_bar": float(np.mean(a[drilling, 4])) / 1e5,
        "rotation_pressure_bar": float(np.mean(a[drilling, 5])) / 1e5,
        "rotation_rpm": float(np.mean(a[drilling, 8])) * 60 / (2 * np.pi),
        "flushing_bar": float(np.mean(a[drilling, 6])) / 1e5,
        "status": res.get("status", "?"), "ticks": ticks,
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--length", type=float, default=4.5)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    drill_one(0.5)  # warm-up: compile or load the kernels
    runs = [drill_one(a.length) for _ in range(a.repeats)]
    walls = [r["wall_s"] for r in runs]
    # the cost floor: the same deterministic hole each repeat; per tick the least time over
    # the repeats (a tick pre-empted in one run is timed unhindered in another), then the sum
    n = min(len(r["ticks"]) for r in runs)
    floor = float(np.sum(np.min(np.array([r["ticks"][:n] for r in runs]), axis=0)))
    out = dict(runs[int(np.argmin(walls))])
    out.pop("ticks")
    out["floor_s"] = floor
    out.update(
        wall_min_s=min(walls), wall_median_s=statistics.median(walls), repeats=a.repeats,
        length_m=a.length, wall_per_rig_s_ms=1e3 * min(walls) / out["rig_s"],
        load_1min=[load0, os.getloadavg()[0]],
    )  # fmt: skip
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(
        f"hole {a.length} m: wall min {out['wall_min_s']:.3f} s, median "
        f"{out['wall_median_s']:.3f} s over {a.repeats} (load {load0:.1f} -> "
        f"{out['load_1min'][1]:.1f}); rig time {out['rig_s']:.1f} s "
        f"({out['wall_per_rig_s_ms']:.2f} ms wall per rig s)"
    )
    for k in ("floor_s", "cpu_s", "wall_fast_s", "wall_super_s", "status", "depth_m", "t_collar_s",
              "t_drill_s", "penetration_m_min",
              "feed_force_kN", "feed_pressure_bar", "percussion_pressure_bar",
              "rotation_pressure_bar", "rotation_rpm", "flushing_bar"):  # fmt: skip
        v = out[k]
        print(f"  {k:24s} {v:.3f}" if isinstance(v, float) else f"  {k:24s} {v}")


if __name__ == "__main__":
    main()
