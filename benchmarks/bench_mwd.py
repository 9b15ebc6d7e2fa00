"""Measure while drilling: the recorder's cost per sample, the side model's MWD per hole, and
the Parquet and IREDES-style files of a round.

Usage: .venv/bin/python benchmarks/bench_mwd.py [--json] [--holes 47] [--repeats 3]

What is timed (time.perf_counter, one thread, the MEDIAN of the repeats after a warm-up; the
machine is shared, the 1-minute load average is printed): `MwdRecorder.sample` offered 50 Hz of
full samples for a 135 s hole (kept at 20 Hz), per offered sample; `side_model_columns` for one
4.5 m hole of the side model (what the runtime computes on its loop when a hole starts);
`write_mwd_parquet` / `read_mwd_parquet` of one hole; `write_mwd_iredes` / `read_mwd_iredes` of a
round of ``--holes`` holes of 2 700 samples (20 Hz, 135 s each), with the file sizes.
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


def _median(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    fn()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def main() -> None:
    from jumboctl.plan import load_plan
    from jumboctl.plan._drilling import DrillParams, drill_hole
    from jumboctl.plan.mwd import (
        MWD_FIELDS,
        MwdRecorder,
        read_mwd_iredes,
        read_mwd_parquet,
        side_model_columns,
        write_mwd_iredes,
        write_mwd_parquet,
    )  # fmt: skip

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--holes", type=int, default=47)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    plan = load_plan(Path(__file__).parents[1] / "tests" / "plan" / "data" / "mwd_two_holes.json")
    row = {f: 1.0 for f in MWD_FIELDS}
    n_offer = 135 * 50

    def record() -> None:
        rec = MwdRecorder("H")
        for k in range(n_offer):
            rec.sample(k * 0.02, row)
        rec.finish(None, "drilled")

    t_rec = _median(record, a.repeats) / n_offer
    p = DrillParams()
    res = drill_hole(4.5, 0.048, p, np.random.default_rng(1))

    def side() -> dict[str, np.ndarray]:
        return side_model_columns(res.mwd, res.t_retract, rate_hz=20.0, feed_area=p.feed_area,
                                  collar_depth=p.collar_depth, v_retract=p.v_retract)  # fmt: skip

    t_side = _median(side, a.repeats)
    rec = MwdRecorder("H")
    rng = np.random.default_rng(0)
    for k in range(2700):
        vals = {f: float(rng.random()) for f in MWD_FIELDS if f != "phase"}
        rec.sample(k / 20, vals | {"phase": 2})
    hole = rec.finish([4.5, 0.0, 2.0], "drilled")
    holes = [rec.finish([4.5, 0.0, 2.0], "drilled") for _ in range(a.holes)]
    for i, h in enumerate(holes):
        h.hole_id = f"H{i:03d}"
    with tempfile.TemporaryDirectory() as d:
        dd = Path(d)
        t_pw = _median(lambda: write_mwd_parquet([hole], dd / "one"), a.repeats)
        one = next((dd / "one").glob("*.parquet"))
        t_pr = _median(lambda: read_mwd_parquet(one), a.repeats)
        x = dd / "round.xml"
        t_xw = _median(lambda: write_mwd_iredes(holes, x, plan), a.repeats)
        t_xr = _median(lambda: read_mwd_iredes(x), a.repeats)
        size_x = x.stat().st_size
        paths = write_mwd_parquet(holes, dd / "all")
        size_p = sum(q.stat().st_size for q in paths.values())
    out = {
        "recorder_us_per_offered_sample": 1e6 * t_rec, "side_model_ms_per_hole": 1e3 * t_side,
        "parquet_write_ms_per_hole": 1e3 * t_pw, "parquet_read_ms_per_hole": 1e3 * t_pr,
        "iredes_write_s_round": t_xw, "iredes_read_s_round": t_xr, "holes": a.holes,
        "samples_per_hole": 2700, "iredes_MB": size_x / 1e6, "parquet_MB_round": size_p / 1e6,
        "load_1min": [load0, os.getloadavg()[0]],
    }  # fmt: skip
    if a.json:
        print(json.dumps(out, indent=2))
        return
    for k, v in out.items():
        print(f"{k:34s} {v:.3f}" if isinstance(v, float) else f"{k:34s} {v}")


if __name__ == "__main__":
    main()
