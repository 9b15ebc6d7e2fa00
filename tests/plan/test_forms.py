"""JSON and CSV plan forms: round trips and malformed files naming file and line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from jumboctl.errors import PlanFormatError
from jumboctl.plan import example_plan, load_plan, save_plan


@pytest.mark.parametrize("suffix", ["json", "csv", "xml"])
def test_round_trip(tmp_path: Path, suffix: str) -> None:
    plan = example_plan()
    p = save_plan(plan, tmp_path / f"p.{suffix}")
    back = load_plan(p)
    assert back.n_holes == plan.n_holes
    for a, b in zip(plan.holes, back.holes, strict=True):
        assert (a.hole_id, a.hole_type) == (b.hole_id, b.hole_type)
        np.testing.assert_array_equal(a.collar, b.collar)
        np.testing.assert_array_equal(a.toe, b.toe)
        assert a.diameter == pytest.approx(b.diameter, abs=1e-15)
    assert back.profile == plan.profile
    assert back.round_length == plan.round_length


CSV_HEAD = "id,type,collar_x_m,collar_y_m,collar_z_m,toe_x_m,toe_y_m,toe_z_m,diameter_mm\n"


@pytest.mark.parametrize(
    ("body", "line", "words"),
    [
        (CSV_HEAD + "A,cut,0,0,2,4,0,2,45\nB,cut,0,0.5,2,4,0.5,x,45\n", 3, "'x' is not a number"),
        (CSV_HEAD + "A,cut,0,0,2,4,0,2,45\nB,cut,0,0.5,2,4,0.5,nan,45\n", 3, "not a finite"),
        (CSV_HEAD + "A,blast,0,0,2,4,0,2,45\n", 2, "cut | stoping"),
        (CSV_HEAD + "A,cut,0,0,2,4,0,2\n", 2, "8 fields"),
        ("id,type,collar_x_m\nA,cut,0\n", 1, "lacks columns"),
        ("# round_length_m 4\n" + CSV_HEAD, 1, "key = value"),
        ("# colour = red\n" + CSV_HEAD, 1, "unknown key"),
        (CSV_HEAD, 1, "no hole rows"),
        (CSV_HEAD + "A,cut,0,0,2,4,0,2,45\nA,cut,0,1,2,4,1,2,45\n", None, "unique hole ids"),
        (CSV_HEAD + "A,cut,0,0,2,-4,0,2,45\n", 2, "pointing into the rock"),
    ],
)
def test_bad_csv(tmp_path: Path, body: str, line: int | None, words: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(PlanFormatError) as ei:
        load_plan(p)
    assert words in str(ei.value)
    assert str(p) in str(ei.value)
    assert ei.value.line == line


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('{"format": "jumboctl-drillplan", "version": 1, "holes": [', "invalid JSON"),
        ('{"format": "other"}', "not a jumboctl drill plan"),
        ('{"format": "jumboctl-drillplan", "version": 2, "holes": []}', "version 2"),
        (
            '{"format": "jumboctl-drillplan", "version": 1, "holes": [{"id": "A", "type": "cut",'
            ' "collar_m": [0, 0, NaN], "toe_m": [4, 0, 2]}]}',
            "non-finite",
        ),
        (
            '{"format": "jumboctl-drillplan", "version": 1, "holes": [{"id": "A", "type": "cut",'
            ' "collar_m": [0, 0], "toe_m": [4, 0, 2]}]}',
            "holes[0].collar_m",
        ),
    ],
)
def test_bad_json(tmp_path: Path, text: str, words: str) -> None:
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(PlanFormatError, match=None) as ei:
        load_plan(p)
    assert words in str(ei.value)


def test_unknown_suffix(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="xml"):
        load_plan(tmp_path / "plan.txt")


def test_the_same_semantic_checks_on_every_form_and_path(tmp_path: Path) -> None:
    """A backwards reference line, a collar behind the face and a newline in an id are refused
    by the model, so every form (JSON, CSV, IREDES) and every path that loads plans (the CLI,
    the HMI upload through load_plan, the API) refuses them alike."""
    import dataclasses

    from jumboctl.errors import ParameterError, PlanFormatError
    from jumboctl.plan import example_plan, iredes_bytes, load_plan
    from jumboctl.plan._forms import plan_csv_text

    good = example_plan()
    bad_dir = good.to_dict()
    bad_dir["reference_direction"] = [-1.0, 0.2, 0.0]
    p = tmp_path / "dir.json"
    p.write_text(json.dumps(bad_dir))
    with pytest.raises(PlanFormatError, match="reference_direction"):
        load_plan(p)
    with pytest.raises(ParameterError, match="reference_direction"):
        dataclasses.replace(good, reference_direction=[-1.0, 0.0, 0.0])
    h0 = good.holes[0]
    d = good.to_dict()
    d["holes"][0]["collar_m"][0] = -2.5
    q = tmp_path / "behind.json"
    q.write_text(json.dumps(d))
    lines = plan_csv_text(good).splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith(h0.hole_id + ","))
    cells = lines[k].split(",")
    cells[2] = "-2.5"  # collar_x_m
    lines[k] = ",".join(cells)
    c = tmp_path / "behind.csv"
    c.write_text("\n".join(lines) + "\n")
    for q_ in (q, c):
        with pytest.raises(PlanFormatError, match="behind the face"):
            load_plan(q_)
    x = tmp_path / "behind.xml"
    x.write_bytes(iredes_bytes(good).replace(b"<IR:PointZ>0.0</IR:PointZ>", b"<IR:PointZ>-2.5"
                                             b"</IR:PointZ>", 1))  # fmt: skip
    with pytest.raises(PlanFormatError, match="behind the face"):
        load_plan(x)
    with pytest.raises(ParameterError, match="hole_id"):
        dataclasses.replace(h0, hole_id="A\nB")
