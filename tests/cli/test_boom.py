"""`jumboctl boom` commands through typer's CliRunner."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from _badinput import error_line, invoke
from typer.testing import CliRunner

from jumboctl.boom._kinematics import fk
from jumboctl.boom._model import load_boom, q_from_edge
from jumboctl.cli.main import app

runner = CliRunner()
BOOM = load_boom()
Q_EDGE = ["10", "20", "1.0", "0", "-20", "-10", "0.9"]


def _json(args: list[str]) -> dict:
    r = runner.invoke(app, ["boom", *args, "--json"])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_fk_json_matches_the_library_and_uses_degrees() -> None:
    out = _json(["fk", *Q_EDGE, "--travel", "1.5"])
    pose = fk(BOOM, q_from_edge([float(v) for v in Q_EDGE]), 1.5)
    np.testing.assert_allclose(out["collar_m"], pose.collar, atol=1e-6)
    np.testing.assert_allclose(out["bit_m"], pose.bit, atol=1e-6)
    assert out["joints"][0]["value"] == pytest.approx(10.0)
    assert out["joints"][0]["unit"] == "deg" and out["joints"][2]["unit"] == "m"
    assert len(out["joints"]) == 7


def test_fk_parallel_holding_points_along_the_tunnel_axis() -> None:
    out = _json(["fk", "15", "25", "1", "0", "0", "0", "0.5", "--parallel"])
    np.testing.assert_allclose(out["direction"], [1, 0, 0], atol=1e-8)
    assert out["joints"][4]["value"] == pytest.approx(-25.0)


def test_fk_human_output_and_range_error() -> None:
    r = runner.invoke(app, ["boom", "fk", *Q_EDGE])
    assert r.exit_code == 0 and "collar point" in r.stdout
    line = error_line(invoke(["boom", "fk", "100", "0", "0", "0", "0", "0", "0"]))
    assert "boom_swing" in line and "-45 .. 45 deg" in line
    line = error_line(invoke(["boom", "fk", "1", "2", "3"]))
    assert "7 joint values" in line


def test_ik_round_trip_through_the_cli() -> None:
    out = _json(["ik", "--collar", "7.5", "-1.2", "1.5", "--direction", "1", "0.05", "0"])
    assert out["reachable"]
    q = q_from_edge(out["q"])
    pose = fk(BOOM, q)
    np.testing.assert_allclose(pose.collar, [7.5, -1.2, 1.5], atol=1e-3)
    u = np.array([1, 0.05, 0]) / np.hypot(1, 0.05)
    assert math.degrees(math.acos(min(1.0, pose.direction @ u))) < 0.1


def test_ik_unreachable_exits_nonzero_with_the_reason() -> None:
    # an unreachable hole is a result, not bad input: exit 1, still one line and no traceback
    res = invoke(["boom", "ik", "--collar", "14", "0", "0"])
    assert res.exit_code == 1 and res.exception is None and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert "unreachable" in lines[0] and "boom_extension" in lines[0]
    r = runner.invoke(app, ["boom", "ik", "--collar", "14", "0", "0", "--json"])
    assert r.exit_code == 1
    out = json.loads(r.stdout)
    assert out["reachable"] is False and out["position_error_m"] > 0.1


def test_ik_in_the_tunnel_frame_with_a_rig_pose() -> None:
    args = ["ik", "--collar", "107.5", "2.0", "3.0", "--rig-pose", "100", "2", "0", "0", "0", "0"]
    out = _json(args)
    # a level rig at (100, 2, 0): the hole is 7.5 m ahead, 3.0 - 1.8 m above the pivot
    np.testing.assert_allclose(out["target_collar_m"], [7.5, 0.0, 1.2], atol=1e-9)


def test_coverage_json_and_plot(tmp_path: Path) -> None:
    png = tmp_path / "face.png"
    out = _json(["coverage", "--standoff", "7.5", "--resolution", "0.5", "--plot", str(png)])
    assert out["grid"] == [21, 17]
    # the area is the reachable grid points times the cell (0.5 m)^2; the 10 x 8 m face is not
    # all reachable from 7.5 m (its corners are out of reach), and the CLI reports the library
    assert out["area_m2"] == pytest.approx(out["reachable_points"] * 0.25)
    assert 0 < out["reachable_points"] < out["points"] == 21 * 17
    from jumboctl.boom._coverage import coverage, horseshoe_profile
    from jumboctl.boom._model import load_boom

    lib = coverage(
        load_boom(),
        7.5,
        width=10.0,
        height=8.0,
        resolution=0.5,
        profile=horseshoe_profile(10.0, 8.0),
    ).summary()
    assert out["area_m2"] == lib["area_m2"]
    assert out["profile_covered_fraction"] == lib["profile_covered_fraction"]
    assert 0 < out["profile_covered_fraction"] <= 1
    assert png.read_bytes()[:4] == b"\x89PNG"
    look = _json(["coverage", "--resolution", "0.5", "--lookout", "3", "--no-profile"])
    assert look["lookout_deg"] == pytest.approx(3.0)
    assert "profile_covered_fraction" not in look


def test_coverage_bad_argument() -> None:
    line = error_line(invoke(["boom", "coverage", "--resolution", "-1"]))
    assert "resolution" in line


def test_draw_writes_png(tmp_path: Path) -> None:
    png = tmp_path / "boom.png"
    out = _json(["draw", *Q_EDGE, "--output", str(png), "--views", "side,3d"])
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert out["output"] == str(png)
    line = error_line(invoke(["boom", "draw", *Q_EDGE, "--views", "front"]))
    assert "--views" in line


# ------------------------------------------------------------------ regressions (QA pass)


def test_coverage_huge_grid_is_refused_instead_of_running_for_minutes() -> None:
    # --resolution 0.001 meant an 80-million-point grid: > 10 min and > 4 GB before the fix
    line = error_line(invoke(["boom", "coverage", "--resolution", "0.001"]))
    assert "'--resolution'" in line and "at most" in line


def test_coverage_lookout_error_is_in_degrees() -> None:
    line = error_line(invoke(["boom", "coverage", "--lookout", "90"]))
    assert "= 90.0" in line and "1.57" not in line


def test_coverage_json_is_strict_when_nothing_is_reachable() -> None:
    r = runner.invoke(
        app, ["boom", "coverage", "--standoff", "100", "--resolution", "0.5", "--json"]
    )
    assert r.exit_code == 0, r.output
    assert "NaN" not in r.stdout
    out = json.loads(r.stdout)
    assert out["reachable_points"] == 0 and out["extents_m"]["y_min"] is None
    r = runner.invoke(app, ["boom", "coverage", "--standoff", "100", "--resolution", "0.5"])
    assert "nan" not in r.stdout and "no point of the face is reachable" in r.stdout


def test_joint_errors_name_the_1_based_argument() -> None:
    line = error_line(invoke(["boom", "fk", "10", "20", "1.0", "0", "-20", "-10", "5"]))
    assert "Q7 (feed_extension)" in line and "q[6]" not in line
    r = runner.invoke(app, ["boom", "fk", "100", "0", "0", "0", "0", "0", "0"])
    assert "Q1 (boom_swing)" in r.output and "= 100.0" in r.output


@pytest.mark.parametrize(
    "extra", [["--travel", "100"], ["--travel", "-1"], ["--standoff", "nan"], ["--standoff", "-5"]]
)
def test_draw_validated_travel_and_standoff(tmp_path: Path, extra: list[str]) -> None:
    png = tmp_path / "b.png"
    line = error_line(invoke(["boom", "draw", *Q_EDGE, "-o", str(png), *extra]))
    assert f"'{extra[0]}'" in line
    assert not png.exists()


def test_ik_non_finite_collar_is_reported_as_a_list() -> None:
    line = error_line(invoke(["boom", "ik", "--collar", "nan", "0", "0"]))
    assert "'--collar'" in line and "array(" not in line


def test_unwritable_png_is_one_line_naming_the_file() -> None:
    line = error_line(invoke(["boom", "draw", *Q_EDGE, "-o", "/nonexistent/dir/x.png"]))
    assert "/nonexistent/dir/x.png" in line and "Errno" not in line


def test_joint_table_is_not_truncated_and_motor_load_is_a_torque() -> None:
    r = runner.invoke(app, ["boom", "fk", *Q_EDGE])
    assert "boom_extension" in r.stdout and "rotation_motor" in r.stdout and "…" not in r.stdout
    out = _json(["fk", *Q_EDGE])
    rows = {row["joint"]: row for row in out["joints"]}
    assert rows["feed_rotation"]["actuator_force_unit"] == "N*m"
    assert rows["boom_extension"]["actuator_force_unit"] == "N"
    assert "-0.0" not in json.dumps(out["direction"])


def test_rig_pose_pitch_error_is_in_degrees() -> None:
    line = error_line(
        invoke(
            ["boom", "ik", "--collar", "7.5", "0", "0", "--rig-pose", "0", "0", "0", "0", "90", "0"]
        )
    )
    assert "'--rig-pose PITCH' = 90.0" in line and "90 deg" in line
    assert "1.57" not in line


def test_draw_json_is_the_whole_pose(tmp_path: Path) -> None:
    # draw --json printed only output, collar, direction and bit (no azimuth, elevation, frame)
    out = _json(["draw", *Q_EDGE, "-o", str(tmp_path / "b.png"), "--views", "side"])
    fk_out = _json(["fk", *Q_EDGE])
    for key in ("collar_m", "azimuth_deg", "elevation_deg", "height_above_floor_m", "tool_frame"):
        assert out[key] == fk_out[key]


def test_ik_huge_direction_is_normalised_without_overflow() -> None:
    # --direction 1e308 1e308 0 overflowed the norm and solved for a feed 45 deg off; it is the
    # same direction as 1 1 0 and must give the same solution
    big = _json(["ik", "--collar", "7.5", "1", "1.5", "--direction", "1e308", "1e308", "0"])
    unit = _json(["ik", "--collar", "7.5", "1", "1.5", "--direction", "1", "1", "0"])
    assert big["target_direction"] == pytest.approx([2**-0.5, 2**-0.5, 0.0], abs=1e-8)
    assert big["q"] == unit["q"]
    pose = fk(BOOM, q_from_edge(big["q"]))
    assert pose.direction @ np.array([2**-0.5, 2**-0.5, 0.0]) == pytest.approx(1.0, abs=1e-9)
    tiny = _json(["ik", "--collar", "7.5", "1", "1.5", "--direction", "1e-300", "1e-300", "0"])
    assert tiny["q"] == unit["q"]


def test_urdf_writes_a_file_pinocchio_loads_and_prints_json(tmp_path: Path) -> None:
    import pinocchio as pin

    f = tmp_path / "boom.urdf"
    out = _json(["urdf", "-o", str(f)])
    assert out["movable_joints"] == 8 and out["booms"] == ["boom"]
    assert out["mass_kg"] == pytest.approx(BOOM.params.body_mass.sum() + BOOM.params.drill[0])
    model = pin.buildModelFromUrdf(str(f))
    assert model.nq == 8
    out = _json(["urdf", "--carrier", "two_boom", "-o", str(tmp_path / "rig.urdf")])
    assert out["booms"] == ["left", "right"] and out["movable_joints"] == 16
    assert pin.buildModelFromUrdf(str(tmp_path / "rig.urdf")).nq == 16


def test_urdf_bad_suffix_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    line = error_line(invoke(["boom", "urdf", "-o", str(tmp_path / "boom.txt")]))
    assert "suffix" in line
    assert not (tmp_path / "boom.txt").exists()
    line = error_line(invoke(["boom", "urdf", "--carrier", "nope", "-o", str(tmp_path / "a.urdf")]))
    assert "nope" in line and not (tmp_path / "a.urdf").exists()
