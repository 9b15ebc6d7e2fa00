"""`jumboctl bus`: run over the virtual bus, nodes, eds, log, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import canopen
import pytest
from _badinput import error_line, invoke


def test_run_json_with_a_move_and_a_log(tmp_path: Path) -> None:
    log = tmp_path / "bus.log"
    res = invoke(
        ["bus", "run", "--channel", "cli-run", "--duration", "12", "--to", "4", "8", "0.5", "3",
         "-8", "-4", "0.4", "--log", str(log), "--json"]
    )  # fmt: skip
    assert res.exit_code == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["started"] and out["move"]["state"] == "done"
    assert out["bus"]["sync_misses"] == 0 and out["bus"]["unknown_cob_ids"] == 0
    assert len(out["nodes"]) == 30 and not any(v["lost"] for v in out["nodes"])
    dec = invoke(["bus", "log", str(log), "--limit", "50", "--json"])
    assert dec.exit_code == 0, dec.stderr
    d = json.loads(dec.stdout)
    assert len(d["frames"]) == 50 and d["unknown"] == 0 and d["malformed"] == 0


def test_run_with_a_killed_node_reports_the_loss() -> None:
    res = invoke(["bus", "run", "--channel", "cli-kill", "--duration", "1", "--kill-node",
                  "100@0.3", "--json"])  # fmt: skip
    assert res.exit_code == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["state"] == "safe_stop"
    assert {"code": "BUS_NODE_MISSING", "source": "pump", "state": "UNACK"} in out["alarms"]
    assert [v["name"] for v in out["nodes"] if v["lost"]] == ["pump"]


def test_nodes_lists_states_and_heartbeat_ages() -> None:
    res = invoke(["bus", "nodes", "--channel", "cli-nodes", "--json"])
    assert res.exit_code == 0, res.stderr
    views = json.loads(res.stdout)["nodes"]
    assert all(v["state"] == "OPERATIONAL" for v in views)
    assert all(0.0 <= v["heartbeat_age"] <= 0.05 + 1e-9 for v in views)


def test_eds_writes_files_canopen_reads(tmp_path: Path) -> None:
    res = invoke(["bus", "eds", "--output", str(tmp_path / "eds"), "--json"])
    assert res.exit_code == 0, res.stderr
    files = json.loads(res.stdout)["files"]
    assert len(files) == 30
    for f in files:
        d = canopen.import_od(f["file"], f["node_id"])
        assert 0x1018 in d and 0x1017 in d


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["bus", "run", "--interface", "nosuchbus"], "--interface"),
        (["bus", "run", "--kill-node", "pump"], "NODE@T"),
        (["bus", "run", "--kill-node", "boiler@1"], "--kill-node node"),
        (["bus", "run", "--kill-node", "pump@-1"], "--kill-node"),
        (["bus", "run", "--duration", "nan"], "--duration"),
        (["bus", "run", "--sync-period", "0.0015"], "sync_period"),
        (["bus", "run", "--bitrate", "5"], "--bitrate"),
        (["bus", "run", "--layout", "star"], "layout"),
        (["bus", "eds", "--output", "/tmp/x", "--layout", "star"], "--layout"),
        (["bus", "log", "/dev/null", "--layout", "star"], "--layout"),
        (["bus", "nodes", "--layout", "star"], "--layout"),
        (["bus", "log", "/nonexistent/bus.log"], "bus.log"),
        (["bus", "log", "/dev/zero"], "limit"),
    ],
)
def test_bad_input_is_one_line_exit_2(args: list[str], phrase: str) -> None:
    assert phrase in error_line(invoke(args))


def test_a_malformed_log_names_the_line(tmp_path: Path) -> None:
    p = tmp_path / "x.log"
    p.write_text("(1.0) vcan0 080#\nnot a frame\n")
    line = error_line(invoke(["bus", "log", str(p)]))
    assert "x.log:2" in line


def test_rig_move_over_the_virtual_bus(tmp_path: Path) -> None:
    res = invoke(
        ["rig", "move", "--to", "4", "8", "0.5", "3", "-8", "-4", "0.4", "--bus", "virtual",
         "--db", str(tmp_path / "r.db"), "--json"]
    )  # fmt: skip
    assert res.exit_code == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["move"]["state"] == "done"
    assert out["collar_error_true_m"] <= 0.02
    assert out["supply_min_Pa"] is None  # the bus master sees no plant internals


def test_rig_move_bus_other_than_virtual_is_refused(tmp_path: Path) -> None:
    args = ["rig", "move", "--to", "4", "8", "0.5", "3", "-8", "-4", "0.4", "--bus", "can0"]
    line = error_line(invoke([*args, "--db", str(tmp_path / "r.db")]))
    assert "--bus" in line


def test_hardware_interfaces_are_chosen_by_configuration() -> None:
    """--interface/--channel/--bitrate become python-can Bus arguments (not opened here)."""
    from jumboctl.cli.bus import _bus_kw
    from jumboctl.errors import ParameterError

    assert _bus_kw("socketcan", "can0", 500000) == {
        "interface": "socketcan", "channel": "can0", "bitrate": 500000,
    }  # fmt: skip
    assert _bus_kw("pcan", "PCAN_USBBUS1", None) == {  # 1 Mbit/s unless told otherwise
        "interface": "pcan", "channel": "PCAN_USBBUS1", "bitrate": 1_000_000,
    }  # fmt: skip
    assert _bus_kw("virtual", None, None) == {"interface": "virtual", "channel": "jumboctl"}
    with pytest.raises(ParameterError, match="--channel"):
        _bus_kw("kvaser", None, None)


def test_layout_on_eds_log_and_nodes(tmp_path: Path) -> None:
    """--layout axis: 13 EDS files, the nodes of that layout, and an axis log decoded with the
    axis table (no unknown or malformed frame); NMT and SDO named, a boot-up not a heartbeat."""
    res = invoke(["bus", "eds", "--output", str(tmp_path / "eds"), "--layout", "axis", "--json"])
    assert res.exit_code == 0, res.stderr
    files = json.loads(res.stdout)["files"]
    assert len(files) == 13 and {f["node"] for f in files} >= {"axis.tilt", "pump", "panel"}
    res = invoke(["bus", "nodes", "--channel", "cli-nodes-axis", "--layout", "axis", "--json"])
    assert res.exit_code == 0, res.stderr
    assert len(json.loads(res.stdout)["nodes"]) == 13
    log = tmp_path / "axis.log"
    res = invoke(["bus", "run", "--channel", "cli-axis", "--layout", "axis", "--duration", "0.3",
                  "--log", str(log), "--json"])  # fmt: skip
    assert res.exit_code == 0, res.stderr
    dec = invoke(["bus", "log", str(log), "--layout", "axis", "--limit", "100000", "--json"])
    assert dec.exit_code == 0, dec.stderr
    d = json.loads(dec.stdout)
    assert d["unknown"] == 0 and d["malformed"] == 0
    nmt = [f for f in d["frames"] if f["kind"] == "nmt"]
    assert nmt[0]["nmt"] == "reset communication" and nmt[0]["node"] == "all"
    assert {"start", "stop"} <= {f["nmt"] for f in nmt}
    boots = [f for f in d["frames"] if f["kind"] == "heartbeat" and f["state"] == "boot-up"]
    assert {f["node"] for f in boots} == {f["node"] for f in files}
    sdo = [f for f in d["frames"] if f["kind"] == "sdo"]
    assert any(f["sdo"] == "upload response" and f["index"] == "0x1000" and f["value"] == 408
               for f in sdo)  # fmt: skip
    text = invoke(["bus", "log", str(log), "--layout", "axis", "--limit", "400"])
    assert "reset communication" in text.stdout and "upload request 0x1000.0" in text.stdout


def test_run_json_states_the_bit_rate_and_the_joint_modes() -> None:
    res = invoke(["bus", "run", "--channel", "cli-modes", "--duration", "1", "--kill-node",
                  "valve.tilt@0.3", "--json"])  # fmt: skip
    assert res.exit_code == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["bus"]["bitrate"] == 1_000_000 and 0 < out["bus"]["load_at_bitrate"] < 0.5
    modes = {j["name"]: j["mode"] for j in out["joints"]}
    assert modes["tilt"] == "fault" and modes["swing"] != "fault"
