"""The HMI's MWD: the live drilling values in the snapshot, GET /api/v1/mwd and /mwd/{hole_id}."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from jumboctl.hmi import RigService, TokenStore, create_app
from jumboctl.plan.mwd import MWD_FIELDS, UNITS

from .conftest import OP_TOKEN, TOKENS, VIEW_TOKEN, wait

OP = {"Authorization": f"Bearer {OP_TOKEN}"}
VW = {"Authorization": f"Bearer {VIEW_TOKEN}"}
API = "/api/v1"
PLAN = Path(__file__).parents[1] / "plan" / "data" / "mwd_two_holes.json"


def test_mwd_live_and_per_hole(service: Callable[..., RigService]) -> None:
    svc = service(speed=10.0, plan=str(PLAN), allow_hosts=("testserver",))  # drilled on the rig
    app = create_app(svc, TokenStore.from_tokens(TOKENS))
    svc.start()
    with TestClient(app) as c:
        assert c.get(f"{API}/mwd", headers=VW).json()["holes"] == []  # nothing drilled yet
        assert c.get(f"{API}/mwd").status_code == 401
        spec = c.get(f"{API}/openapi.json").json()
        assert {f"{API}/mwd", f"{API}/mwd/{{hole_id}}"} <= set(spec["paths"])
        for name in ("reset", "pump_start"):
            assert c.post(f"{API}/commands/{name}", headers=OP).json()["accepted"]
        assert wait(lambda: svc.host.program.state == "active")
        assert c.post(f"{API}/commands/round_start", headers=OP).json()["accepted"]
        live: list[dict[str, Any]] = []

        def drilled() -> bool:
            d = svc.snapshot_data
            if d.get("drilling"):
                live.append(d["drilling"])
            return d.get("mwd_seq", 0) >= 1

        assert wait(drilled, 90.0), svc.snapshot_data.get("round")
        assert live and set(live[-1]) == set(MWD_FIELDS)  # the live strip's values
        assert max(v["depth_m"] for v in live) > 0.1
        idx = c.get(f"{API}/mwd", headers=VW).json()
        h = idx["holes"][0]
        assert idx["round_id"] == svc.snapshot_data["round"]["round_id"]
        assert h["rate_hz"] >= 10.0 and h["samples"] > 300 and len(h["end_point_m"]) == 3
        one = c.get(f"{API}/mwd/{h['hole_id']}", headers=VW).json()
        assert one["units"] == UNITS and set(one["columns"]) == set(MWD_FIELDS)
        assert len(one["columns"]["depth_m"]) == h["samples"]
        assert one["rate_hz"] >= 10.0
        # the HMI's round drills on the rig: every channel from the rig's own transmitters
        for f in ("percussion_pressure_Pa", "feed_pressure_Pa", "rotation_pressure_Pa"):
            assert all(v is not None for v in one["columns"][f]), f
        assert max(one["columns"]["percussion_pressure_Pa"]) > 100e5  # hammering (> 100 bar)
        assert max(one["columns"]["depth_m"]) > 0.9  # the 1 m hole
        r = c.get(f"{API}/mwd/NOPE", headers=VW)
        assert r.status_code == 404 and "no MWD for hole 'NOPE'" in r.json()["detail"]
        assert c.get(f"{API}/mwd/..%2Fplan_view.json", headers=VW).status_code == 404
        assert c.post(f"{API}/commands/round_abort", headers=OP).json()["accepted"]
