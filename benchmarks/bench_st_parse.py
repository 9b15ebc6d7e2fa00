"""Time and peak memory of blark parsing the default Structured Text export.

The `paper` scenario's controller is exported as `jumboctl sim export-controller paper` writes
it (ST, exact Mamdani inference: FB_<name>_fis_MF, FB_<name>_fis, FB_<name>). Each repeat
runs blark (a lark Earley parser of IEC 61131-3) in a fresh child process under a 1 GiB
address-space limit, timing `blark.parse_source_code` with perf_counter and reading the
child's peak RSS (ru_maxrss). Reported: the median and the maximum over the repeats, CPU time
(process_time) beside wall time, and the file size. The promise checked here: <= 60 s and
<= 1 GB.

    .venv/bin/python benchmarks/bench_st_parse.py [--json] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from jumboctl.fuzzy.export import controller_files
from jumboctl.sim import load_scenario
from jumboctl.sim._run import build_run, rule_base

_CHILD = """
import json, resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (1024**3, 1024**3))
import blark
text = open(sys.argv[1]).read()
w0, c0 = time.perf_counter(), time.process_time()
r = blark.parse_source_code(text)
w1, c1 = time.perf_counter(), time.process_time()
print(json.dumps({"ok": r.exception is None, "wall_s": w1 - w0, "cpu_s": c1 - c0,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario("paper")
    setup = build_run(sc, "fuzzy")
    st = controller_files(setup.fuzzy, rule_base(sc.controller.fuzzy_error), "st", "fuzzy_pid")
    text = st["fuzzy_pid.st"]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "fuzzy_pid.st"
        src.write_text(text)
        for _ in range(args.repeats):
            out = subprocess.run([sys.executable, "-c", _CHILD, str(src)], capture_output=True,
                                 text=True, check=False, timeout=900)  # fmt: skip
            if out.returncode != 0:
                raise SystemExit(f"blark child failed: {out.stderr[-1500:]}")
            runs.append(json.loads(out.stdout))
    res = {
        "file_bytes": len(text.encode()),
        "all_parsed": all(r["ok"] for r in runs),
        "wall_s_median": statistics.median(r["wall_s"] for r in runs),
        "wall_s_max": max(r["wall_s"] for r in runs),
        "cpu_s_median": statistics.median(r["cpu_s"] for r in runs),
        "rss_mb_max": max(r["rss_mb"] for r in runs),
        "repeats": len(runs),
    }
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:16s} {v:.2f}" if isinstance(v, float) else f"{k:16s} {v}")


if __name__ == "__main__":
    main()
