"""`python -m jumboctl.runtime run --dir DIR --config JSON`: a runtime process (what
`start_runtime` and `jumboctl runtime run` start). SIGTERM and SIGINT end its loop cleanly."""

from __future__ import annotations

import argparse
import json
import signal
import sys


def main(argv: list[str] | None = None) -> int:
    """Run a runtime host until it is stopped; 2 on a bad configuration."""
    ap = argparse.ArgumentParser(prog="python -m jumboctl.runtime")
    sub = ap.add_subparsers(dest="cmd", required=True)
    run = sub.add_parser("run", help="run a runtime host")
    run.add_argument("--dir", required=True)
    run.add_argument("--config", default="{}", help="RuntimeConfig as JSON")
    run.add_argument("--parent", type=int, default=None,
                     help="the starter's pid: end (rig safe) when it is gone and no client is")
    run.add_argument("--orphan-grace", type=float, default=30.0)
    a = ap.parse_args(argv)
    from jumboctl.errors import ParameterError
    from jumboctl.runtime._config import RuntimeConfig
    from jumboctl.runtime._host import RuntimeHost

    try:
        cfg = RuntimeConfig.from_dict(json.loads(a.config))
        host = RuntimeHost(cfg, a.dir, parent=a.parent, orphan_grace=a.orphan_grace)
    except (ParameterError, ValueError, OSError) as exc:
        print(f"jumboctl runtime: {exc}", file=sys.stderr)
        return 2
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: host.stop())
    print(f"jumboctl runtime running in {a.dir}", file=sys.stderr, flush=True)
    host.run()
    return 1 if host.error is not None else 0


if __name__ == "__main__":
    sys.exit(main())
