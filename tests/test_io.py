"""The file policy: capped reads and atomic writes (jumboctl._io)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from jumboctl._io import atomic_write, atomic_write_text, read_bytes_capped, read_text_capped
from jumboctl.errors import ConfigFormatError


def test_read_stops_at_the_cap_on_an_endless_stream() -> None:
    with pytest.raises(ConfigFormatError, match="limit of 4096 bytes") as info:
        read_bytes_capped("/dev/zero", limit=4096)
    assert info.value.path == "/dev/zero"


def test_read_below_the_cap_returns_everything(tmp_path: Path) -> None:
    p = tmp_path / "a.txt"
    p.write_bytes(b"x" * 100)
    assert read_bytes_capped(p, limit=100) == b"x" * 100
    with pytest.raises(ConfigFormatError):
        read_bytes_capped(p, limit=99)


def test_env_override(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "a.txt"
    p.write_bytes(b"y" * 50)
    monkeypatch.setenv("JUMBOCTL_MAX_INPUT_BYTES", "10")
    with pytest.raises(ConfigFormatError, match="limit of 10 bytes"):
        read_bytes_capped(p)


def test_decode_error_names_the_line(tmp_path: Path) -> None:
    p = tmp_path / "b.toml"
    p.write_bytes(b"a = 1\nb = \xff\n")
    with pytest.raises(ConfigFormatError) as info:
        read_text_capped(p)
    assert info.value.line == 2


def test_failed_write_leaves_the_target_untouched(tmp_path: Path) -> None:
    p = tmp_path / "out.csv"
    p.write_text("precious")

    def broken(tmp: Path) -> None:
        tmp.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError) as info:
        atomic_write(p, broken)
    assert info.value.filename == str(p)
    assert p.read_text() == "precious"
    assert os.listdir(tmp_path) == ["out.csv"]


def test_write_replaces_and_refuses_directories_and_devices(tmp_path: Path) -> None:
    p = tmp_path / "out.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    with pytest.raises(OSError, match="is a directory"):
        atomic_write_text(tmp_path, "x")
    with pytest.raises(OSError, match="not a regular file"):
        atomic_write_text("/dev/null", "x")


# ---------------------------------------------------------------------- the input policy

import ast  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402

from jumboctl._io import (  # noqa: E402
    MAX_NESTING,
    READERS,
    check_nesting,
    check_sqlite_file,
    finite_number,
    load_json,
)
from jumboctl.errors import ParameterError  # noqa: E402

SRC = Path(__file__).resolve().parents[1] / "src" / "jumboctl"


def _resolve(module: str, qualname: str):  # type: ignore[no-untyped-def]
    obj = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def _raw_reads(tree: ast.AST) -> list[tuple[int, str, str]]:
    """(line, call, enclosing function) of every call that reads a file without the policy."""
    out = []

    def visit(node: ast.AST, func: str) -> None:
        for child in ast.iter_child_nodes(node):
            name = func
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = child.name
            if isinstance(child, ast.Call):
                f = child.func
                call = ast.unparse(f)
                mode = next((ast.unparse(a) for a in child.args[1:2]), "")
                mode += "".join(ast.unparse(k.value) for k in child.keywords if k.arg == "mode")
                if (
                    (call in ("open", "io.open") and "w" not in mode and "a" not in mode)
                    or (isinstance(f, ast.Attribute) and f.attr in ("read_text", "read_bytes"))
                    or call in ("json.load", "tomllib.load", "etree.parse", "np.loadtxt")
                    or call == "sqlite3.connect"
                    or (call.endswith("read_table") and "BufferReader" not in ast.unparse(child))
                ):
                    out.append((child.lineno, call, name))
            visit(child, name)

    visit(tree, "<module>")
    return out


def test_every_file_read_goes_through_the_input_policy() -> None:
    """No module reads a file except through jumboctl._io; SQLite opens only after
    check_sqlite_file in the same function. A new raw read anywhere fails this test."""
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        if path.name == "_io.py" and path.parent == SRC:
            continue
        text = path.read_text(encoding="utf-8")
        tree = ast.parse(text)
        funcs = {n.name: ast.unparse(n) for n in ast.walk(tree)
                 if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)}  # fmt: skip
        for line, call, func in _raw_reads(tree):
            if call == "sqlite3.connect" and "check_sqlite_file" in funcs.get(func, ""):
                continue
            offenders.append(f"{path.relative_to(SRC)}:{line}: {call} in {func}")
    assert offenders == []


def test_every_reader_is_listed_and_importable() -> None:
    """READERS names every reader; each exists, and each module that reads files is listed."""
    listed = {m for m, _q, _f in READERS}
    for module, qualname, _fmt in READERS:
        assert callable(_resolve(module, qualname)), (module, qualname)
    readers_in_src = set()
    for path in sorted(SRC.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if "read_bytes_capped(" in text or "read_text_capped(" in text or "load_toml(" in text:
            mod = "jumboctl." + ".".join(path.relative_to(SRC).with_suffix("").parts)
            readers_in_src.add(mod)
    # modules that only load bundled data or delegate to a listed reader
    delegating = {
        "jumboctl._io", "jumboctl.boom._model", "jumboctl.hydraulics._params",
        "jumboctl.hydraulics._pump", "jumboctl.hydraulics._thermal", "jumboctl.rig._config",
        "jumboctl.sim._scenario", "jumboctl.tune._study", "jumboctl.tune._tuned",
        "jumboctl.plan._round", "jumboctl.cli.serve",
        # the runtime's launcher reads its child's own log; the OPC UA server certificates
        # (size-capped, parsed by `cryptography`)
        "jumboctl.runtime._launch", "jumboctl.opcua._security",
        # data sets through load_toml (the rock drill's, the carriers'); the HMI reads the rig
        # data set's boom name for its 3D view
        "jumboctl.hydraulics._drilling", "jumboctl.rig._carrier", "jumboctl.hmi._app",
        # the package's own source (numba's cache key); the round report it has just written
        "jumboctl._cachedir", "jumboctl.plan._report",
    }  # fmt: skip
    assert readers_in_src - listed - delegating == set()


def _extra_args(qualname: str) -> tuple[object, ...]:
    """Arguments after the path (computed before the test lowers the size limit)."""
    if qualname == "read_input_csv":
        return (2,)
    if qualname == "decode_log":
        from jumboctl.rig import load_rig

        return (load_rig()[0],)
    return ()


def _call_reader(module: str, qualname: str, path: Path, extra: tuple[object, ...] = ()):  # type: ignore[no-untyped-def]
    fn = _resolve(module, qualname)
    if extra:
        return fn(path, *extra)
    if qualname == "MemoryReader":
        return fn(path).close()
    return fn(path)


_SAMPLE = {  # a small valid-looking start of each format, padded past the test's size limit
    "toml": "a = 1\n", "json": '{"a": 1}', "csv": "id,type\n", "xml": "<DRPPlan/>",
    "fis": "[System]\n", "parquet": "PAR1", "sqlite": "SQLite format 3\x00",
    "candump": "(0.000000) vcan0 701#05\n",
}  # fmt: skip


@pytest.mark.parametrize(("module", "qualname", "fmt"), READERS)
def test_every_reader_refuses_an_oversized_file_naming_it(
    module: str, qualname: str, fmt: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if fmt == "sqlite":  # a database is not read into memory: its header is checked instead
        p = tmp_path / "not_a.db"
        p.write_bytes(b"x" * 200)
        with pytest.raises(ConfigFormatError, match="not an SQLite database") as info:
            _call_reader(module, qualname, p)
        assert info.value.path == str(p)
        return
    p = tmp_path / f"big.{fmt}"
    p.write_text(_SAMPLE[fmt] + " " * 500)
    extra = _extra_args(qualname)
    monkeypatch.setenv("JUMBOCTL_MAX_INPUT_BYTES", "256")
    with pytest.raises(ConfigFormatError, match="limit of 256 bytes") as info:
        _call_reader(module, qualname, p, extra)
    assert info.value.path == str(p)


@pytest.mark.parametrize(
    ("module", "qualname", "fmt"), [r for r in READERS if r[2] in ("json", "toml")]
)
def test_every_nested_format_reader_refuses_deep_nesting_before_parsing(
    module: str, qualname: str, fmt: str, tmp_path: Path
) -> None:
    p = tmp_path / f"deep.{fmt}"
    deep = "[" * 100_000 + "]" * 100_000
    p.write_text(deep if fmt == "json" else f"a = {deep}\n")
    with pytest.raises(ConfigFormatError, match=f"deeper than {MAX_NESTING}") as info:
        _call_reader(module, qualname, p, _extra_args(qualname))
    assert info.value.path == str(p) and info.value.line == 1


def test_nesting_scan_skips_strings_and_comments_and_accepts_real_files(tmp_path: Path) -> None:
    check_nesting('{"a": "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["}', "x", 3)
    check_nesting('a = 1 # [[[[[[[[[[\nb = \'[[[[[[[[[[\'\nc = """[[[[[[[[["""\n', "x", 3)
    with pytest.raises(ConfigFormatError, match="x:3: nested deeper than 3"):
        check_nesting("a = 1\n\nb = [[[[1]]]]\n", "x", 3)
    for toml in (SRC / "rig" / "data").glob("*.toml"):
        check_nesting(toml.read_text(), toml)  # the bundled data pass


def test_json_reader_refuses_overflow_nan_and_huge_integers(tmp_path: Path) -> None:
    for text, what in (('{"a": 1e999}', "overflows"), ('{"a": NaN}', "NaN"),
                       ('{"a": ' + "9" * 5000 + "}", "invalid JSON")):  # fmt: skip
        p = tmp_path / "x.json"
        p.write_text(text)
        with pytest.raises(ConfigFormatError, match=what):
            load_json(p)
    p.write_bytes(b"\xef\xbb\xbf" + json.dumps({"a": [1.5, 2]}).encode())  # BOM accepted
    assert load_json(p) == {"a": [1.5, 2]}


def test_finite_number_and_sqlite_header(tmp_path: Path) -> None:
    assert finite_number("2.5", "k", 0, 3) == 2.5
    for bad in ("nan", "inf", 4, True, "x", None):
        with pytest.raises(ParameterError, match="'k'"):
            finite_number(bad, "k", 0, 3)
    empty = tmp_path / "new.db"
    empty.write_bytes(b"")
    assert check_sqlite_file(empty) == empty  # SQLite creates a database in an empty file
    with pytest.raises(OSError, match="directory"):
        check_sqlite_file(tmp_path)
    with pytest.raises(ConfigFormatError, match="regular file"):
        check_sqlite_file("/dev/null")
