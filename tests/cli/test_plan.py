"""`jumboctl plan` commands through typer's CliRunner."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from jumboctl.cli.main import app
from jumboctl.plan import example_plan, load_plan

runner = CliRunner()


def _json(args: list[str]) -> dict:
    r = runner.invoke(app, ["plan", *args, "--json"])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_design_writes_a_valid_plan(tmp_path: Path) -> None:
    out = tmp_path / "plan.xml"
    d = _json(["design", "--width", "6", "--height", "5.5", "--round-length", "4.5",
               "--output", str(out)])  # fmt: skip
    assert d["summary"]["holes"] == load_plan(out).n_holes
    assert any("Langefors" in r for r in d["rationale"])
    v = _json(["validate", str(out)])
    assert v["valid"] and v["errors"] == 0


def test_show_example_matches_library() -> None:
    s = _json(["show", "example"])
    assert s["holes"] == example_plan().n_holes
    assert len(s["hole_list"]) == s["holes"]


def test_export_formats(tmp_path: Path) -> None:
    for suf in ("json", "csv", "xml"):
        out = tmp_path / f"p.{suf}"
        r = runner.invoke(app, ["plan", "export", "example", "-o", str(out)])
        assert r.exit_code == 0, r.output
        assert load_plan(out).n_holes == example_plan().n_holes


def test_validate_reports_errors_exit_1(tmp_path: Path) -> None:
    p = tmp_path / "p.csv"
    p.write_text(
        "# profile_shape = d-shape\n# profile_width_m = 4\n# profile_height_m = 4\n"
        "id,type,collar_x_m,collar_y_m,collar_z_m,toe_x_m,toe_y_m,toe_z_m,diameter_mm\n"
        "A,stoping,0,3.5,2,4.5,3.5,2,45\nB,cut,0,0,2,4.5,0,2,45\n"
    )
    r = runner.invoke(app, ["plan", "validate", str(p), "--json"])
    assert r.exit_code == 1
    out = json.loads(r.stdout)
    assert out["errors"] == 1 and out["findings"][0]["hole"] == "A"


def test_bad_file_one_line_exit_2(tmp_path: Path) -> None:
    p = tmp_path / "bad.xml"
    p.write_text("<DRPPlan xmlns='urn:x'/>")
    r = runner.invoke(app, ["plan", "show", str(p)])
    assert r.exit_code == 2
    assert r.stderr.count("\n") == 1 and "bad.xml" in r.stderr and "Traceback" not in r.output


def test_sequence_all_methods() -> None:
    s = _json(["sequence", "example", "--method", "all"])
    t = {r["method"]: r["total_positioning_s"] for r in s["sequences"]}
    assert set(t) == {"lkh", "nearest", "rows", "plan"}
    assert t["lkh"] < t["nearest"]


def test_round_cli_pid_and_resume(tmp_path: Path) -> None:
    plan = example_plan()
    sub = plan.with_holes([h for i, h in enumerate(plan.holes) if i % 12 == 0])
    from jumboctl.plan import save_plan

    p = save_plan(sub, tmp_path / "p.csv")
    db = tmp_path / "r.db"
    args = ["round", str(p), "--controller", "pid", "--db", str(db), "--outdir",
            str(tmp_path / "o"), "--max-holes", "2", "--drill-model", "side", "--json"]  # fmt: skip
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["state"] == "interrupted" and out["holes_drilled"] == 2
    r = runner.invoke(app, ["round", "--resume", str(db), "--outdir", str(tmp_path / "o"),
                            "--json"])  # fmt: skip
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["state"] == "done" and out["holes_drilled"] == sub.n_holes
    assert Path(out["files"]["report"]).is_file()


def test_round_cli_errors(tmp_path: Path) -> None:
    r = runner.invoke(app, ["round"])
    assert r.exit_code == 2 and "exactly one of PLAN or --resume" in r.stderr
    r = runner.invoke(app, ["round", "example", "--inject-fault", "nonsense"])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1
    r = runner.invoke(app, ["round", "--resume", str(tmp_path / "none.db")])
    assert r.exit_code == 2 and "no such status memory" in r.stderr
