"""`jumboctl round --booms N / --carrier NAME` through typer's CliRunner (the single-boom
round's own tests are in test_plan.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from jumboctl.cli.main import app
from jumboctl.plan import example_plan, save_plan

runner = CliRunner()


def _plan(tmp_path: Path) -> Path:
    p = example_plan()
    sub = p.with_holes([p.hole(i) for i in ("STO02", "STO06")])
    return save_plan(sub, tmp_path / "p.csv")


def test_round_on_two_booms_json(tmp_path: Path) -> None:
    args = ["round", str(_plan(tmp_path)), "--booms", "2", "--db", str(tmp_path / "r.db"),
            "--outdir", str(tmp_path / "o"), "--time-limit", "0.3", "--json"]  # fmt: skip
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    c = out["carrier"]
    assert out["state"] == "done" and out["holes_drilled"] == 2
    assert c["name"] == "two_boom" and c["booms"] == 2
    assert [b["name"] for b in c["per_boom"]] == ["left", "right"]
    assert [b["holes_drilled"] for b in c["per_boom"]] == [1, 1]  # STO06 left, STO02 right
    assert c["collision_samples"] == 0
    assert c["min_distance_true_m"]["boom_boom_m"] >= c["stop_distance_m"]
    assert out["round_time_s"] == c["round_time_s"] > 0
    assert json.loads(Path(out["files"]["summary"]).read_text())["carrier"]["booms"] == 2
    assert "## Booms: carrier two\\_boom" in Path(out["files"]["report"]).read_text()


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--booms", "5"], "--booms"),
        (["--booms", "2", "--carrier", "two_boom"], "one of them"),
        (["--booms", "2", "--bus", "virtual"], "--bus"),
        (["--booms", "2", "--max-holes", "2"], "--max-holes"),
        (["--booms", "2", "--allocation", "greedy"], "--allocation"),
        (["--booms", "2", "--drill-time-scale", "0"], "--drill-time-scale"),
        (["--booms", "2", "--time-limit", "-1"], "--time-limit"),
        (["--carrier", "no_such_carrier"], "carrier"),
    ],
)
def test_round_on_booms_bad_input(tmp_path: Path, extra: list[str], needle: str) -> None:
    r = runner.invoke(app, ["round", "example", "--db", str(tmp_path / "r.db"), "--outdir",
                            str(tmp_path / "o"), *extra])  # fmt: skip
    assert r.exit_code == 2, r.output
    assert needle in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "r.db").exists()
