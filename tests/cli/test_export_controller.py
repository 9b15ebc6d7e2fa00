"""`jumboctl sim export-controller` (jumboctl.cli._export_controller)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from jumboctl.cli.main import app


def _run(*args: str, code: int = 0):  # type: ignore[no-untyped-def]
    res = CliRunner().invoke(app, ["sim", "export-controller", *args])
    assert res.exit_code == code, (res.stdout, res.stderr, res.exception)
    if code == 2:
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: ")
        assert "Traceback" not in res.stdout + res.stderr
    return res


@pytest.mark.parametrize(
    ("scenario", "fmt", "files", "inference"),
    [
        ("paper", "c", ["fuzzy_pid.c", "fuzzy_pid.h", "fuzzy_pid_fis.c", "fuzzy_pid_fis.h"],
         "exact inference"),
        ("jumbo_lift", "c", ["fuzzy_pid.c", "fuzzy_pid.h", "fuzzy_pid_fis.c", "fuzzy_pid_fis.h"],
         "exact inference"),
        ("paper", "st", ["fuzzy_pid.st"], "exact inference"),
        ("paper", "plcopen", ["fuzzy_pid.xml"], "exact inference"),
    ],
)
def test_export_controller_writes_the_scenario_controller(
    tmp_path: Path, scenario: str, fmt: str, files: list[str], inference: str
) -> None:
    doc = json.loads(
        _run(scenario, "--format", fmt, "-o", str(tmp_path), "--json").stdout
    )
    assert sorted(Path(f).name for f in doc["files"]) == files
    assert doc["inference"] == inference
    if fmt == "c":
        src = (tmp_path / "fuzzy_pid.c").read_text()
        from jumboctl.sim import load_scenario

        kp0 = float(load_scenario("paper").controller.pid["kp"])
        kp = repr(kp0) if scenario == "paper" else None
        if kp:
            assert f"#define PRM_KP0 ({kp})" in src  # the scenario's base gain


def test_export_controller_bad_input(tmp_path: Path) -> None:
    err = _run("nope", "-o", str(tmp_path), code=2).stderr
    assert "scenario" in err
    f = tmp_path / "f"
    f.write_text("keep")
    _run("paper", "-o", str(f), code=2)
    assert f.read_text() == "keep"
