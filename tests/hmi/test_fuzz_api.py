"""Property-based requests against the HMI's own OpenAPI document (schemathesis strategies,
driven by Hypothesis): whatever a client sends to any route, the server answers below 500 (a
bad request is a 4xx with its reason), and the rig thread never stops on an error."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jumboctl.hmi import RigService, TokenStore, create_app

from .conftest import OP_TOKEN, TOKENS, VIEW_TOKEN


def test_no_input_makes_a_server_error(service: Callable[..., RigService]) -> None:
    svc = service(speed=5.0, plan="example", allow_hosts=("testserver",))
    app = create_app(svc, TokenStore.from_tokens(TOKENS))
    svc.start()
    schema = schemathesis.openapi.from_asgi("/api/v1/openapi.json", app)
    ops = [r.ok() for r in schema.get_all_operations()]
    assert len(ops) >= 25  # every read and every command route
    tokens = st.sampled_from([OP_TOKEN, VIEW_TOKEN, "not-a-token"])
    seen: set[tuple[str, str]] = set()

    @settings(max_examples=600, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(case=st.one_of([op.as_strategy() for op in ops]), token=tokens)
    def check(case: Any, token: str) -> None:
        # what is checked is the status, not the latency: a plan is prepared in the worker at
        # background priority (nice 10), which a loaded machine may hold for more than the
        # client's default 10 s
        resp = case.call(headers={"Authorization": f"Bearer {token}"}, timeout=60)
        seen.add((case.method, case.path))
        assert resp.status_code < 500, (case.method, case.path, case.body, resp.text)
        if resp.status_code >= 400:
            assert resp.json().get("detail"), resp.text  # a reason, not an empty error

    check()
    assert svc.running and svc.error is None
    assert len(seen) >= len(ops) // 2  # the draws covered the routes
