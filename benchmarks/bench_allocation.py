"""Several booms: hole allocation (OR-Tools) against the simple split, and whole rounds on N booms.

Usage: .venv/bin/python benchmarks/bench_allocation.py [--json] [--rounds CONFIGS] [--scale S]

Allocation (always): the built-in example plan (47 holes) on the packaged carriers one_boom,
two_boom and three_boom, the carrier 7.5 m behind the face on the tunnel axis. For each, the
makespan estimate (s) of `allocate_holes` ('ortools': 5 s search, then the local search on the
simulated schedule, at most 20 000 schedules or 20 s) and of the simple split (left/right
strips by face y, each ordered by the single-boom LKH-3 sequencer), both judged by the same
simulated round (`simulate`: the swept-capsule pose rule, the path rule, booms standing at
their holes), and the wall time of the allocation (time.perf_counter, one run).

--rounds N:METHOD[,N:METHOD...] (e.g. 1:lkh,2:ortools,2:split,3:ortools,3:split): whole rounds
of the example plan through `run_carrier_round` on a CarrierRig of N booms: every boom's
RigProgram at full fidelity (1 ms motion task, 20 ms supervision, the carrier's proximity check
every tick, moves checked and replanned around the other booms), drilling held in rig time for
the drilling model's duration (times --scale, default 1: the real durations). Reported: the
round time (s of rig time, start to the last retract), the speed-up against the 1-boom round
of the same run, per-boom holes, utilisation, idle time, waits per reason (plan order,
keep-apart, path blocked) and the moves the rig replanned or refused, the minimum true boom-boom /
boom-body / boom-tunnel distances (sampled every 0.1 s) and the wall time. One round per
configuration; run them in separate processes to use both cores (--out FILE appends a JSON
line per round). The rounds run as `jumboctl round --booms N` does: the feed roll and the
tunnel zones on (--no-feed-roll, --no-tunnel-zones: off). Targets (issue 23): 2 booms >= 1.8x
and 3 booms >= 2.5x faster than 1 boom.
"""

from __future__ import annotations

import argparse
import json
import time

from jumboctl.boom import RigPose
from jumboctl.plan import allocate_holes, example_plan
from jumboctl.plan._allocation import boom_sites
from jumboctl.rig import load_carrier

CARRIERS = {1: "one_boom", 2: "two_boom", 3: "three_boom"}


def allocation_table(time_limit: float = 5.0) -> dict[str, object]:
    plan = example_plan()
    pose = RigPose(x=-7.5)
    out: dict[str, object] = {}
    for name in CARRIERS.values():
        carrier = load_carrier(name)[0]
        sites = boom_sites(plan, carrier, pose)
        row: dict[str, object] = {}
        for method in ("ortools", "split"):
            t0 = time.perf_counter()
            a = allocate_holes(plan, carrier, pose, method=method, sites=sites,
                               time_limit=time_limit)  # fmt: skip
            d = a.to_dict()
            row[method] = {
                "makespan_s": d["makespan_s"], "wall_s": round(time.perf_counter() - t0, 2),
                "holes": [b["holes"] for b in d["booms"]],
                "wait_s": [b["wait_s"] for b in d["booms"]],
                "method": a.method, "skipped_in_schedule": d["skipped_in_schedule"],
            }  # fmt: skip
        out[name] = row
    base = out["one_boom"]["ortools"]["makespan_s"]  # type: ignore[index]
    for name in out:
        for m in ("ortools", "split"):
            r = out[name][m]  # type: ignore[index]
            r["speedup"] = round(base / r["makespan_s"], 3)
    return out


def one_round(
    n: int, method: str, scale: float, feed_roll: bool = True, tunnel_zones: bool = True
) -> dict[str, object]:
    from jumboctl.plan._carrier_round import run_carrier_round
    from jumboctl.plan._round import RoundSettings

    carrier = load_carrier(CARRIERS[n])[0]
    t0 = time.perf_counter()
    res = run_carrier_round(
        example_plan(), carrier, RoundSettings(seed=0, round_id=f"bench-{n}-{method}"), db=None,
        allocation="split" if method == "split" else "ortools", drill_time_scale=scale,
        feed_roll=feed_roll, tunnel_check=tunnel_zones,
    )  # fmt: skip
    s = res.summary()
    c = s["carrier"]
    return {
        "booms": n, "method": method, "scale": scale, "feed_roll": feed_roll,
        "tunnel_zones": tunnel_zones, "state": s["state"],
        "holes_drilled": s["holes_drilled"], "holes_skipped": s["holes_skipped"],
        "round_time_s": c["round_time_s"], "allocation_estimate_s": c["allocation"]["makespan_s"],
        "split_estimate_s": c["split_estimate_s"],
        "per_boom": [{k: b[k] for k in ("name", "holes_drilled", "utilisation", "idle_s",
                                        "waiting_s", "waits_s", "replanned_moves",
                                        "refused_moves", "positioning_s", "drilling_s")}
                     for b in c["per_boom"]],
        "min_distance_true_m": c["min_distance_true_m"],
        "min_distance_measured_m": c["min_distance_measured_m"],
        "collision_samples": c["collision_samples"],
        "tunnel_contact_samples": c["tunnel_contact_samples"],
        "closest_to_tunnel": c["closest_to_tunnel"],
        "moves_stopped_short": c["moves_stopped_short"],
        "wall_s": round(time.perf_counter() - t0, 1),
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--rounds", default="")
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--out", default="")
    ap.add_argument("--skip-allocation", action="store_true")
    ap.add_argument("--no-feed-roll", action="store_true")
    ap.add_argument("--no-tunnel-zones", action="store_true")
    a = ap.parse_args()
    out: dict[str, object] = {}
    if not a.skip_allocation:
        out["allocation"] = allocation_table()
    rounds = []
    for cfg in [c for c in a.rounds.split(",") if c]:
        n, method = cfg.split(":")
        r = one_round(int(n), method, a.scale, not a.no_feed_roll, not a.no_tunnel_zones)
        rounds.append(r)
        if a.out:
            with open(a.out, "a") as f:
                f.write(json.dumps(r) + "\n")
    if rounds:
        out["rounds"] = rounds
    if a.json:
        print(json.dumps(out, indent=1))
        return
    for name, row in out.get("allocation", {}).items():  # type: ignore[union-attr]
        for m, r in row.items():
            print(f"{name:10s} {m:8s} makespan {r['makespan_s']:8.1f} s  x{r['speedup']:.2f}  "
                  f"holes {r['holes']}  wait {r['wait_s']}  skipped {r['skipped_in_schedule']}  "
                  f"({r['wall_s']} s)")  # fmt: skip
    for r in rounds:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
