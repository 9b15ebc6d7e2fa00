"""The HMI's HTTP API and WebSocket (FastAPI TestClient, the rig thread running)."""

from __future__ import annotations

import dataclasses
import json
import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from jumboctl.hmi import COMMANDS, RigService, TokenStore, create_app
from jumboctl.rig import _motion as mo

from .conftest import OP_TOKEN, TOKENS, VIEW_TOKEN, wait

OP = {"Authorization": f"Bearer {OP_TOKEN}"}
VW = {"Authorization": f"Bearer {VIEW_TOKEN}"}
API = "/api/v1"
#: the Host name of FastAPI's TestClient: allowed only where a test asks for it
TEST_HOSTS = ("testserver",)


@pytest.fixture
def hmi(service: Callable[..., RigService]) -> Iterator[tuple[TestClient, RigService]]:
    svc = service(speed=5.0, plan=None, allow_hosts=TEST_HOSTS)
    app = create_app(svc, TokenStore.from_tokens(TOKENS))
    svc.start()
    with TestClient(app) as client:
        yield client, svc


def cmd(c: TestClient, name: str, body: dict[str, Any] | None = None, h: Any = OP) -> Any:
    return c.post(f"{API}/commands/{name}", json=body, headers=h)


def activate(c: TestClient, svc: RigService, manual: bool = False) -> None:
    assert cmd(c, "reset").json()["accepted"]
    assert cmd(c, "pump_start").json()["accepted"]
    assert wait(lambda: svc.host.program.state == "active"), (
        svc.host.program.state_reason,
        svc.diagnostics(),
    )
    if manual:
        assert cmd(c, "operation", {"mode": "manual"}).json()["accepted"]


def log_texts(c: TestClient) -> list[tuple[str, str]]:
    time.sleep(0.4)  # the rig commits its memory every 0.2 s of rig time (speed >= 5 here)
    recs = c.get(f"{API}/log?limit=1000", headers=VW).json()["records"]
    return [(r["source"], r["text"]) for r in recs]


def _chain_tip(g: dict[str, Any], vals: list[float]) -> np.ndarray:
    """The bit tip from the geometry's joint chain (URDF convention), evaluated here."""
    T = {"base": np.asarray(g["base_T"], float)}
    for j, v in zip(g["joints"], vals, strict=True):
        a = np.asarray(j["axis"], float)
        M = np.eye(4)
        if j["type"] == "revolute":  # Rodrigues
            K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            M[:3, :3] = np.eye(3) + np.sin(v) * K + (1 - np.cos(v)) * K @ K
        else:
            M[:3, 3] = a * v
        O = np.eye(4)
        O[:3, 3] = j["xyz"]
        T[j["child"]] = T[j["parent"]] @ O @ M
    return T["drill"][:3, 3]


def test_reads_need_a_token_and_follow_the_contract(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    assert c.get(f"{API}/status").status_code == 401
    assert c.get(f"{API}/status", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert c.get(f"{API}/status", headers={"Authorization": "Basic abc"}).status_code == 401
    info = c.get(f"{API}/info", headers=VW).json()
    assert (info["role"], info["name"], info["api"]) == ("viewer", "office", 1)
    assert [a["name"] for a in info["actuators"]] == list(svc.host.program.names)
    st = c.get(f"{API}/status", headers=VW).json()
    d = st["data"]
    for key in ("state", "operation", "pump", "joints", "alarms", "boom", "jog", "panel", "speed"):
        assert key in d
    j = d["joints"][0]
    for key in ("x_m", "ref_m", "target_m", "valve_V", "mode", "fault", "p_a_Pa", "p_b_Pa"):
        assert key in j
    assert len(d["boom"]["points_base_m"]) == 5
    spec = c.get(f"{API}/openapi.json").json()
    paths = set(spec["paths"])
    assert {f"{API}/commands/{n}" for n in COMMANDS} <= paths
    # GET /boom/geometry (issue 23, additive): the URDF chain; at the snapshot's joint values
    # it puts the bit where the runtime's own kinematics does (1e-9 m)
    from jumboctl.boom import load_boom
    from jumboctl.boom.urdf import geometry_view

    assert f"{API}/boom/geometry" in paths
    assert c.get(f"{API}/boom/geometry").status_code == 401
    g = c.get(f"{API}/boom/geometry", headers=VW).json()
    assert g["booms"] == [json.loads(json.dumps(geometry_view(load_boom(), "boom")))]
    vals = [*d["q_measured"], max(0.0, d["travel_measured_m"])]
    np.testing.assert_allclose(_chain_tip(g["booms"][0], vals), d["boom"]["bit_base_m"], atol=1e-9)


def test_a_viewer_cannot_command_and_is_logged(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    for name in COMMANDS:
        if name == "estop":
            continue
        r = cmd(c, name, {}, VW)
        assert r.status_code in (403, 422), name  # 422: the body is checked first
    body = {"actuator": "tilt", "lever": 0.5}
    r = cmd(c, "jog", body, VW)
    assert r.status_code == 403 and "operator role" in r.json()["detail"]
    r = cmd(c, "pump_start", None, VW)
    assert r.status_code == 403
    time.sleep(0.3)
    assert svc.host.program.state == "safe_stop" and svc.host.program.pump.state != "running"
    # refusals are logged at most once per client per second: one of them is on record
    assert any(s == "hmi:office(viewer)" and "refused (viewer)" in t for s, t in log_texts(c))


def test_the_estop_works_for_everyone(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    activate(c, svc)
    r = cmd(c, "estop", None, VW)
    assert r.status_code == 200 and r.json()["accepted"]
    assert wait(lambda: svc.host.program.state == "safe_stop")
    assert svc.host.program.pump.state != "running"
    assert np.all(svc.host.program.cs[:, mo.CS_MODE] != mo.MODE_AUTO)
    assert any("e-stop (hmi:office(viewer))" in t for _, t in log_texts(c))


def test_bad_commands_get_a_422_and_nothing_moves(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    activate(c, svc)
    q = svc.host.program.q_meas.tolist()
    bad = [
        ("move_joints", {"q": q[:6]}, "at least 7"),
        ("move_joints", {"q": q, "speed": 3}, "Extra inputs"),
        ("move_joints", {"q": q, "mode": "fast"}, "mode"),
        ("jog", {"actuator": "tilt", "lever": 2}, "less than or equal to 1"),
        ("jog", {"actuator": "nose", "lever": 0.5}, "'nose' is not one of"),
        ("operation", {"mode": "turbo"}, "mode"),
        ("inject_fault", {"actuator": "tilt", "kind": "melt"}, "kind"),
    ]
    for name, body, words in bad:
        r = cmd(c, name, body)
        assert r.status_code == 422, (name, body)
        assert words in r.json()["detail"], r.json()
    r = c.post(f"{API}/commands/move_joints", content=json.dumps({"q": [float("nan")] * 7}),
               headers={**OP, "Content-Type": "application/json"})  # fmt: skip
    assert r.status_code == 422
    r = c.post(f"{API}/commands/move_joints", content="q=1", headers=OP)
    assert r.status_code == 422
    time.sleep(0.2)
    assert svc.host.program.move is None and not svc.host.program.moves
    # a command the program refuses is not an HTTP error: accepted false, with the reason
    hi = (np.asarray(svc.host.program.layout.boom.hi) + 1.0).tolist()
    r = cmd(c, "move_joints", {"q": hi})
    assert r.status_code == 200 and not r.json()["accepted"]
    assert "outside the joint limits" in r.json()["reason"]


def test_motion_needs_an_active_rig(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    r = cmd(c, "jog", {"actuator": "tilt", "lever": 0.5})
    assert r.status_code == 200 and not r.json()["accepted"]
    assert "not active" in r.json()["reason"]
    r = cmd(c, "move_joints", {"q": svc.host.program.q_meas.tolist()})
    assert not r.json()["accepted"] and "not active" in r.json()["reason"]
    # the enabling device released: ACTIVE is left, motion refused
    activate(c, svc)
    assert cmd(c, "enable", {"on": False}).json()["accepted"]
    assert wait(lambda: svc.host.program.state == "ready")
    r = cmd(c, "move_joints", {"q": svc.host.program.q_meas.tolist()})
    assert not r.json()["accepted"]


def test_origin_and_host_checks(hmi: tuple[TestClient, RigService]) -> None:
    c, _ = hmi
    r = cmd(c, "acknowledge", {}, {**OP, "Origin": "http://evil.example"})
    assert r.status_code == 403 and "origin" in r.json()["detail"]
    assert cmd(c, "acknowledge", {}, {**OP, "Origin": "http://testserver"}).status_code == 200
    r = c.get(f"{API}/info", headers={**VW, "Host": "rebind.example"})
    assert r.status_code == 400
    with (
        pytest.raises(WebSocketDisconnect) as ei,
        c.websocket_connect(f"{API}/ws", headers={"Origin": "http://evil.example"}) as ws,
    ):
        ws.receive_text()
    assert ei.value.code == 4403


def test_rate_limit_but_never_on_stops(service: Callable[..., RigService]) -> None:
    svc = service(speed=5.0, plan=None, command_rate=1.0, command_burst=3.0,
                  allow_hosts=TEST_HOSTS)
    svc.start()
    with TestClient(create_app(svc, TokenStore.from_tokens(TOKENS))) as c:
        rs = [cmd(c, "acknowledge", {}) for _ in range(6)]  # 3 in the bucket, 1/s more
        codes = [r.status_code for r in rs]
        assert codes[:3] == [200, 200, 200] and 429 in codes[3:], codes
        assert "rate limit" in rs[codes.index(429)].json()["detail"]
        assert all(cmd(c, "estop", None).status_code == 200 for _ in range(8))


def test_websocket_hello_stream_and_commands(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    with pytest.raises(WebSocketDisconnect) as ei, c.websocket_connect(f"{API}/ws") as ws:
        ws.send_json({"type": "hello", "token": "nope"})
        ws.receive_text()
    assert ei.value.code == 4401
    with c.websocket_connect(f"{API}/ws") as ws:
        ws.send_json({"type": "hello", "token": VIEW_TOKEN, "rate_hz": 20})
        w = ws.receive_json()
        assert (w["type"], w["role"]) == ("welcome", "viewer")
        seqs, lat = [], []
        for _ in range(10):
            m = ws.receive_json()
            assert m["type"] == "status"
            seqs.append(m["seq"])
            lat.append(time.time() - m["t_wall"])
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
        assert max(lat) < 5.0  # fresh snapshots, not a replay (latency: bench_hmi.py)
        ws.send_json({"type": "command", "id": 7, "name": "pump_start", "args": {}})
        m = ws.receive_json()
        while m["type"] == "status":
            m = ws.receive_json()
        assert (m["type"], m["id"], m["status"]) == ("error", 7, 403)
        ws.send_json({"type": "command", "id": 8, "name": "estop", "args": {}})
        m = ws.receive_json()
        while m["type"] == "status":
            m = ws.receive_json()
        assert (m["type"], m["id"], m["accepted"]) == ("ack", 8, True)
        ws.send_text("not json")
        m = ws.receive_json()
        while m["type"] == "status":
            m = ws.receive_json()
        assert m["type"] == "error" and "JSON" in m["detail"]
    assert wait(lambda: svc.clients == 0)


def _jog_ref(svc: RigService, name: str) -> float:
    return float(svc.host.program.cs[svc.host.program.names.index(name), mo.CS_R])


def test_http_jog_stops_by_the_deadman(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    activate(c, svc, manual=True)
    r0 = _jog_ref(svc, "swing")
    assert cmd(c, "jog", {"actuator": "swing", "lever": 1.0}).json()["accepted"]
    assert wait(lambda: abs(_jog_ref(svc, "swing") - r0) > 1e-3)
    assert wait(lambda: "swing" not in svc.host.program.jogging(), 5.0)  # no refresh: stopped
    i = svc.host.program.names.index("swing")
    assert wait(lambda: svc.host.program.cs[i, mo.CS_V] == 0.0, 5.0)  # ramped down at a_max
    r1 = _jog_ref(svc, "swing")
    time.sleep(0.3)
    assert _jog_ref(svc, "swing") == pytest.approx(r1, abs=1e-9)  # holds where it stopped
    assert any("dead-man" in t for _, t in log_texts(c))


def test_a_closed_websocket_stops_its_jog(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    activate(c, svc, manual=True)
    with c.websocket_connect(f"{API}/ws") as ws:
        ws.send_json({"type": "hello", "token": OP_TOKEN})
        assert ws.receive_json()["role"] == "operator"
        ws.send_json({"type": "command", "id": 1, "name": "jog",
                      "args": {"actuator": "tilt", "lever": -0.8}})  # fmt: skip
        m = ws.receive_json()
        while m["type"] == "status":
            m = ws.receive_json()
        assert m["accepted"], m
        assert "tilt" in svc.host.program.jogging()
    assert wait(lambda: "tilt" not in svc.host.program.jogging(), 5.0)
    assert any("session ended" in t for _, t in log_texts(c)), log_texts(c)[-6:]


def test_every_command_is_logged_with_who_sent_it(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    activate(c, svc)
    cmd(c, "acknowledge", {})
    texts = log_texts(c)
    assert ("hmi:cab(operator)", "reset: accepted") in texts
    assert ("hmi:cab(operator)", "pump_start: accepted") in texts
    assert any(s == "hmi:cab(operator)" and t.startswith("acknowledge: accepted") for s, t in texts)


@pytest.fixture
def hmi_plan(service: Callable[..., RigService]) -> Iterator[tuple[TestClient, RigService]]:
    svc = service(speed=10.0, plan="example", drill_time_scale=0.01, drill_model="side",
                  allow_hosts=TEST_HOSTS)
    app = create_app(svc, TokenStore.from_tokens(TOKENS))
    svc.start()
    with TestClient(app) as client:
        yield client, svc


def test_plan_view_and_move_to_a_hole(hmi_plan: tuple[TestClient, RigService]) -> None:
    c, svc = hmi_plan
    pv = c.get(f"{API}/plan", headers=VW).json()
    assert pv["plan_id"] and len(pv["holes"]) == len(svc.host.plan.holes)
    # the order: every reachable hole in drilling order, then the ones IK skipped
    reach = {h["hole_id"] for h in pv["holes"] if h["reachable"]}
    assert sorted(pv["order"]) == sorted(h["hole_id"] for h in pv["holes"])
    assert set(pv["order"][: len(reach)]) == reach
    h = pv["holes"][0]
    assert len(h["collar_base_m"]) == 3 and len(h["collar_face_m"]) == 2
    assert h["collar_base_m"][0] == pytest.approx(pv["face_x_base_m"], abs=0.5)
    assert cmd(c, "select_hole", {"hole_id": "NOPE"}).status_code == 404
    assert cmd(c, "move_to_hole", {"hole_id": "NOPE"}).status_code == 404
    activate(c, svc)
    hid = pv["order"][2]
    assert cmd(c, "select_hole", {"hole_id": hid}).json()["accepted"]
    ack = cmd(c, "move_to_hole", {"hole_id": hid}).json()
    assert ack["accepted"], ack
    assert wait(lambda: svc.host.program.move is None, 30.0)
    mv = svc.host.program.moves[-1]
    assert mv.state == "done" and mv.collar_error is not None and mv.collar_error <= 0.02
    assert c.get(f"{API}/status", headers=VW).json()["data"]["selected_hole"] == hid


def test_round_start_pause_resume_abort(hmi_plan: tuple[TestClient, RigService]) -> None:
    c, svc = hmi_plan
    r = cmd(c, "round_start").json()
    assert not r["accepted"] and r["reason"]  # the rig is not active yet
    activate(c, svc)
    assert cmd(c, "round_start").json()["accepted"]

    def rnd() -> dict[str, Any]:
        return c.get(f"{API}/status", headers=VW).json()["data"]["round"]

    assert wait(lambda: rnd()["counts"]["drilled"] >= 1, 60.0), (
        rnd()["reason"], [t for t in log_texts(c) if "overrun" in t[1]])
    assert cmd(c, "move_to_hole", {"hole_id": rnd()["order"][-1]}).json()["accepted"] is False
    assert cmd(c, "round_pause").json()["accepted"]
    assert wait(lambda: rnd()["state"] == "paused")
    n = rnd()["counts"]["drilled"]
    time.sleep(1.0)
    assert rnd()["counts"]["drilled"] == n and svc.host.program.move is None  # nothing goes on
    r = cmd(c, "round_resume").json()
    assert r["accepted"], (r, svc.host.program.state_reason, svc.diagnostics())
    assert wait(lambda: rnd()["counts"]["drilled"] > n, 60.0)
    assert cmd(c, "round_abort").json()["accepted"]
    assert wait(lambda: rnd()["state"] == "aborted")
    states = set(rnd()["holes"].values())
    assert "drilled" in states and states <= {"planned", "positioning", "drilling", "drilled",
                                               "skipped"}  # fmt: skip


def test_a_plan_is_loaded_through_the_api_safely(hmi_plan: tuple[TestClient, RigService]) -> None:
    from jumboctl.plan import example_plan, iredes_bytes, plan_json_text

    c, svc = hmi_plan
    plan = example_plan()
    small = dataclasses.replace(plan, plan_id="SMALL-1", holes=plan.holes[:6])
    xml = iredes_bytes(small)
    url = f"{API}/plan"
    assert c.put(url, content=xml, headers=VW).status_code == 403
    r = c.put(url, content=xml, headers=OP)
    assert r.status_code == 200, r.text
    assert (r.json()["plan_id"], r.json()["holes"]) == ("SMALL-1", 6)
    pv = c.get(url, headers=VW).json()
    assert pv["plan_id"] == "SMALL-1" and len(pv["holes"]) == 6
    r = c.put(f"{url}?format=json", content=plan_json_text(plan).encode(), headers=OP)
    assert r.status_code == 200 and r.json()["holes"] == len(plan.holes)
    # malformed: one line naming the upload, the line and the problem; the plan is kept
    bad = xml.replace(b"</", b"<", 1)
    r = c.put(url, content=bad, headers=OP)
    assert r.status_code == 422 and r.json()["detail"].startswith("plan: upload.xml:")
    evil = (b'<?xml version="1.0"?><!DOCTYPE d [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
            b"<d>&x;</d>")  # fmt: skip
    r = c.put(url, content=evil, headers=OP)
    assert r.status_code == 422 and "root:" not in r.text
    assert c.put(f"{url}?format=exe", content=b"x", headers=OP).status_code == 422
    assert c.get(url, headers=VW).json()["plan_id"] == plan.plan_id  # the last good one
    # not while a round runs
    activate(c, svc)
    assert cmd(c, "round_start").json()["accepted"]
    r = c.put(url, content=xml, headers=OP)
    assert r.status_code == 409 and "abort" in r.json()["detail"]
    assert cmd(c, "round_abort").json()["accepted"]
    assert wait(lambda: svc.host.runner.state == "aborted")
    assert c.put(url, content=xml, headers=OP).status_code == 200
    assert any("plan: accepted (SMALL-1" in t for _, t in log_texts(c))


def test_commands_are_strict_and_the_heartbeat_keeps_a_jog(
    hmi: tuple[TestClient, RigService],
) -> None:
    c, svc = hmi
    for body in ({"actuator": "tilt", "lever": True}, {"actuator": "tilt", "lever": "1"}):
        assert cmd(c, "jog", body).status_code == 422, body  # no coercion to a full lever
    activate(c, svc, manual=True)
    with c.websocket_connect(f"{API}/ws") as ws:
        ws.send_json({"type": "hello", "token": OP_TOKEN})
        assert ws.receive_json()["role"] == "operator"
        ws.send_json({"type": "command", "id": 1, "name": "jog",
                      "args": {"actuator": "tilt", "lever": 0.3}})  # fmt: skip
        t_end = time.monotonic() + 1.5  # three dead-man periods, held by heartbeats only
        while time.monotonic() < t_end:
            ws.send_json({"type": "heartbeat"})
            time.sleep(0.1)
        assert svc.host.program.jogging() == {"tilt": 0.3}
        ws.send_json({"type": "command", "id": 2, "name": "jog_stop", "args": {}})
        assert wait(lambda: not svc.host.program.jogging(), 5.0)


def _counted(texts: list[tuple[str, str]], source: str, text: str) -> int:
    """How many events a throttled record stands for: its lines plus their counts."""
    n = 0
    for s, t in texts:
        if s == source and t.startswith(text):
            m = re.search(r"\(and (\d+) more like it within 1 s\)$", t)
            n += int(m.group(1)) if m else 1  # a count line: the repeats after the first
    return n


def test_floods_are_recorded_with_their_counts(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    for _ in range(300):  # a held-down e-stop: every one accepted, none refused
        r = cmd(c, "estop", None, VW)
        assert r.status_code == 200 and r.json()["accepted"]
    assert wait(lambda: svc.host.program.state == "safe_stop")
    for _ in range(40):
        assert c.get(f"{API}/status").status_code == 401
    for _ in range(25):
        assert cmd(c, "pump_start", {}, VW).status_code == 403
    time.sleep(1.3)  # the last counts are written when their second ends
    texts = log_texts(c)
    office = "hmi:office(viewer)"
    # the e-stops: the first of each second executed and recorded, the repeats counted in
    estops = [t for s, t in texts if s == office and t.startswith("estop: accepted (and")]
    firsts = [t for s, t in texts if s == office and t == "safe_stop: accepted (e-stop "
              "(hmi:office(viewer)))"]  # fmt: skip
    assert estops and firsts, [t for s, t in texts if s == office][:12]
    n = sum(int(re.search(r"and (\d+) more", t).group(1)) for t in estops)  # type: ignore[union-attr]
    assert n + len(firsts) == 300
    assert len(texts) < 60  # not a record per e-stop
    assert _counted(texts, "hmi:testclient(no token)", "GET /api/v1/status: refused") == 40
    assert _counted(texts, office, "pump_start: refused (viewer)") == 25


def test_anonymous_clients_each_have_their_own_bucket(
    live_server: Callable[..., Any],
) -> None:
    import http.client

    s = live_server(speed=5.0, plan=None, command_rate=1.0, command_burst=3.0)
    host, port = s.url.removeprefix("http://").split(":")
    a, b = http.client.HTTPConnection(host, int(port)), http.client.HTTPConnection(host, int(port))

    def ack(conn: http.client.HTTPConnection) -> int:
        conn.request("POST", f"{API}/commands/acknowledge", body=b"{}",
                     headers={"Content-Type": "application/json"})  # fmt: skip
        r = conn.getresponse()
        r.read()
        return r.status

    codes = [ack(a) for _ in range(6)]  # client a, anonymous: its 3 and then refused
    assert codes[:3] == [200, 200, 200] and 429 in codes[3:], codes
    assert ack(b) == 200  # client b, anonymous too, on its own connection: its own bucket
    a.close()
    b.close()


def test_websocket_messages_that_are_not_commands(hmi: tuple[TestClient, RigService]) -> None:
    c, svc = hmi
    # a binary first frame: refused in words (not a KeyError in the handler)
    with pytest.raises(WebSocketDisconnect) as ei, c.websocket_connect(f"{API}/ws") as ws:
        ws.send_bytes(b"\x81\x00")
        ws.receive_text()
    assert ei.value.code == 4400
    with c.websocket_connect(f"{API}/ws") as ws:
        ws.send_json({"type": "hello", "token": VIEW_TOKEN})
        assert ws.receive_json()["type"] == "welcome"

        def reply() -> dict[str, Any]:
            m = ws.receive_json()
            while m["type"] == "status":
                m = ws.receive_json()
            return m

        ws.send_bytes(b"{}")
        assert reply()["detail"] == "message is not JSON text (binary)"
        deep = "[" * 30000 + "]" * 30000  # within the 64 KiB message limit, 30 000 deep
        ws.send_text(deep)
        assert reply()["detail"].startswith("message is not JSON")
        ws.send_json({"type": "command", "id": 3, "name": ["x"] * 3})
        assert reply()["status"] == 404
        ws.send_text(" " * (64 * 2**10 + 1))  # over the limit: closed with 1009
        with pytest.raises(WebSocketDisconnect) as ei:
            reply()
        assert ei.value.code == 1009
    assert wait(lambda: svc.clients == 0)
    # the same depth over HTTP: a 4xx with its reason, never a 500
    r = c.post(f"{API}/commands/acknowledge", content="[" * 8000 + "]" * 8000,
               headers={**OP, "Content-Type": "application/json"})  # fmt: skip
    assert 400 <= r.status_code < 500 and r.json()["detail"]


def test_bodies_are_bounded(hmi: tuple[TestClient, RigService]) -> None:
    c, _ = hmi
    big = json.dumps({"code": "x" * (16 * 2**10)})
    r = c.post(f"{API}/commands/acknowledge", content=big,
               headers={**OP, "Content-Type": "application/json"})  # fmt: skip
    assert r.status_code == 413 and "16384" in r.json()["detail"]
    assert r.headers["connection"] == "close"
    r = c.post(f"{API}/commands/acknowledge", content=big, headers={"Content-Type": "x"})
    assert r.status_code == 401  # the token first, the size never looked at
    r = c.put(f"{API}/plan", content=b"x" * (8 * 2**20 + 1), headers=OP)
    assert r.status_code == 413
    r = c.post(f"{API}/commands/acknowledge", content=b"{}",
               headers={**OP, "Content-Length": "12abc"})  # fmt: skip
    assert r.status_code == 400


def test_the_host_name_testserver_is_a_test_setting(
    service: Callable[..., RigService], tmp_path: Path
) -> None:
    svc = service(speed=5.0, plan=None)
    svc.start()
    app = create_app(svc, TokenStore.from_tokens(TOKENS))
    with TestClient(app) as c:  # TestClient's own Host, not allowed in production
        assert c.get(f"{API}/info", headers=VW).status_code == 400
    for base in ("http://127.0.0.1:8750", "http://localhost", "http://[::1]:8750"):
        with TestClient(app, base_url=base) as c:
            assert c.get(f"{API}/info", headers=VW).status_code == 200, base
    svc2 = service(speed=5.0, plan=None, host="0.0.0.0", allow_hosts=("rig-cab.local",),
                   db=str(tmp_path / "b.db"))  # fmt: skip
    svc2.start()
    with TestClient(create_app(svc2, TokenStore.from_tokens(TOKENS)),
                    base_url="http://rig-cab.local:8750") as c:  # fmt: skip
        assert c.get(f"{API}/info", headers=VW).status_code == 200
        assert c.get(f"{API}/info", headers={**VW, "Host": "0.0.0.0"}).status_code == 400


def test_the_api_page_loads_nothing_from_the_network(hmi: tuple[TestClient, RigService]) -> None:
    c, _ = hmi
    r = c.get("/api/docs")
    assert r.status_code == 200 and "swagger-ui" in r.text
    assert "//" not in r.text.replace("<!doctype html>", "")  # no absolute URL: no CDN
    csp = r.headers["content-security-policy"]
    assert "default-src 'self'" in csp and "script-src 'self';" in csp
    srcs = re.findall(r'(?:src|href)="([^"]+)"', r.text)
    assert len(srcs) == 4  # icon, style, Swagger UI, its set-up
    for src in srcs:
        assert c.get(src).status_code == 200, src
    assert "/api/v1/openapi.json" in c.get("/api/docs/init.js").text
    assert c.get(f"{API}/openapi.json").json()["info"]["title"] == "jumboctl HMI"



def test_the_geometry_of_a_carrier_runtime_places_every_boom(
    service: Callable[..., RigService], tmp_path: Path
) -> None:
    """A carrier runtime (issue 23): GET /boom/geometry gives each boom placed by its mount in
    boom 0's base frame, and the body box; each boom's chain at its joints in the snapshot's
    ``booms`` puts its bit where jumboctl's kinematics does (1e-9 m), and boom 1's joint target
    at a hole puts its collar on the plan view's hole (the same frame)."""
    from jumboctl.boom import fk, load_boom
    from jumboctl.plan import example_plan, plan_json_text

    p = example_plan()
    f = tmp_path / "small.json"
    f.write_text(plan_json_text(p.with_holes(p.holes[::8])), encoding="utf-8")
    svc = service(speed=5.0, plan=str(f), carrier="two_boom", drill_model="side",
                  allocation="split", allow_hosts=TEST_HOSTS)  # fmt: skip
    app = create_app(svc, TokenStore.from_tokens(TOKENS))
    svc.start()
    with TestClient(app) as c:
        g = c.get(f"{API}/boom/geometry", headers=VW).json()
        d = c.get(f"{API}/status", headers=VW).json()
        d = d.get("data", d)
        view = c.get(f"{API}/plan", headers=VW).json()
    assert [b["name"] for b in g["booms"]] == ["left", "right"]
    np.testing.assert_allclose(np.asarray(g["booms"][0]["base_T"]), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(np.asarray(g["booms"][1]["base_T"])[:3, 3], [0, -1.6, 0])
    body = g["carrier"]["body"]
    assert body["size_m"] == [11.0, 2.5, 2.4] and g["carrier"]["floor_z_m"] == -1.8
    np.testing.assert_allclose(np.asarray(body["T"])[:3, 3], [-6.3, -0.8, 1.5 - 1.8])
    boom = load_boom()
    assert len(d["booms"]) == 2
    for gb, sb in zip(g["booms"], d["booms"], strict=True):
        vals = [*sb["q_measured"], max(0.0, sb["travel_measured_m"])]
        bit = np.asarray(gb["base_T"]) @ [*fk(boom, np.asarray(vals[:7]), vals[7]).bit, 1.0]
        np.testing.assert_allclose(_chain_tip(gb, vals), bit[:3], atol=1e-9)
    rn = svc.host.runner
    holes = {h["hole_id"]: h for h in view["holes"]}
    hid = next(h for h in holes if rn.targets_q(1, h) is not None and holes[h]["boom"] == 1)
    collar = np.asarray(g["booms"][1]["base_T"]) @ [*fk(boom, rn.targets_q(1, hid)).collar, 1.0]
    assert np.linalg.norm(collar[:3] - holes[hid]["collar_base_m"]) < 1e-5, hid  # IK: 0.2 um
