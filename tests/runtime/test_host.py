"""The runtime host through its client: commands, the control location, the e-stop, the door."""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Callable
from typing import Any

import pytest

from jumboctl.runtime import CommandError, RuntimeClient, RuntimeHandle
from jumboctl.runtime import _wire as wire

from .conftest import OP, REMOTE, VIEWER, activate, wait

Factory = Callable[..., tuple[RuntimeHandle, RuntimeClient]]


def log_texts(c: RuntimeClient, n: int = 200) -> list[str]:
    time.sleep(0.4)  # the memory commits every 0.2 s of rig time
    return [r["text"] for r in c.read_log(n)]


def test_commands_are_validated_at_the_runtime_door(runtime: Factory) -> None:
    _, c = runtime()
    with pytest.raises(CommandError) as ei:
        c.execute("no_such", {}, OP)
    assert ei.value.status == 404
    with pytest.raises(CommandError) as ei:
        c.execute("jog", {"actuator": "swing", "lever": 7.0}, OP)  # |lever| <= 1
    assert ei.value.status == 422 and "lever" in ei.value.detail
    with pytest.raises(CommandError) as ei:
        c.execute("reset", {}, VIEWER)
    assert ei.value.status == 403
    with pytest.raises(CommandError) as ei:  # one boom: the boom index is 0 (a carrier's: 0..N-1)
        c.execute("move_joints", {"q": [0.0] * 7, "boom": 1}, OP)
    assert ei.value.status == 422 and "allowed 0..0" in ei.value.detail, ei.value.detail
    with pytest.raises(CommandError) as ei:
        c.execute("reset", {}, {"name": "x", "role": "root"})
    assert ei.value.status == 400 and "role" in ei.value.detail
    activate(c)
    assert c.snapshot_data["state"] == "active"


def test_one_station_holds_control_and_hands_it_over_explicitly(runtime: Factory) -> None:
    _, c = runtime()
    activate(c)  # the cab's first command took control
    assert wait(lambda: c.snapshot_data["control"]["holder"] is not None)
    ctl = c.snapshot_data["control"]
    assert (ctl["holder"], ctl["holder_name"]) == ("cab", "tester")
    with pytest.raises(CommandError) as ei:  # the office's command is refused, named
        c.execute("operation", {"mode": "manual"}, REMOTE)
    assert ei.value.status == 409 and "cab (tester)" in ei.value.detail
    time.sleep(0.1)
    assert c.snapshot_data["operation"] == "auto"
    # the stops work from every station and role
    assert c.execute("stop", {}, REMOTE)["accepted"]
    # a hand-over request, refused by the holder
    assert c.execute("control_take", {}, REMOTE)["accepted"]
    assert wait(lambda: (c.snapshot_data["control"]["request"] or {}).get("station") == "remote")
    assert not c.execute("control_accept", {}, REMOTE)["accepted"]  # only the holder answers
    assert c.execute("control_refuse", {}, OP)["accepted"]
    assert wait(lambda: c.snapshot_data["control"]["request"] is None)
    # asked again, accepted: the remote station now holds control, the cab is refused
    c.execute("control_take", {}, REMOTE)
    assert c.execute("control_accept", {}, OP)["accepted"]
    assert wait(lambda: c.snapshot_data["control"]["holder"] == "remote")
    assert c.execute("operation", {"mode": "manual"}, REMOTE)["accepted"]
    assert wait(lambda: c.snapshot_data["operation"] == "manual")
    with pytest.raises(CommandError):
        c.execute("operation", {"mode": "auto"}, OP)
    assert c.execute("control_release", {}, REMOTE)["accepted"]
    assert wait(lambda: c.snapshot_data["control"]["holder"] is None)
    assert any("control handed to remote (office1)" in t for t in log_texts(c))


def test_a_hand_over_request_lapses_and_a_silent_holder_yields(runtime: Factory) -> None:
    _, c = runtime(control_timeout=1.0)
    c.execute("reset", {}, OP)
    c.execute("control_take", {}, REMOTE)
    assert wait(lambda: c.snapshot_data["control"]["request"] is not None, 5.0)
    assert c.snapshot_data["control"]["holder"] == "cab"
    assert wait(lambda: c.snapshot_data["control"]["request"] is None, 10.0)  # lapsed
    assert c.snapshot_data["control"]["holder"] == "cab"
    assert any("lapsed" in t for t in log_texts(c))
    time.sleep(1.2)  # the cab has sent nothing for longer than control_timeout
    ack = c.execute("control_take", {}, REMOTE)
    assert ack["accepted"] and "silent" in ack["reason"]
    assert wait(lambda: c.snapshot_data["control"]["holder"] == "remote")


def test_the_board_estop_stops_the_rig_and_a_flood_is_recorded_once_a_second(
    runtime: Factory,
) -> None:
    _, c = runtime()
    activate(c)
    for _ in range(200):  # a viewer's e-stop button held down
        c.request_estop("e-stop (viewer flood)")
        c.execute("estop", {}, VIEWER)
    assert wait(lambda: c.snapshot_data["state"] == "safe_stop")
    assert c.snapshot_data["pump"]["state"] != "running"
    texts = [t for t in log_texts(c, 1000) if "e-stop taken" in t]
    assert 1 <= len(texts) <= 10, texts  # not 400 records
    assert c.execute("reset", {}, OP)["accepted"]  # the holder restarts the rig


def test_a_bad_frame_closes_only_its_own_connection(runtime: Factory) -> None:
    h, c = runtime()
    path = str(h.run_dir / "cmd.sock")
    for bad in (struct.pack(">cI", b"C", 50 * 2**20),  # a 50 MB command announced
                struct.pack(">cI", b"Q", 3) + b"abc",  # an unknown kind
                struct.pack(">cI", b"C", 5) + b"[1,2]"):  # not an object  # fmt: skip
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.connect(path)
        s.sendall(bad)
        s.settimeout(10.0)
        reply = s.recv(4096)
        assert reply[:1] == b"C" and b'"ok":false' in reply
        assert s.recv(4096) == b""  # closed by the runtime
        s.close()
    assert c.execute("reset", {}, OP)["accepted"]  # the runtime and this client go on
    assert c.running


def test_the_door_limits_a_client_s_rate(runtime: Factory) -> None:
    _, c = runtime(door_rate=5.0, door_burst=5.0)
    codes = []
    for _ in range(12):
        try:
            c.execute("select_hole", {"hole_id": None}, OP)
            codes.append(200)
        except CommandError as exc:
            codes.append(exc.status)
    assert codes.count(429) >= 5 and codes[0] == 200
    c.request_estop("never limited")  # the e-stop frame is exempt, and the word needs none
    assert wait(lambda: c.snapshot_data["state"] == "safe_stop")


def test_a_lost_client_connection_stops_its_jogs(runtime: Factory) -> None:
    h, c = runtime()
    activate(c)
    assert c.execute("operation", {"mode": "manual"}, OP)["accepted"]
    other = h.client()
    assert other.execute("jog", {"actuator": "tilt", "lever": 0.3}, OP, "ws-9")["accepted"]
    assert wait(lambda: "tilt" in c.snapshot_data["jog"], 5.0)
    other.close()  # the HMI server that held the jog went away
    assert wait(lambda: "tilt" not in c.snapshot_data["jog"], 5.0)
    assert any("connection to the runtime lost" in t for t in log_texts(c))


def test_a_loop_error_leaves_a_safe_state(runtime: Factory) -> None:
    h, c = runtime()
    activate(c)

    class Broken:
        state = "running"
        ended = False

        def on_tick(self) -> None:
            raise RuntimeError("boom")

        def status(self) -> dict[str, Any]:
            return {}

    h.host.runner = Broken()
    assert wait(lambda: not c.running)
    assert c.snapshot_data["state"] == "safe_stop"
    assert "runtime error: RuntimeError: boom" in c.snapshot_data["state_reason"]
    assert "boom" in c.snapshot_data["error"]


def test_max_clients_refuses_the_next_connection(runtime: Factory) -> None:
    h, _c = runtime(max_clients=2)
    c2 = h.client()
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(str(h.run_dir / "cmd.sock"))
    s.settimeout(10.0)
    data = s.recv(4096)
    assert b"2 clients already" in data
    s.close()
    assert c2.execute("select_hole", {"hole_id": None}, OP)["accepted"]
    c2.close()


def test_frames_of_the_wire_helpers_match_the_host(runtime: Factory) -> None:
    h, _c = runtime()
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(str(h.run_dir / "cmd.sock"))
    s.sendall(wire.encode({"op": "ping", "id": 7}))
    s.settimeout(10.0)
    buf = s.recv(4096)
    _, n = wire.head(buf)
    msg = wire.decode(buf[wire.HEAD_SIZE : wire.HEAD_SIZE + n])
    assert msg["id"] == 7 and msg["ok"] and msg["t_rig"] >= 0.0
    s.close()


def test_an_injected_fault_is_repaired_and_cleared_by_a_reset(runtime: Factory) -> None:
    """Issue 19: after inject_fault and reset the joint stayed in fault until a restart."""
    _, c = runtime()
    activate(c)

    def mode(name: str) -> str:
        return next(j["mode"] for j in c.snapshot_data["joints"] if j["name"] == name)

    assert c.execute("inject_fault", {"actuator": "tilt", "kind": "open_wire"}, OP)["accepted"]
    assert wait(lambda: mode("tilt") == "fault", 10.0)
    c.execute("reset", {}, OP)
    time.sleep(0.3)
    assert mode("tilt") == "fault"  # the wire is still open: the reset cannot clear it
    ack = c.execute("clear_fault", {"actuator": "tilt"}, OP)
    assert ack["accepted"] and "pos.tilt" in ack["reason"]
    time.sleep(0.3)  # the repaired sensor's next samples (the reset checks them)
    assert c.execute("reset", {}, OP)["accepted"]
    assert wait(lambda: mode("tilt") != "fault", 10.0), c.snapshot_data["joints"]
    activate(c)
    q = list(c.snapshot_data["q_measured"])
    q[0] += 0.05
    ack = c.execute("move_joints", {"q": q, "mode": "sync"}, OP)
    assert ack["accepted"], ack
    assert wait(lambda: (c.snapshot_data["last_move"] or {}).get("state") == "done", 60.0)
