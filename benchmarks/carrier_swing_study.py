"""Study: the rear arm's swing at a far reach on the two-boom carrier, with the tunnel zones on.

Why: with the feed roll and the tunnel zones on (`run_carrier_round(feed_roll=True,
tunnel_check=True)`) and the rear arm's fixed gains, the round drilled 41 of 47 holes and the
left boom's feed went up to 0.10 m into the right wall. The trace showed the left boom's swing
(q1, moved by the two rear-arm cylinders together) at about -37 deg, reaching over to the right
wall's contour holes (CON02, CON03, CON07, CON08), in a sustained oscillation of about 1.6 Hz
and +-24 mrad (about +-0.1 m at the feed): the 'position not reached in time' of those holes.
A proximity stop kicked it; the loop at that pose (effective mass 126-195 t against 64 t at
the park pose) is unstable once the joint leaves its parking window. The fix is the gain
schedule of the rear arm (Drive.mass_ref: the feedback scaled by mass_ref / m_eff, which
keeps Merritt's P-control limit Kv < 2 zeta_h omega_h = B_p / (2 m_eff) at its margin).

The reproduction (this script):
1. the two-boom carrier on the example plan's true pose, the tunnel zones on (the plan's profile
   and face step), the hole poses with the feed roll (`CarrierRoundRunner.prepare`);
2. the right boom moved to CON05 and left there;
3. the left boom moved to CON20 and then to CON02 (`CarrierRig.move_joints`: replanned by
   OMPL around the right boom; the proximity override slows and stops it on the way);
4. the swing's peak-to-peak over the 12 windows of 0.1 s... 1.2 s after the move ends (done
   or aborted), in mrad, and the move's end state.

Two runs: the rear arm's fixed gains (mass_ref removed: the code before the schedule) and the
packaged data (scheduled).

Usage: python benchmarks/carrier_swing_study.py [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np


def _carrier(scheduled: bool) -> Any:
    from jumboctl.rig import load_carrier

    c, _ = load_carrier("two_boom")
    if not scheduled:
        for i in range(c.n):
            cfg = c.rig_config(i)
            acts = [a.model_copy(update={"drive": a.drive.model_copy(update={"mass_ref": None})})
                    for a in cfg.actuators]  # fmt: skip
            c._cache[f"rig:{i}"] = cfg.model_copy(update={"actuators": acts})
    return c


def run(scheduled: bool) -> dict[str, Any]:
    """The reproduction (module docstring), the rear arm's gains scheduled or fixed."""
    from jumboctl.plan._allocation import face_step
    from jumboctl.plan._carrier_round import CarrierRoundRunner, true_pose
    from jumboctl.plan._design import example_plan
    from jumboctl.plan._round import RoundSettings
    from jumboctl.rig._carrier_rig import CarrierRig

    plan = example_plan()
    car = _carrier(scheduled)
    s = RoundSettings(round_id="swing-study")
    tp, _ = true_pose(plan, s)
    rig = CarrierRig(car, rig_pose=tp, seed=s.seed, tunnel=plan.profile, face_step=face_step(plan))
    run = CarrierRoundRunner(plan, s, rig, feed_roll=True)
    assert rig.start_up()
    run.prepare()
    rig.move_joints(1, run.q[1]["CON05"])
    rig.run_until(lambda r: r.idle(1), 60.0)
    out: dict[str, Any] = {"gains": "scheduled" if scheduled else "fixed", "moves": []}
    for hole in ("CON20", "CON02"):
        q = run.q[0][hole]
        ack = rig.move_joints(0, q)
        t0 = rig.t
        rig.run_until(lambda r: r.idle(0), 90.0)
        mv = rig.programs[0].moves[-1] if rig.programs[0].moves else None
        pp = []
        tun = np.inf
        for _w in range(12):
            a = []
            for _k in range(5):  # 0.1 s
                rig.step()
                a.append(float(rig.rigs[0].truth().q[0] - q[0]))
                tun = min(tun, rig.true_proximity().boom_tunnel_m)
            pp.append(max(a) - min(a))
        out["moves"].append({
            "hole": hole, "accepted": ack.accepted, "reason": ack.reason,
            "move_s": round(rig.t - t0, 2), "end": None if mv is None else mv.state,
            "end_reason": None if mv is None else mv.reason,
            "swing_pp_mrad_after": round(1e3 * max(pp), 2),
            "min_tunnel_after_m": round(float(tun), 4),
        })  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    w0 = time.perf_counter()
    res: dict[str, Any] = {"runs": [run(False), run(True)], "wall_s": 0.0}
    res["wall_s"] = round(time.perf_counter() - w0, 1)
    if a.json:
        print(json.dumps(res, indent=1))
        return
    for r in res["runs"]:
        print(f"rear-arm gains {r['gains']}")
        for m in r["moves"]:
            print(f"  {m['hole']}: {m['end']} {m['end_reason'] or ''} in {m['move_s']} s; "
                  f"swing p-p afterwards {m['swing_pp_mrad_after']} mrad, "
                  f"min boom-tunnel {m['min_tunnel_after_m']} m")  # fmt: skip
    print(f"({res['wall_s']} s)")


if __name__ == "__main__":
    main()
