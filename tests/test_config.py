"""Tests of the TOML loader and the translation of validation errors."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field

from jumboctl._config import StrictModel, load_model, load_toml, validate
from jumboctl.errors import ConfigFormatError, ParameterError


class _Valve(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    q_nom: float = Field(gt=0.0, le=1.0)
    omega: float = Field(default=50.0, ge=1.0)


def test_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text("a = 1\nb = = 2\n", encoding="utf-8")
    with pytest.raises(ConfigFormatError) as info:
        load_toml(f)
    assert info.value.line == 2
    assert str(f) in str(info.value)


def test_missing_file_is_a_format_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigFormatError, match="cannot read"):
        load_toml(tmp_path / "nope.toml")


def test_out_of_range_names_key_value_and_bounds() -> None:
    with pytest.raises(ParameterError) as info:
        validate(_Valve, {"q_nom": 2.5})
    err = info.value
    assert err.key == "q_nom"
    assert err.value == 2.5
    assert err.allowed == "> 0.0 and <= 1.0"  # the whole declared range, not just the violated side


def test_unknown_key_is_rejected() -> None:
    with pytest.raises(ParameterError) as info:
        validate(_Valve, {"q_nom": 0.5, "q_mon": 1.0})
    assert info.value.key == "q_mon"
    assert "unknown" in info.value.allowed


def test_load_model_table(tmp_path: Path) -> None:
    f = tmp_path / "v.toml"
    f.write_text("[valve]\nq_nom = 0.25\n", encoding="utf-8")
    assert load_model(_Valve, f, table="valve").q_nom == 0.25
    with pytest.raises(ConfigFormatError, match=r"missing table \[pump\]"):
        load_model(_Valve, f, table="pump")
    f.write_text("[valve]\nq_nom = -1\n", encoding="utf-8")
    with pytest.raises(ParameterError) as info:
        load_model(_Valve, f, table="valve")
    assert info.value.source == str(f)


class _Cyl(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    bore: float = Field(gt=0.0)
    rod: float = Field(gt=0.0)

    def model_post_init(self, _context: object) -> None:
        if self.rod >= self.bore:
            raise ParameterError("rod", self.rod, f"< bore = {self.bore}")


class _Joint(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    cylinder: _Cyl
    valve: _Valve


def test_missing_key_is_named_without_dumping_the_document() -> None:
    with pytest.raises(ParameterError) as info:
        validate(_Joint, {"cylinder": {"bore": 0.1, "rod": 0.05}})
    assert info.value.key == "valve"
    assert info.value.value == "<missing>"
    assert "bore" not in str(info.value)  # the document is not repeated as the value


def test_validator_error_is_not_wrapped_twice() -> None:
    with pytest.raises(ParameterError) as info:
        validate(
            _Joint, {"cylinder": {"bore": 0.05, "rod": 0.06}, "valve": {"q_nom": 0.5}}, "j.toml"
        )
    assert info.value.key == "cylinder.rod"  # the validator's key, placed in its table
    assert str(info.value).count("parameter") == 1
    assert info.value.source == "j.toml"


def test_non_utf8_file_names_file_and_line(tmp_path: Path) -> None:
    f = tmp_path / "b.toml"
    f.write_bytes(b"a = 1\nb = '\xff'\n")
    with pytest.raises(ConfigFormatError) as info:
        load_toml(f)
    assert info.value.line == 2
    assert "UTF-8" in str(info.value) and str(f) in str(info.value)


class _Inner(StrictModel):
    gain: float = Field(gt=0.0, le=10.0)


class _Outer(StrictModel):
    inner: _Inner
    name: str = "x"


def test_strict_model_direct_construction_raises_parameter_error() -> None:
    with pytest.raises(ParameterError) as info:
        _Inner(gain=20.0)
    assert (info.value.key, info.value.value, info.value.allowed) == (
        "gain",
        20.0,
        "> 0.0 and <= 10.0",
    )
    with pytest.raises(ParameterError) as info:
        _Outer(inner={"gain": -1.0})
    assert info.value.key == "inner.gain"  # nested keys keep their table prefix
    with pytest.raises(ParameterError) as info:
        validate(_Outer, {"inner": {"gain": 0.5, "gian": 1.0}}, "o.toml")
    assert info.value.key == "inner.gian" and info.value.source == "o.toml"


def test_an_unknown_data_set_name_lists_the_bundled_ones() -> None:
    from jumboctl.errors import ParameterError
    from jumboctl.rig import load_carrier, load_rig

    for load, key, bundled in ((load_rig, "rig", "default"), (load_carrier, "carrier", "two_boom")):
        with pytest.raises(ParameterError) as ei:
            load("no_such_set")
        assert ei.value.key == key and bundled in str(ei.value)
