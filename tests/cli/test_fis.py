"""Tests of the `jumboctl fis` command group (jumboctl.cli.fis) through typer's CliRunner."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from jumboctl.cli.main import app
from jumboctl.fuzzy._fisfile import read_fis
from jumboctl.fuzzy.paper import paper_fuzzy_pid
from jumboctl.fuzzy.plots import surface_grid

DATA = Path(__file__).parents[1] / "fuzzy" / "data"
TIPPER = str(DATA / "tipper.fis")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def run():  # type: ignore[no-untyped-def]
    runner = CliRunner()

    def invoke(*args: str, code: int = 0):  # type: ignore[no-untyped-def]
        result = runner.invoke(app, ["fis", *args])
        assert result.exit_code == code, (result.stdout, result.stderr, result.exception)
        if code == 2:  # every error: exit 2, one line on stderr, no traceback
            lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
            assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
            assert "Traceback" not in result.stdout + result.stderr
            assert not isinstance(result.exception, Exception) or isinstance(
                result.exception, SystemExit
            ), result.exception
        return result

    return invoke


def _is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == PNG_MAGIC


# ------------------------------------------------------------------------------ show


def test_show_json_matches_the_library(run) -> None:  # type: ignore[no-untyped-def]
    doc = json.loads(run("show", TIPPER, "--json").stdout)
    fis = read_fis(TIPPER)
    assert doc["name"] == "tipper" and doc["type"] == "mamdani"
    assert [v["name"] for v in doc["inputs"]] == ["service", "food"]
    assert doc["inputs"][0]["mfs"][0] == {"name": "poor", "type": "gaussmf", "params": [1.5, 0.0]}
    np.testing.assert_array_equal(doc["rule_matrix"], fis.rule_matrix())
    assert doc["rules"][0]["text"] == "IF service IS poor OR food IS rancid THEN tip IS cheap"


def test_show_paper_lists_rules_in_words_and_matrix(run) -> None:  # type: ignore[no-untyped-def]
    out = run("show", "paper").stdout
    fis = paper_fuzzy_pid()
    assert "IF e IS NB AND ec IS NB THEN dKp IS" in out
    assert out.count("(1) : 1") == len(fis.rules) == 49
    doc = json.loads(run("show", "paper", "--json").stdout)
    assert len(doc["rules"]) == 49 and len(doc["outputs"]) == 3


# ------------------------------------------------------------------------------ eval


def test_eval_json_reproduces_matlab_tipper(run) -> None:  # type: ignore[no-untyped-def]
    for x, matlab in (((2, 1), 7.0169), ((4, 5), 14.4585), ((7, 8), 20.3414)):
        doc = json.loads(run("eval", TIPPER, *map(str, x), "--json").stdout)
        assert doc["outputs"] == ["tip"] and doc["x"] == [list(map(float, x))]
        assert round(doc["y"][0][0], 4) == matlab


def test_eval_accepts_negative_numbers_and_agrees_with_library(run) -> None:  # type: ignore[no-untyped-def]
    doc = json.loads(run("eval", "paper", "-1.5", "0.25", "--json").stdout)
    expected = paper_fuzzy_pid().evaluate([-1.5, 0.25])
    np.testing.assert_allclose(doc["y"], expected, rtol=0, atol=1e-12)
    table = run("eval", "paper", "-1.5", "0.25").stdout
    assert "dKp" in table and f"{expected[0, 0]:.6g}" in table


def test_eval_points_option_changes_sampling(run) -> None:  # type: ignore[no-untyped-def]
    fis = read_fis(TIPPER)
    coarse = json.loads(run("eval", TIPPER, "2", "1", "--points", "11", "--json").stdout)
    np.testing.assert_allclose(coarse["y"], fis.evaluate([2, 1], num_sample_points=11), atol=1e-12)
    # The discrete centroid depends on the sample count (MATLAB NumSamplePoints).
    assert abs(coarse["y"][0][0] - 7.0169) > 1e-3


def test_eval_csv_batch_with_and_without_header(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    X = np.array([[2.0, 1.0], [4.0, 5.0], [7.0, 8.0], [0.5, 9.5]])
    expected = read_fis(TIPPER).evaluate(X)
    for header in ("service,food\n", ""):
        src = tmp_path / "in.csv"
        src.write_text(header + "\n".join(f"{a},{b}" for a, b in X) + "\n")
        out = tmp_path / "out.csv"
        run("eval", TIPPER, "--csv", str(src), "--output", str(out))
        rows = out.read_text().splitlines()
        assert rows[0] == "service,food,tip"
        got = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
        np.testing.assert_array_equal(got[:, :2], X)
        np.testing.assert_allclose(got[:, 2:], expected, rtol=0, atol=1e-12)
    # Without --output the CSV goes to stdout; --json gives the same numbers.
    stdout_rows = run("eval", TIPPER, "--csv", str(src)).stdout.splitlines()
    assert len(stdout_rows) == len(X) + 1
    doc = json.loads(run("eval", TIPPER, "--csv", str(src), "--json").stdout)
    np.testing.assert_allclose(doc["y"], expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("content", "line", "phrase"),
    [
        ("service,food\n1,2\n3,x\n", 3, "non-numeric field 'x'"),
        ("1,2\n3,4,5\n", 2, "expected 2 values"),
        ("1,2\n\n3\n", 3, "expected 2 values"),
    ],
)
def test_eval_malformed_csv_names_file_and_line(
    run, tmp_path: Path, content: str, line: int, phrase: str
) -> None:  # type: ignore[no-untyped-def]
    src = tmp_path / "bad.csv"
    src.write_text(content)
    result = run("eval", TIPPER, "--csv", str(src), code=2)
    assert f"{src}:{line}: " in result.stderr and phrase in result.stderr
    assert "Traceback" not in result.stderr + result.stdout


def test_eval_out_of_range_modes(run) -> None:  # type: ignore[no-untyped-def]
    fis = read_fis(TIPPER)
    warned = run("eval", TIPPER, "12", "5", "--json")
    assert "warning:" in warned.stderr
    # MATLAB does not clip: the MFs see the raw value 12.
    raw = json.loads(warned.stdout)["y"][0][0]
    assert raw == pytest.approx(fis.evaluate([12, 5], out_of_range="none")[0, 0], abs=1e-12)
    clipped = json.loads(run("eval", TIPPER, "12", "5", "--out-of-range", "clip", "--json").stdout)
    assert clipped["y"][0][0] == pytest.approx(fis.evaluate([10, 5])[0, 0], abs=1e-12)
    assert clipped["y"][0][0] != pytest.approx(raw, abs=1e-9)
    err = run("eval", TIPPER, "12", "5", "--out-of-range", "error", code=2)
    assert err.stderr.startswith("error: ") and "Traceback" not in err.stderr
    quiet = run("eval", TIPPER, "12", "5", "--out-of-range", "none", "--json")
    assert "warning" not in quiet.stderr


@pytest.mark.parametrize(
    "args",
    [
        ("eval", TIPPER, "1"),  # too few values
        ("eval", TIPPER),  # neither values nor --csv
        ("eval", TIPPER, "1", "2", "--points", "1"),
        ("eval", TIPPER, "1", "2", "--output", "x.csv"),  # --output needs --csv
        ("eval", "no/such/file.fis", "1", "2"),
        ("surface", TIPPER, "--output", "s.png", "--output-index", "2"),
        ("surface", TIPPER, "--output", "s.png", "--x-input", "1", "--y-input", "1"),
        ("rules", TIPPER, "1", "--output", "r.png"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(run, args: tuple[str, ...]) -> None:  # type: ignore[no-untyped-def]
    result = run(*args, code=2)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")


@pytest.mark.parametrize("command", ["show", "eval", "surface", "mf", "rules", "export"])
def test_malformed_fis_exits_2_with_file_and_line(run, command: str, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    bad = DATA / "malformed" / "rule_missing_mf.fis"
    args = {
        "show": [],
        "eval": ["1", "2"],
        "surface": ["--output", str(tmp_path / "s.png")],
        "mf": ["--output", str(tmp_path / "m.png")],
        "rules": ["1", "2", "--output", str(tmp_path / "r.png")],
        "export": ["--output", str(tmp_path / "x.fis")],
    }[command]
    result = run(command, str(bad), *args, code=2)
    assert (
        result.stderr.strip()
        == f"error: {bad}:40: rule names MF 3 of input 'food', which has 2 MFs"
    )
    assert not list(tmp_path.iterdir())  # nothing written


# --------------------------------------------------------------------- figures, export


def test_surface_png_and_json_grid(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    png = tmp_path / "tip.png"
    doc = json.loads(run("surface", TIPPER, "--output", str(png), "--grid", "9", "--json").stdout)
    assert _is_png(png)
    x, y, Z = surface_grid(read_fis(TIPPER), (0, 1), 0, n=9)
    assert y is not None
    (surf,) = doc["surfaces"]
    assert doc["inputs"] == ["service", "food"] and surf["output"] == "tip"
    np.testing.assert_allclose(surf["x"], x)
    np.testing.assert_allclose(surf["y"], y)
    np.testing.assert_allclose(surf["z"], Z, atol=1e-12)


def test_surface_all_writes_one_png_per_output(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = run("surface", "paper", "--output", str(tmp_path / "s.png"), "--all", "--grid", "7")
    names = [v.name for v in paper_fuzzy_pid().outputs]
    for name in names:
        assert _is_png(tmp_path / f"s_{name}.png")
        assert f"s_{name}.png" in out.stdout


def test_mf_and_rules_write_png(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    run("mf", "paper", "--output", str(tmp_path / "m.png"))
    run("rules", TIPPER, "2", "1", "--output", str(tmp_path / "r.png"))
    assert _is_png(tmp_path / "m.png") and _is_png(tmp_path / "r.png")


def test_export_paper_reads_back_equal(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    target = tmp_path / "paper.fis"
    run("export", "paper", "--output", str(target))
    fis = read_fis(target)
    assert fis == paper_fuzzy_pid()
    x = np.array([[0.3, -1.2], [2.5, 2.5], [-3.0, 0.0]])
    np.testing.assert_array_equal(fis.evaluate(x), paper_fuzzy_pid().evaluate(x))


# ------------------------------------------------------------------ regressions (QA pass)


@pytest.mark.parametrize(
    ("cmd", "extra"),
    [
        ("surface", ["--grid", "1000"]),  # 10^6 evaluations + a 10^6-facet 3-D plot
        ("surface", ["--points", "100000"]),  # > 10 GB in the reference engine before the fix
        ("eval", ["1", "2", "--points", "100000"]),
    ],
)
def test_huge_grid_or_sample_count_is_refused(run, tmp_path: Path, cmd: str, extra) -> None:  # type: ignore[no-untyped-def]
    args = [cmd, TIPPER, *extra]
    if cmd == "surface":
        args += ["-o", str(tmp_path / "s.png")]
    err = run(*args, code=2).stderr
    assert "is invalid; allowed: an integer 2 .." in err
    assert not (tmp_path / "s.png").exists()


@pytest.mark.parametrize("cmd", ["eval", "rules"])
def test_non_finite_input_names_the_argument(run, tmp_path: Path, cmd: str) -> None:  # type: ignore[no-untyped-def]
    args = [cmd, "paper", "1", "nan"]
    if cmd == "rules":
        args += ["-o", str(tmp_path / "r.png")]
    err = run(*args, code=2).stderr
    assert "X2 (ec) = nan" in err and "[-3, 3]" in err
    assert "'non-finite values'" not in err


def test_csv_with_only_a_header_like_line_says_why(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    semi = tmp_path / "semi.csv"
    semi.write_text("1;2\n", encoding="utf-8")  # semicolons: the one line looks like a header
    err = run("eval", TIPPER, "--csv", str(semi), code=2).stderr
    assert "no data rows (line 1 was taken as a header" in err
    semi.write_text("1;2\n3;4\n", encoding="utf-8")
    err = run("eval", TIPPER, "--csv", str(semi), code=2).stderr
    assert f"{semi}:2: non-numeric field '3;4'" in err


@pytest.mark.parametrize(
    "args",
    [
        ["mf", "paper", "-o", "/nonexistent/dir/x.png"],
        ["surface", "paper", "-o", "/nonexistent/dir/x.png", "--grid", "5"],
        ["export", "paper", "-o", "/nonexistent/dir/x.fis"],
        ["eval", TIPPER, "--csv", "/nonexistent/dir/in.csv"],
    ],
)
def test_file_errors_name_the_file_without_errno(run, args: list[str]) -> None:  # type: ignore[no-untyped-def]
    err = run(*args, code=2).stderr
    assert err.startswith("error: /nonexistent/dir/")
    assert "cannot access file" in err or "cannot read file" in err
    assert "Errno" not in err and len(err.strip().splitlines()) == 1


def test_surface_z_label_is_not_hidden_by_the_colour_bar(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    from unittest import mock

    from matplotlib.figure import Figure

    saved: list[Figure] = []
    real = Figure.savefig

    def spy(self: Figure, *a, **k):  # type: ignore[no-untyped-def]
        saved.append(self)
        return real(self, *a, **k)

    with mock.patch.object(Figure, "savefig", spy):
        run("surface", "paper", "-o", str(tmp_path / "s.png"), "--grid", "5")
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = saved[-1]
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    ax3d, cbar = fig.axes[0], fig.axes[1]
    zlabel = ax3d.zaxis.label.get_window_extent(renderer)
    assert zlabel.x1 < cbar.get_window_extent(renderer).x0  # left of the colour bar


def test_surface_all_into_a_directory_does_not_write_beside_it(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    d = tmp_path / "figs"
    d.mkdir()
    err = run("surface", "paper", "-o", str(d), "--all", "--grid", "5", code=2).stderr
    assert "is a directory" in err
    assert not list(tmp_path.glob("figs_*.png"))


# ------------------------------------------------- issues 13 and 14: limits, old files, export


def _harness():  # type: ignore[no-untyped-def]
    """tests/cli/_badinput.py (the shared bad-input harness), imported by path."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "_badinput", Path(__file__).with_name("_badinput.py")
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("_badinput", mod)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize(
    "args", [["eval", "/dev/zero", "2", "1"], ["eval", "paper", "--csv", "/dev/zero"]]
)
def test_endless_input_stops_at_the_cap_with_one_line(args: list[str]) -> None:
    line = _harness().assert_one_line_error(
        ["fis", *args], env={"JUMBOCTL_MAX_INPUT_BYTES": "1000000"}
    )
    assert line == "error: /dev/zero: input larger than the limit of 1000000 bytes " \
        "(set JUMBOCTL_MAX_INPUT_BYTES to raise it)"


def test_show_truncates_a_huge_name_and_json_keeps_it(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    src = tmp_path / "long.fis"
    name = "n" * 250_000
    src.write_text(TIPPER_TEXT().replace("Name='tipper'", f"Name='{name}'"))
    out = run("show", str(src)).stdout
    assert len(out) < 20_000 and "…" in out  # cut to a cell's width, not 250 000 characters
    assert json.loads(run("show", str(src), "--json").stdout)["name"] == name


def TIPPER_TEXT() -> str:
    return Path(TIPPER).read_text()


def test_empty_and_overflowing_files_exit_2_naming_file_line_and_mf(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    empty = tmp_path / "empty.fis"
    empty.write_text("[System]\nName='x'\n")
    err = run("show", str(empty), code=2).stderr
    assert err.startswith(f"error: {empty}:1: FIS 'x' has no inputs")
    big = tmp_path / "big.fis"
    big.write_text(TIPPER_TEXT().replace("[1.5 0]", "[1e308 0]", 1))
    err = run("eval", str(big), "1", "2", code=2).stderr
    assert f"{big}:" in err and "MF 'poor': gaussmf sigma = 1e+308" in err


def test_old_file_with_extra_parameters_evaluates_with_a_warning(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    old = tmp_path / "old.fis"
    old.write_text(TIPPER_TEXT().replace("[0 5 10]", "[0 5 10 0]"))
    res = run("eval", str(old), "3", "8", "--json")
    assert "warning: " in res.stderr and "ignoring the extra values [0]" in res.stderr
    y = json.loads(res.stdout)["y"][0][0]
    assert y == pytest.approx(read_fis(TIPPER).evaluate([3, 8])[0, 0], abs=1e-12)


def test_eval_csv_output_is_the_library_result(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    X = np.random.default_rng(4).uniform(-3, 3, (300, 2))
    src = tmp_path / "in.csv"
    src.write_text("e,ec\n" + "\n".join(f"{a!r},{b!r}" for a, b in X.tolist()) + "\n")
    dst = tmp_path / "out.csv"
    run("eval", "paper", "--csv", str(src), "-o", str(dst))
    back = np.loadtxt(dst, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(back[:, :2], X)
    np.testing.assert_array_equal(back[:, 2:], paper_fuzzy_pid().evaluate(X))


@pytest.mark.parametrize("fmt", ["st", "plcopen", "c"])
def test_export_code_formats(run, tmp_path: Path, fmt: str) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "code"
    res = run("export", "paper", "--format", fmt, "--lut-points", "9", "-o", str(out), "--json")
    doc = json.loads(res.stdout)
    names = sorted(Path(f).name for f in doc["files"])
    expect = {"st": ["paper_fuzzy_pid.st"], "plcopen": ["paper_fuzzy_pid.xml"],
              "c": ["paper_fuzzy_pid.c", "paper_fuzzy_pid.h"]}[fmt]
    assert names == expect and sorted(p.name for p in out.iterdir()) == expect
    from jumboctl.fuzzy._lookup import to_lookup_table

    np.testing.assert_allclose(
        doc["lut_error_bound"], to_lookup_table(paper_fuzzy_pid(), 9).max_error, rtol=1e-12
    )
    if fmt == "st":
        text = (out / "paper_fuzzy_pid.st").read_text()
        assert text.startswith("FUNCTION_BLOCK FB_paper_fuzzy_pid\n")


def test_export_refusals_are_one_line(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "file"
    f.write_text("x")
    err = run("export", "paper", "--format", "c", "-o", str(f), code=2).stderr
    assert f"{f}" in err and "not a directory" in err
    sugeno = str(DATA / "tippersg.fis")  # exact ST is Mamdani inference (issue 21)
    err = run("export", sugeno, "--format", "st", "--form", "exact", "-o", str(tmp_path), code=2)
    assert "Sugeno" in err.stderr
    run("export", "paper", "--format", "st", "--form", "exact", "-o", str(tmp_path / "st"))
    text = (tmp_path / "st" / "paper_fuzzy_pid.st").read_text()
    assert "FUNCTION_BLOCK FB_paper_fuzzy_pid" in text
    err = run("export", "paper", "--format", "c", "--lut-points", "1", "-o", str(tmp_path), code=2)
    assert "--lut-points 1 is invalid" in err.stderr
    assert f.read_text() == "x"
