"""Distance queries of the geometric model and the cost of a carrier's supervision tick.

Usage: .venv/bin/python benchmarks/bench_geometry.py [--json] [--n N] [--seconds S]

What is timed (time.perf_counter, one thread, after a warm-up that compiles every numba
kernel), on the three-boom carrier (jumboctl/rig/data/carriers/three_boom.toml) with the
default horseshoe profile 9 m x 7 m and random poses within the joint limits:

1. `CarrierGeometry.distances(qs, travels)`: ONE query of a supervision tick (every boom's four
   capsules; 3 boom pairs x 16 capsule pairs, the body box, the tunnel polygon), the call as
   the control program makes it (Python wrapper included), median over N poses; target
   <= 200 us for 3 booms;
2. the same distances from coal (the collision library the tests hold it equal to), per query:
   48 capsule-capsule + 9 capsule-box coal.distance calls (no tunnel: coal has no convex
   prism-interior primitive; the test uses one halfspace per profile edge), for comparison;
3. the carrier's proximity supervision per tick (`CarrierRig._supervise_proximity`: the query
   plus one probe query per moving boom near another, the override, alarms) while three booms
   move: the mean from the rig's own counter (wall_proximity / ticks), and each tick timed on
   its own (median, least);
4. the real-time factor of the three-boom rig (S s of rig time of three booms moving, the
   proximity check on) and of one boom (Runtime, for comparison).
The machine is shared: expect +-20-50 % between runs on the wall figures.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    import coal

    from jumboctl.boom import RigPose
    from jumboctl.boom.geometry import CarrierGeometry
    from jumboctl.plan import TunnelProfile
    from jumboctl.rig import CarrierRig, RigProgram, Runtime, SimulatedRig, load_carrier

    load0 = os.getloadavg()[0]
    c, _ = load_carrier("three_boom")
    g = CarrierGeometry(c, TunnelProfile("horseshoe", 9.0, 7.0), RigPose(x=-7.0))
    P = g.booms[0].params
    rng = np.random.default_rng(0)
    poses = [[rng.uniform(P.lo, P.hi) for _ in range(3)] for _ in range(a.n)]
    travels = [rng.uniform(0.0, 4.0, 3) for _ in range(a.n)]
    g.distances(poses[0], travels[0])
    ts = []
    for qs, tr in zip(poses, travels, strict=True):
        w = time.perf_counter()
        g.distances(qs, tr)
        ts.append(time.perf_counter() - w)
    query_us = statistics.median(ts) * 1e6
    # coal, the same capsule-capsule and capsule-box distances
    lo, hi = g.body_lo, g.body_hi
    box, Tb = coal.Box(*(hi - lo)), coal.Transform3s(np.eye(3), 0.5 * (lo + hi))

    def cap(a_: np.ndarray, b_: np.ndarray, r: float) -> tuple[object, object]:
        d = b_ - a_
        L = float(np.linalg.norm(d))
        z = d / L
        x = np.cross(z, [1.0, 0.0, 0.0])
        if np.linalg.norm(x) < 1e-6:
            x = np.cross(z, [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        return coal.Capsule(r, L), coal.Transform3s(np.column_stack([x, np.cross(z, x), z]),
                                                    0.5 * (a_ + b_))  # fmt: skip

    req = coal.DistanceRequest()
    tc = []
    for qs, tr in list(zip(poses, travels, strict=True))[: max(50, a.n // 10)]:
        w = time.perf_counter()
        segs = g.segments(qs, tr)
        cc = [[cap(segs[i, k, 0], segs[i, k, 1], float(g.radii[k])) for k in range(4)]
              for i in range(3)]  # fmt: skip
        m = np.inf
        for i in range(3):
            for j in range(i):
                for x in cc[i]:
                    for y in cc[j]:
                        res = coal.DistanceResult()
                        m = min(m, coal.distance(x[0], x[1], y[0], y[1], req, res))
            for x in cc[i][1:]:
                res = coal.DistanceResult()
                m = min(m, coal.distance(x[0], x[1], box, Tb, req, res))
        tc.append(time.perf_counter() - w)
    coal_us = statistics.median(tc) * 1e6
    # the carrier rig: three booms moving, the proximity check on
    cr = CarrierRig(c, tunnel=TunnelProfile("horseshoe", 9.0, 7.0), rig_pose=RigPose(x=-7.0))
    assert cr.start_up()
    targets = [np.array([0.25, 0.3, 1.0, 0.0, -0.3, 0.0, 0.5]),
               np.array([0.0, 0.45, 1.0, 0.0, -0.45, 0.0, 0.5]),
               np.array([-0.25, 0.3, 1.0, 0.0, -0.3, 0.0, 0.5])]  # fmt: skip
    for i in range(3):
        cr.move_joints(i, targets[i])
    cr.wall_proximity, cr.ticks = 0.0, 0
    t0 = cr.t
    w = time.perf_counter()
    cr.run(a.seconds)
    wall3 = time.perf_counter() - w
    prox_us = cr.wall_proximity / max(cr.ticks, 1) * 1e6
    # per tick, each timed on its own: median and least (the cost when it has the CPU)
    sup = cr._supervise_proximity
    per_tick: list[float] = []

    def timed() -> None:
        w_ = time.perf_counter()
        sup()
        per_tick.append(time.perf_counter() - w_)

    cr._supervise_proximity = timed  # type: ignore[method-assign]
    for i in range(3):  # move again: the booms back, every boom moving
        cr.move_joints(i, np.array(c.rig_config(i).motion.q_park))
    cr.run(min(a.seconds, 5.0))
    cfg = c.rig_config(0)
    rt = Runtime(RigProgram(cfg), SimulatedRig(cfg), record=False)
    assert rt.start_up()
    rt.program.move_joints(targets[0])
    w = time.perf_counter()
    rt.run(a.seconds)
    wall1 = time.perf_counter() - w
    out = {
        "query_3_booms_us": query_us,
        "query_target_us": 200.0,
        "coal_3_booms_no_tunnel_us": coal_us,
        "proximity_per_tick_mean_us": prox_us,
        "proximity_per_tick_median_us": statistics.median(per_tick) * 1e6,
        "proximity_per_tick_min_us": min(per_tick) * 1e6,
        "rtf_three_booms": (cr.t - t0) / wall3,
        "rtf_one_boom": a.seconds / wall1,
        "min_seen_m": cr.min_seen,
        "n_poses": a.n,
        "load_1min": [load0, os.getloadavg()[0]],
        "cpus": os.cpu_count(),
    }
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:28s} {v}")


if __name__ == "__main__":
    main()
