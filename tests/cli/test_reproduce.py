"""`jumboctl reproduce` end to end in a temporary directory."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from jumboctl.cli.main import app
from jumboctl.sim import METRIC_NAMES

runner = CliRunner()


def test_reproduce_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "out"
    jf = tmp_path / "r.json"
    res = runner.invoke(app, ["reproduce", "--outdir", str(out), "--json", str(jf)])
    assert res.exit_code in (0, 1), res.output
    files = ["fig8a_step.png", "fig8b_impact.png", "paper_detail.png", "fig8_mechanism.png"]
    for f in [*files, "jumbo_lift.png"]:
        assert (out / f).stat().st_size > 5000, f
    report = (out / "report.md").read_text()
    assert "| rise time" in report and "Assumptions" in report
    data = json.loads(jf.read_text())
    papers = {n: s for n, s in data["scenarios"].items() if s["paper_scenario"]}
    assert set(papers) == {"paper", "paper_linear"}
    # exit 0 exactly when one paper scenario holds every band and jumbo_lift holds its own
    ok = any(s["passed"] for s in papers.values()) and data["scenarios"]["jumbo_lift"]["passed"]
    assert data["passed"] is ok
    assert res.exit_code == (0 if ok else 1), res.output

    # the paper scenario drawn as Figure 8: the first passing, else the one holding most checks
    def held(n: str) -> tuple[bool, int]:
        return papers[n]["passed"], sum(c["passed"] for c in papers[n]["checks"])

    drawn = max(papers, key=held)
    other = ({"paper", "paper_linear"} - {drawn}).pop()
    assert (out / f"{other}.png").stat().st_size > 5000
    assert f"drawn for scenario `{drawn}`" in report
    assert papers[drawn]["mechanism"]["kp_rise_mean"] > papers[drawn]["mechanism"]["kp0"]
    for s in papers.values():
        assert len(s["sensitivity"]) > 10
    for name in ("paper", "paper_linear", "jumbo_lift"):
        for c in ("fuzzy", "pid"):
            entry = data["scenarios"][name]["controllers"][c]
            for key in METRIC_NAMES:
                assert key in entry
            series = entry["series"]
            assert len(series["t"]) == len(series["y"]) == len(series["r"]) == len(series["u"])
            assert series["t"][1] - series["t"][0] > 0.0


def test_reproduce_exits_1_when_a_band_fails(tmp_path: Path) -> None:
    # a copy of the paper scenario with an impossible band: the command must exit 1
    from jumboctl.sim import scenario_path

    src = scenario_path("paper")
    text = src.read_text().replace(
        'joint = "joints/paper.toml"', f'joint = "{src.parent}/joints/paper.toml"'
    )
    text += '\n[[checks]]\ncontroller = "pid"\nmetric = "rise_time"\ntarget = 99.0\ntol = 0.1\n'
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    res = runner.invoke(
        app, ["reproduce", "--outdir", str(tmp_path / "o"), "--scenario", str(bad), "--no-figures"]
    )
    assert res.exit_code == 1, res.output
    assert "FAIL" in (tmp_path / "o" / "report.md").read_text()


def test_reproduce_refuses_an_unknown_inference(tmp_path: Path) -> None:
    res = runner.invoke(
        app, ["reproduce", "--outdir", str(tmp_path / "o"), "--inference", "fast", "--no-figures"]
    )
    assert res.exit_code == 2
    assert "--inference 'fast'" in res.output and "'exact' or 'table'" in res.output
    assert not (tmp_path / "o").exists()  # refused before anything was written


def test_reproduce_with_the_table_reports_the_exact_run_beside_it(tmp_path: Path) -> None:
    out = tmp_path / "o"
    jf = tmp_path / "r.json"
    args = ["reproduce", "--outdir", str(out), "--scenario", "paper_linear", "--no-figures"]
    res = runner.invoke(app, [*args, "--inference", "table", "--json", str(jf)])
    assert res.exit_code in (0, 1), res.output
    s = json.loads(jf.read_text())["scenarios"]["paper_linear"]
    assert s["inference"] == "table 61×61"
    assert s["alternate_inference"]["inference"] == "exact"
    assert "fuzzy PID, exact" in (out / "report.md").read_text()


def test_reproduce_unwritable_outdir_is_one_line_not_a_traceback(tmp_path: Path) -> None:
    # regression: --outdir naming an existing regular file raised FileExistsError
    blocker = tmp_path / "afile"
    blocker.write_text("")
    res = runner.invoke(
        app, ["reproduce", "--outdir", str(blocker), "--scenario", "paper", "--no-figures"]
    )
    assert res.exit_code == 2, res.output
    assert isinstance(res.exception, SystemExit)
    assert "cannot access file" in res.output


def test_reproduce_json_is_strict_when_a_series_holds_nan(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # regression: a diverged run's NaN samples were written as the non-JSON token NaN
    import dataclasses

    import numpy as np

    import jumboctl.sim.reproduce as rp

    real = rp.run_scenario

    def diverged(name, inference=None):  # type: ignore[no-untyped-def]
        o = real(name, inference)
        y = o.results["pid"].y.copy()
        y[-50:] = np.nan
        o.results["pid"] = dataclasses.replace(o.results["pid"], y=y)
        return o

    monkeypatch.setattr(rp, "run_scenario", diverged)
    jf = tmp_path / "r.json"
    rp.reproduce(tmp_path / "o", ["paper"], json_path=jf, figures=False)

    def no_constants(token: str) -> None:
        raise AssertionError(f"non-strict JSON token {token}")

    data = json.loads(jf.read_text(), parse_constant=no_constants)
    assert data["scenarios"]["paper"]["controllers"]["pid"]["series"]["y"][-1] is None
